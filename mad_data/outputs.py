"""Deterministic writers: same table, same bytes (for a given pyarrow version)."""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

#: fixed decimals for floats in CSV outputs
CSV_FLOAT_FORMAT = "%.6f"


def write_parquet(frame: pd.DataFrame, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(frame, preserve_index=False).replace_schema_metadata(None)
    pq.write_table(table, path, compression="zstd", write_statistics=True, use_dictionary=False)


def write_csv(frame: pd.DataFrame, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = frame.to_csv(index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
    path.write_text(text, encoding="utf-8")


def write_json(data, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, sort_keys=True, ensure_ascii=False) + "\n", encoding="utf-8")


def restore_interrupted(out: Path, backup: Path) -> list[str]:
    """Undo a :func:`replace_folder` interrupted between its two renames (warnings returned)."""
    if backup.exists():
        if out.exists():
            return remove_stale([backup])
        backup.rename(out)
    return remove_stale(sorted(out.parent.glob(f".{out.name}.stale-*")))


def replace_folder(staging: Path, out: Path, backup: Path) -> list[str]:
    """Put the finished ``staging`` tree in place of ``out``: two renames, the old tree kept at
    ``backup`` in between (see :func:`restore_interrupted`), then removed. An old tree that cannot
    be removed is renamed aside (``.<out>.stale-…``) with a warning, so it never blocks the next
    commit; the next commit tries again to remove it."""
    if out.exists():
        out.rename(backup)
    staging.rename(out)
    return remove_stale([backup])


def remove_stale(paths) -> list[str]:
    """Remove old trees of this writer; one that will not go is moved aside and named in a warning."""
    import shutil

    warnings = []
    for path in paths:
        if not path.exists() and not path.is_symlink():
            continue
        try:
            shutil.rmtree(path)
        except OSError as exc:
            where = path
            if ".stale-" not in path.name:
                base = re.sub(r"\.(previous|[a-z]+-\d+)$", "", path.name)  # .<out>.previous, .<out>.building-<pid>
                aside = path.with_name(f"{base}.stale-{os.getpid()}-{time.time_ns()}")
                try:
                    path.rename(aside)
                    where = aside
                except OSError:
                    pass
            warnings.append(f"could not remove the old output tree {where} ({exc.strerror or exc}); "
                            "it no longer blocks a build: remove it by hand")
    return warnings
