"""Deterministic writers: same table, same bytes (for a given pyarrow version)."""

from __future__ import annotations

import json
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


def restore_interrupted(out: Path, backup: Path) -> None:
    """Undo a :func:`replace_folder` interrupted between its two renames."""
    import shutil

    if backup.exists():
        if out.exists():
            shutil.rmtree(backup)
        else:
            backup.rename(out)


def replace_folder(staging: Path, out: Path, backup: Path) -> None:
    """Put the finished ``staging`` tree in place of ``out``: two renames, the old tree kept at
    ``backup`` in between (see :func:`restore_interrupted`), then removed."""
    import shutil

    if out.exists():
        out.rename(backup)
    staging.rename(out)
    shutil.rmtree(backup, ignore_errors=True)
