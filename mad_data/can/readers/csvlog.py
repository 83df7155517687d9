"""CSV logs, sniffed by their header.

- panda / strym layout ``Time,Bus,MessageID,Message,MessageLength`` (decimal id, hex payload),
  common in research logs: parsed with pyarrow in blocks;
- python-can's own layout ``timestamp,arbitration_id,extended,remote,error,dlc,data``: read
  through python-can.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers import generic
from mad_data.can.readers.base import DEFAULT_LIMITS, Limits, open_binary
from mad_data.can.readers.text import HEX
from mad_data.core.errors import InputError

PANDA = ("Time", "Bus", "MessageID", "Message", "MessageLength")
PYTHON_CAN = ("timestamp", "arbitration_id", "extended", "remote", "error", "dlc", "data")


def iter_chunks(path: Path, limits: Limits = DEFAULT_LIMITS, keep=None) -> Iterator[FrameChunk]:
    """Frame chunks of a CSV log of either layout, told apart by the header (read now, so an
    unknown layout is refused before any chunk is asked for)."""
    layout = sniff(path, limits)
    if layout == "panda":
        return iter_panda_chunks(path, limits=limits)
    if layout == "python-can":
        return generic.iter_chunks(path, limits=limits)
    header = ",".join(header_of(path))[:80]
    raise InputError(
        path, f"unknown CSV layout (header {header!r}); expected {','.join(PANDA)} or {','.join(PYTHON_CAN)}", line=1
    )


def reader_name(path: Path) -> str:
    return f"mad-data csv ({sniff(path) or 'unknown'})"


def header_of(path: Path, limits: Limits = DEFAULT_LIMITS) -> tuple[str, ...]:
    with open_binary(path, limits) as handle:
        first = handle.readline(4096).decode("utf-8-sig", "replace").strip()
    return tuple(part.strip() for part in first.split(","))


def sniff(path: Path, limits: Limits = DEFAULT_LIMITS) -> str | None:
    header = header_of(path, limits)
    if header[: len(PANDA)] == PANDA:
        return "panda"
    if header[: len(PYTHON_CAN)] == PYTHON_CAN:
        return "python-can"
    return None


def iter_panda_chunks(path: Path, block_size: int = 8 << 20, limits: Limits = DEFAULT_LIMITS):
    import pyarrow as pa
    import pyarrow.csv as pacsv

    types = {
        "Time": pa.float64(),
        "Bus": pa.int32(),
        "MessageID": pa.int64(),
        "Message": pa.string(),
        "MessageLength": pa.int32(),
    }
    with open_binary(path, limits) as handle:
        try:
            reader = pacsv.open_csv(
                handle,
                read_options=pacsv.ReadOptions(block_size=block_size),
                convert_options=pacsv.ConvertOptions(column_types=types, include_columns=list(PANDA)),
            )
        except (pa.ArrowException, ValueError) as exc:
            raise _located(path, exc, 2, limits) or InputError(path, f"not a panda CAN CSV: {exc}", line=1) from None
        line = 2
        while True:
            try:
                batch = reader.read_next_batch()
            except StopIteration:
                return
            except (pa.ArrowException, ValueError) as exc:
                raise _located(path, exc, line, limits) or InputError(
                    path, f"unreadable CSV row after line {line - 1}: {exc}"
                ) from None
            yield _panda_batch(path, batch, line)
            line += batch.num_rows


def _located(path: Path, exc: Exception, from_line: int, limits: Limits) -> InputError | None:
    """pyarrow says which column and value failed to convert, not where: find the first line at
    or after ``from_line`` holding that value in that column (a second, plain read of the file)."""
    match = re.search(r"column #(\d+): CSV conversion error to (\w+): invalid value '(.*)'", str(exc))
    if not match:
        return None
    column, kind, value = int(match.group(1)), match.group(2), match.group(3)
    header = header_of(path, limits)
    name = header[column] if column < len(header) else f"column {column + 1}"
    with open_binary(path, limits) as handle:
        for number, raw in enumerate(handle, 1):
            if number < from_line:
                continue
            fields = raw.decode("utf-8", "replace").rstrip("\r\n").split(",")
            if column < len(fields) and fields[column].strip() == value.strip():
                return InputError(path, f"{value[:40]!r} is not a {kind} value", line=number, field=name)
    return None


def _panda_batch(path: Path, batch, first_line: int) -> FrameChunk:
    n = batch.num_rows
    where = np.arange(first_line, first_line + n, dtype=np.int64)
    columns = {name: batch.column(name) for name in PANDA}
    for name in ("Time", "MessageID", "Message"):
        if columns[name].null_count:
            row = int(np.flatnonzero(columns[name].is_null().to_numpy(zero_copy_only=False))[0])
            raise InputError(path, f"empty {name}", line=int(where[row]), field=name)
    t = columns["Time"].to_numpy()
    ids = columns["MessageID"].to_numpy()
    strings = columns["Message"].to_numpy(zero_copy_only=False)
    try:
        hex_text = strings.astype("S128")
    except (UnicodeEncodeError, ValueError):
        row = next(i for i, text in enumerate(strings) if not (text.isascii() and len(text) <= 128))
        raise InputError(
            path, f"payload is not hex: {strings[row][:40]!r}", line=int(where[row]), field="Message"
        ) from None
    chars = hex_text.view(np.uint8).reshape(n, 128)
    digits = HEX[chars]
    lengths = np.char.str_len(hex_text)
    bad = (lengths % 2 == 1) | np.any((digits == 255) & (np.arange(128)[None, :] < lengths[:, None]), axis=1)
    bad |= (ids < 0) | (ids > 0x1FFFFFFF)
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0])
        raise InputError(
            path,
            f"bad frame: id {ids[row]}, payload {hex_text[row][:40]!r}",
            line=int(where[row]),
            field="Message" if lengths[row] % 2 or (ids[row] >= 0 and ids[row] <= 0x1FFFFFFF) else "MessageID",
        )
    width = 8 if lengths.max(initial=0) <= 16 else 64
    pairs = digits[:, : 2 * width].reshape(n, width, 2).astype(np.uint16)
    data = np.where(
        np.arange(width)[None, :] < (lengths[:, None] // 2), pairs[:, :, 0] * 16 + pairs[:, :, 1], 0
    ).astype(np.uint8)
    bus = columns["Bus"].to_numpy(zero_copy_only=False)
    bus = (
        np.where(np.isnan(bus.astype(np.float64)), -1, bus).astype(np.int32)
        if bus.dtype.kind == "f"
        else bus.astype(np.int32)
    )
    return FrameChunk(
        t.astype(np.float64), ids.astype(np.uint32), ids > 0x7FF, bus, (lengths // 2).astype(np.int32), data, where
    )
