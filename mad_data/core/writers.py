"""Deterministic writers: same table, same bytes (for a given pyarrow version)."""

from __future__ import annotations

import json
import re
from pathlib import Path

#: fixed decimals for floats in CSV outputs
CSV_FLOAT_FORMAT = "%.6f"
#: p-values in CSV keep six significant digits (4.7e-08), never six decimals (0.000000 would read
#: as an impossible p of zero); a column is a p-value by its name: p, p_*, *_p, *_p_*
CSV_P_FORMAT = "%.6g"
P_COLUMN = re.compile(r"(?:^|_)p(?:_|$)")

#: a text cell starting with one of these is taken for a formula by spreadsheets (OWASP's CSV
#: injection rule: ``=``, ``+``, ``-``, ``@``, tab, carriage return)
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")
#: a number written as text ("-1.5", "+2e-3") is a number to a spreadsheet too, not a formula
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def csv_text_cell(value):
    """``value`` as a spreadsheet reads it safely: a string a spreadsheet would run as a formula
    gets a leading single quote (shown, never evaluated); numbers, numbers written as text and
    every other value are returned unchanged."""
    if isinstance(value, str) and value.startswith(FORMULA_STARTS) and not _NUMBER.fullmatch(value):
        return "'" + value
    return value


def csv_rows_text(rows) -> str:
    """The rows (lists of cells) as CSV text, ``\\n`` line ends, every text cell passed through
    :func:`csv_text_cell`."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerows([csv_text_cell(cell) for cell in row] for row in rows)
    return buffer.getvalue()


def csv_safe_frame(frame):
    """``frame`` with its text cells escaped as :func:`csv_text_cell` does and its float p-value
    columns (:data:`P_COLUMN`) written as :data:`CSV_P_FORMAT`; the frame itself when no cell
    needs it (other numeric columns are never touched: a negative number is not a formula)."""
    changed = {}
    for column in frame.columns:
        series = frame[column]
        if series.dtype.kind == "f" and P_COLUMN.search(str(column)):
            changed[column] = series.map(lambda v: "" if v != v else CSV_P_FORMAT % v).astype(object)
            continue
        if series.dtype.kind not in "OSU" and str(series.dtype) != "string":
            continue
        escaped = series.map(csv_text_cell)
        if not escaped.equals(series):
            changed[column] = escaped
    return frame.assign(**changed) if changed else frame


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
    text = csv_safe_frame(frame).to_csv(index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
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
            handle.write(
                csv_safe_frame(frame).to_csv(
                    index=False, header=header, float_format=CSV_FLOAT_FORMAT, lineterminator="\n"
                )
            )
            header = False
        if header:  # no rows: the header alone, as write_csv writes an empty table
            handle.write(pd.DataFrame(columns=columns).to_csv(index=False, lineterminator="\n"))


def write_json(data, path: Path) -> None:
    """Indented, sorted JSON, streamed to the file (a fleet's metrics are never one string)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="\n") as handle:
        json.dump(data, handle, indent=2, sort_keys=True, ensure_ascii=False)
        handle.write("\n")
