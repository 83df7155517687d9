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
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits, open_binary
from mad_data.can.readers.candump import FD_LENGTH_OK, FD_TEXT
from mad_data.can.readers.text import HEX
from mad_data.core.errors import InputError

PANDA = ("Time", "Bus", "MessageID", "Message", "MessageLength")
PYTHON_CAN = ("timestamp", "arbitration_id", "extended", "remote", "error", "dlc", "data")
#: bytes of a panda CSV parsed at a time (pyarrow's block size)
BLOCK_BYTES = 8 << 20


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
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


def iter_panda_chunks(path: Path, block_size: int | None = None, limits: Limits = DEFAULT_LIMITS):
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
                read_options=pacsv.ReadOptions(block_size=block_size or BLOCK_BYTES),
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
    columns = re.search(r"Expected (\d+) columns, got (\d+): (.*)", str(exc), re.DOTALL)
    if columns:  # a row of too few or too many fields (a log cut inside its last line, say)
        return _row_error(path, columns.group(3), int(columns.group(1)), int(columns.group(2)), from_line, limits)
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


def _row_error(path: Path, text: str, expected: int, got: int, from_line: int, limits: Limits) -> InputError | None:
    """The line at or after ``from_line`` that is ``text`` (pyarrow quotes the row, not its line)."""
    text = text.strip()
    with open_binary(path, limits) as handle:
        for number, raw in enumerate(handle, 1):
            if number >= from_line and raw.decode("utf-8", "replace").strip() == text:
                return InputError(path, f"{got} fields, expected {expected} ({','.join(PANDA)})", line=number)
    return None


def _panda_batch(path: Path, batch, first_line: int) -> FrameChunk:
    import pyarrow as pa
    import pyarrow.compute as pc

    n = batch.num_rows
    where = np.arange(first_line, first_line + n, dtype=np.int64)
    columns = {name: batch.column(name) for name in PANDA}
    for name in ("Time", "MessageID", "Message"):
        if columns[name].null_count:
            row = int(np.flatnonzero(columns[name].is_null().to_numpy(zero_copy_only=False))[0])
            raise InputError(path, f"empty {name}", line=int(where[row]), field=name)
    t = columns["Time"].to_numpy()
    ids = columns["MessageID"].to_numpy()
    message = columns["Message"]
    fits = pc.and_(pc.string_is_ascii(message), pc.less_equal(pc.binary_length(message), 128))
    fits = fits.to_numpy(zero_copy_only=False)
    if not fits.all():  # longer than 64 bytes or not ASCII: no payload (and a bad frame, below)
        message = pc.if_else(pa.array(fits), message, "")
    hex_text = message.to_numpy(zero_copy_only=False).astype("S128")
    chars = hex_text.view(np.uint8).reshape(n, 128)
    digits = HEX[chars]
    lengths = np.char.str_len(hex_text)
    not_hex = (lengths % 2 == 1) | np.any((digits == 255) & (np.arange(128)[None, :] < lengths[:, None]), axis=1)
    bad_id = (ids < 0) | (ids > 0x1FFFFFFF)
    bad_length = ~FD_LENGTH_OK[np.minimum(lengths // 2, 64)]
    stated = columns["MessageLength"]
    said = stated.fill_null(-1).to_numpy(zero_copy_only=False) if stated.null_count else stated.to_numpy()
    bad_said = (said >= 0) & (said != lengths // 2)
    bad = ~fits | not_hex | bad_id | bad_length | bad_said
    problems = []
    if bad.any():  # frames that cannot exist: counted (or raised) by their line, as other readers do
        strings = columns["Message"].to_numpy(zero_copy_only=False)
        for row in np.flatnonzero(bad).tolist():
            line = int(where[row])
            if not fits[row] or not_hex[row]:
                text = f"payload is not hex bytes (at most 64): {strings[row][:40]!r}"
                problems.append(InputError(path, text, line=line, field="Message"))
            elif bad_id[row]:
                problems.append(InputError(path, f"id {ids[row]} is not 0 to 2^29-1", line=line, field="MessageID"))
            elif bad_length[row]:
                text = f"a payload of {lengths[row] // 2} bytes ({FD_TEXT})"
                problems.append(InputError(path, text, line=line, field="Message"))
            else:
                text = f"says {said[row]} bytes, the payload holds {lengths[row] // 2}"
                problems.append(InputError(path, text, line=line, field="MessageLength"))
        keep = ~bad
        t, ids, where, digits, lengths = t[keep], ids[keep], where[keep], digits[keep], lengths[keep]
        n = int(keep.sum())
        batch = batch.filter(pa.array(keep))
        columns = {name: batch.column(name) for name in PANDA}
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
    chunk = FrameChunk(
        t.astype(np.float64), ids.astype(np.uint32), ids > 0x7FF, bus, (lengths // 2).astype(np.int32), data, where
    )
    chunk.bad = problems
    return chunk
