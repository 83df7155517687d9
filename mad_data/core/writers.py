"""Deterministic writers: same table, same bytes (for a given pyarrow version)."""

from __future__ import annotations

import json
from pathlib import Path

#: fixed decimals for floats in CSV outputs
CSV_FLOAT_FORMAT = "%.6f"


def write_parquet(frame, path: Path) -> None:
    """A pandas frame as zstd Parquet without pandas metadata (the same table, the same bytes)."""
    import pyarrow as pa

    write_table(pa.Table.from_pandas(frame, preserve_index=False), path)


def write_table(table, path: Path) -> None:
    """An Arrow table as :func:`write_parquet` writes a frame: zstd, statistics, no dictionary,
    no schema metadata."""
    import pyarrow.parquet as pq

    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(
        table.replace_schema_metadata(None), path, compression="zstd", write_statistics=True, use_dictionary=False
    )


def write_csv(frame, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = frame.to_csv(index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
    path.write_text(text, encoding="utf-8")


def write_csv_parts(frames, path: Path, columns: list[str]) -> None:
    """The parts (pandas frames with ``columns``, in order) as one CSV, written part by part:
    the same bytes as :func:`write_csv` of their concatenation, without holding it."""
    import pandas as pd

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="") as handle:
        header = True
        for frame in frames:
            if frame.empty:
                continue
            handle.write(frame.to_csv(index=False, header=header, float_format=CSV_FLOAT_FORMAT, lineterminator="\n"))
            header = False
        if header:  # no rows: the header alone, as write_csv writes an empty table
            handle.write(pd.DataFrame(columns=columns).to_csv(index=False, lineterminator="\n"))


def write_json(data, path: Path) -> None:
    """Indented, sorted JSON, streamed to the file (a fleet's metrics are never one string)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="\n") as handle:
        json.dump(data, handle, indent=2, sort_keys=True, ensure_ascii=False)
        handle.write("\n")
