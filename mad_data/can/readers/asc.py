"""Vector ASC, parsed straight into arrays.

Classic CAN frame lines (``<time> <channel> <id>[x] Rx|Tx d <dlc> <bytes…>``) are parsed in
bulk with numpy, CAN FD lines in their usual form too (:mod:`mad_data.can.readers.asc_fd`), the
others one by one; header, comment
and event lines are recognised and skipped; anything else is a bad line. Times are relative to
the ``Begin Triggerblock`` date, read as UTC (see :func:`asc_start`).

The line patterns here also serve the line-by-line check (:func:`line_problem`), which is what
lets an error on the python-can reference path name the line.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, from_rows, merge
from mad_data.can.readers.asc_fd import fd_layout_lines, fd_lines, says_canfd
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits, open_binary
from mad_data.can.readers.text import (
    HEX,
    PAIR,
    block_by_layouts,
    digits_value,
    frames_of,
    gather,
    line_tokens,
    parse_floats,
    parse_hex,
    read_blocks,
)
from mad_data.core.errors import InputError

_FD_DLC = {9: 12, 10: 16, 11: 20, 12: 24, 13: 32, 14: 48, 15: 64}
_ERROR_FRAME = np.frombuffer(b"errorframe", np.uint8)[:, None]
#: leftover lines of a block parsed one by one; more go through the tokenizer (which costs about
#: as much as 2,000 lines one by one, whatever their number)
ONE_BY_ONE = 2000
#: bytes of text parsed at a time
BLOCK_BYTES = 1 << 20

HEADER = re.compile(
    r"^(date\s|base\s|internal events|no internal events|begin triggerblock|end triggerblock|//|"
    r"\s*\d+(?:\.\d+)?\s+(start of measurement|statistic|errorframe|j1939|can\s|chip\s|\d+\s+(?:statistic|errorframe)))",
    re.IGNORECASE,
)
FRAME = re.compile(
    r"^\s*\d+(?:\.\d+)?\s+\d+\s+[0-9A-Fa-f]{1,8}x?\s+(?:Rx|Tx)\s+(?:d\s+[0-9A-Fa-f]{1,2}(?:\s+[0-9A-Fa-f]{2})*|r(?:\s+[0-9A-Fa-f]+)?)(?:\s.*)?$",
    re.IGNORECASE,
)
FD = re.compile(r"^\s*\d+(?:\.\d+)?\s+CANFD\s", re.IGNORECASE)


def line_problem(text: str) -> str | None:
    """What is wrong with one (non-blank) line of an ASC log, or ``None``."""
    if not (HEADER.match(text) or FRAME.match(text) or FD.match(text)):
        return f"not an ASC header, event or CAN frame line: {text[:60]!r}"
    if FRAME.match(text):
        return dlc_problem(text)
    return None


def dlc_problem(text: str) -> str | None:
    parts = text.split()
    if len(parts) < 6 or parts[4].lower() != "d":
        return None
    try:
        dlc = int(parts[5], 16)
    except ValueError:
        return f"DLC {parts[5]!r} is not a number"
    need = classic_length(dlc)
    payload = parts[6 : 6 + need]
    if len(payload) < need or not all(re.fullmatch(r"[0-9A-Fa-f]{2}", p) for p in payload):
        if dlc > 8:
            return f"DLC {parts[5]} but the 8 data bytes of a classic frame line do not follow"
        return f"DLC {dlc} but the data bytes do not follow"
    return None


def classic_length(dlc):
    """Data bytes of a classic frame line of ``dlc`` (an int or an array): a DLC of 9–15 means 8
    bytes in CAN 2.0, and python-can reads a CAN FD length written in the classic form (``d 40``)
    as 8 bytes too, ignoring any after them."""
    return np.minimum(dlc, 8) if isinstance(dlc, np.ndarray) else min(dlc, 8)


_MONTHS = {
    name: number
    for number, name in enumerate(
        ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"), 1
    )
}
_DATE = re.compile(
    r"^(?:date|begin triggerblock)\s+\w{3}\s+(?P<month>\w{3})\s+(?P<day>\d{1,2})\s+(?P<h>\d{1,2}):(?P<m>\d{2}):(?P<s>\d{2})"
    r"(?:\.(?P<ms>\d{1,3}))?\s*(?P<ampm>am|pm)?\s+(?P<year>\d{4})",
    re.IGNORECASE,
)


def asc_start(path: Path, limits: Limits | None = None) -> float:
    """Start of an ASC log from its ``Begin Triggerblock`` (or ``date``) line, read as UTC.

    python-can reads ASC times relative to this start and converts the date in the local time
    zone; the toolkit takes it as UTC so that a build does not depend on the machine's zone.
    ASC writes milliseconds as three digits; python-can's writer has been seen to drop the
    zero padding, so a shorter field is read as written (``.5`` = 5 ms), not as a fraction."""
    found = 0.0
    with open_binary(path, limits or DEFAULT_LIMITS) as handle:
        head = handle.read(256 << 10)  # the header: a few short lines at the top
    for number, raw in enumerate(head.split(b"\n")[:51], 1):
        line = raw.decode("utf-8", "replace")
        match = _DATE.match(line.strip())
        if match:
            found = _date_of(path, match, number)
            if line.lower().startswith("begin"):
                return found
    return found


def _date_of(path: Path, match: re.Match, number: int) -> float:
    hour = (
        int(match["h"]) % 12 + (12 if (match["ampm"] or "").lower() == "pm" else 0)
        if match["ampm"]
        else int(match["h"])
    )
    month = _MONTHS.get(match["month"].title())
    if month is None:
        raise InputError(path, f"unknown month {match['month']!r} in the ASC date", line=number)
    try:
        stamp = datetime(
            int(match["year"]), month, int(match["day"]), hour, int(match["m"]), int(match["s"]), tzinfo=timezone.utc
        ).timestamp()
    except ValueError as exc:
        raise InputError(path, f"not a valid ASC date: {exc}", line=number) from None
    return stamp + int(match["ms"] or 0) / 1000.0


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    """Frame chunks of an ASC log; ``keep(ids, extended)``: see :func:`_by_layout`."""
    start = asc_start(path, limits)
    layouts: list[Layout] = []  # learnt from the first frame lines, kept for the whole file
    fd_layouts: list = []  # the same for CAN FD lines
    with open_binary(path, limits) as handle:
        blocks = read_blocks(handle, BLOCK_BYTES, limits.max_line_bytes, path)
        item = next(blocks, None)
        while item is not None:
            block, first_line = item
            chunk, lines = _parse_block(
                path,
                block,
                first_line,
                start,
                layouts,
                keep,
                count_lines=True,
                max_line_bytes=limits.max_line_bytes,
                fd_layouts=fd_layouts,
            )
            yield chunk
            try:
                item = blocks.send(lines)
            except StopIteration:
                item = None


@dataclass(frozen=True)
class Layout:
    """Where the fields of a classic frame line sit, column by column, in a file whose writer
    pads them to fixed widths (python-can, CANoe and most loggers do). Lines that fit are parsed
    by column arithmetic; the others by the general tokenizer."""

    first: int  # first column of the time
    dot: int  # column of its decimal point
    decimals: int
    channel: tuple[int, int]
    id_start: int
    direction: int
    d: int
    dlc: int

    @property
    def width(self) -> int:
        return self.dlc + 2 + 24


def _layout_of(text: bytes) -> Layout | None:
    """The layout of one well-formed classic frame line, if its fields are where padding puts them."""
    match = re.match(rb"^( *)(\d+)\.(\d+) +(\d+) +([0-9A-Fa-f]+x?) +(Rx|Tx) +(d) +([0-9A-Fa-f]) ", text)
    if not match or len(match.group(3)) > 9:
        return None
    return Layout(
        first=match.start(2),
        dot=match.end(2),
        decimals=len(match.group(3)),
        channel=(match.start(4), match.end(4)),
        id_start=match.start(5),
        direction=match.start(6),
        d=match.start(7),
        dlc=match.start(8),
    )


def _leading_hex(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(value, count)`` of the hex digits that start each column of ``rows`` (up to 8 rows of
    characters, one column per line): the value as uint64, how many digits (uint8).

    Every row's nibble is packed in (a character that is no hex digit as 15), and the nibbles
    past the leading digits are shifted out again: row-wise passes over ``n`` bytes, no
    ``argmin`` or ``where`` over the whole window (which cost twice as much)."""
    value = np.take(HEX, rows)
    is_hex = value < 16
    run = is_hex[0].copy()
    count = run.view(np.uint8).copy()
    for k in range(1, rows.shape[0]):
        run &= is_hex[k]
        count += run.view(np.uint8)
    nibble = np.minimum(value, np.uint8(15))
    packed = nibble[0].astype(np.uint32)
    for k in range(1, rows.shape[0]):
        packed <<= np.uint32(4)
        packed |= nibble[k]
    return (packed >> (np.uint32(4) * (np.uint32(rows.shape[0]) - count))).astype(np.uint64), count


def _by_layout(buf: np.ndarray, line_start: np.ndarray, line_end: np.ndarray, layout: Layout, keep=None):
    """``(ok, (time, channel, id, extended, dlc, data))`` for every line, ok where the line fits.

    ``keep(ids, extended)``, when given, says which frames' payloads are wanted; the others are
    returned with their id, time and length but a zero payload that was not checked.

    Works on the transposed window (one contiguous row per text column), which is several times
    faster than row-wise 2-D operations; characters are classified by table look-up (``np.take``
    on a 256-entry table is faster than arithmetic on them)."""
    head = layout.dlc + 2  # every column up to the space after the dlc; the payload only where wanted
    col = np.ascontiguousarray(gather(buf, line_start, head).T)
    n = line_start.size
    length = line_end - line_start
    space = np.uint8(32)
    ok = col[layout.dot] == 46
    # time: digits, possibly grown leftwards into the leading spaces (``  7.5`` in ``123.5``'s place)
    value = col[: layout.dot] - np.uint8(48)
    is_digit = value < 10
    ok &= np.all(is_digit | (col[: layout.dot] == space), axis=0) & is_digit[layout.first :].all(axis=0)
    if layout.first > 1:  # no space between digits
        ok &= ~np.any(is_digit[:-1] & ~is_digit[1:], axis=0)
    whole = digits_value(np.where(is_digit, value, np.uint8(0)))
    value = col[layout.dot + 1 : layout.dot + 1 + layout.decimals] - np.uint8(48)
    ok &= (value < 10).all(axis=0) & (col[layout.dot + 1 + layout.decimals] == space)
    fraction = digits_value(value)
    value = col[layout.channel[0] : layout.channel[1]] - np.uint8(48)
    ok &= (value < 10).all(axis=0) & (col[layout.channel[1]] == space)
    channel = digits_value(value).astype(np.int64)
    # ``<time> <channel>  ErrorFrame``: recognised here, dropped as python-can drops it
    error = np.zeros(n, bool)
    if layout.id_start + 10 <= head:  # (a line shorter than a frame line's head)
        error = ok & (length >= layout.id_start + 10)
        error &= np.all((col[layout.id_start : layout.id_start + 10] | np.uint8(0x20)) == _ERROR_FRAME, axis=0)
    # id: 1-8 hex digits, an optional x, then spaces up to the direction
    field = col[layout.id_start : layout.direction]
    width = field.shape[0]
    ident, count = _leading_hex(field[:8])
    after_id = field[np.minimum(count, width - 1), np.arange(n)]
    extended = (count < width) & ((after_id | np.uint8(0x20)) == 120)
    # the hex digits and the x are the field's only non-spaces: nothing but spaces follows them
    # (a uint8 sum: count_nonzero along the columns costs five times more)
    ok &= (count >= 1) & (np.add.reduce(field != space, axis=0, dtype=np.uint8) == count + extended)
    ok &= ((col[layout.direction] == 82) | (col[layout.direction] == 84)) & (col[layout.direction + 1] == 120)
    # a remote frame, ``r`` where data frames have ``d``: recognised, dropped
    remote = ok & ((col[layout.d] | np.uint8(0x20)) == 114) & (col[layout.d - 1] == space)
    remote &= (col[layout.d + 1] <= space) & (length > layout.d)
    ok &= length >= layout.dlc + 1  # (remote and error lines are shorter)
    ok &= (col[layout.d] == 100) & (col[layout.d - 1] == space) & (col[layout.d + 1] == space)
    dlc = (col[layout.dlc] - np.uint8(48)).astype(np.int64)
    if np.any(ok & (dlc > 8)):  # DLC 9–F: 8 bytes (a two-digit DLC does not fit: the tokenizer takes it)
        digit = np.take(HEX, col[layout.dlc]).astype(np.int64)
        dlc = np.where(digit < 16, classic_length(digit), 99)  # 99: not a hex digit, not a frame
    ok &= (dlc <= 8) & (col[layout.dlc + 1] <= space)
    first = layout.dlc + 2
    wanted = np.flatnonzero(ok if keep is None else ok & keep(ident, extended))
    # the payload, where wanted: ``HH HH …``, one space between bytes, then the line's end or a space
    part = gather(buf, line_start[wanted] + first, 24)
    part_dlc = dlc[wanted]
    part = np.ascontiguousarray(part)
    # the two digits of each byte read in place as one (unaligned) uint16, three bytes apart
    payload = PAIR[np.ndarray((part.shape[0], 8), "<u2", part, strides=(24, 3))]
    separators = part.reshape(-1, 8, 3)[:, :7, 2] == space
    full = bool(np.all(part_dlc == 8))
    if full:  # every wanted frame 8 bytes long (the usual case)
        unused = None
        if payload.max(initial=0) < 256 and separators.all():  # all well formed: two flat passes
            fine = np.ones(part.shape[0], bool)
        else:  # (row-wise reductions over 8 columns cost several times more)
            fine = np.all(payload < 256, axis=1) & np.all(separators, axis=1)
    else:
        byte = np.arange(8)[None, :]
        unused = byte >= part_dlc[:, None]
        fine = np.all(unused | (payload < 256), axis=1)
        fine &= np.all((byte[:, :7] >= (part_dlc - 1)[:, None]) | separators, axis=1)
    end_column = first + 3 * part_dlc - 1
    last = buf[line_start[wanted] + end_column]
    part_length = length[wanted]
    fine &= (part_dlc == 0) | (part_length == end_column) | ((part_length > end_column) & (last <= space))
    ok[wanted] = fine
    if unused is not None:
        payload[unused] = 0
    data = np.zeros((n, 8), np.uint8)
    data[wanted] = payload
    seconds = whole + fraction / (10.0**layout.decimals)
    return ok | remote | error, (seconds, channel, ident, extended, dlc, data, ~(remote | error))


def _parse_block(
    path: Path,
    block: bytes,
    first_line: int,
    origin: float,
    layouts: list[Layout] | None = None,
    keep=None,
    count_lines: bool = False,
    max_line_bytes: int | None = None,
    fd_layouts: list | None = None,
):
    """The frames of a block of lines (and, with ``count_lines``, the number of lines)."""
    layouts = [] if layouts is None else layouts
    fd_layouts = [] if fd_layouts is None else fd_layouts
    buf, line_start, line_end, numbers, chunk, rest = block_by_layouts(
        path, block, first_line, max_line_bytes, layouts, _layout_of, _by_layout, keep, origin, _learnable
    )
    if rest.size == 0:
        return (chunk, line_start.size) if count_lines else chunk
    # CAN FD lines: those in padded columns by column, then any others tokenized, in bulk
    fd, rest = fd_layout_lines(buf, line_start, line_end, rest, numbers, origin, fd_layouts, keep)
    if rest.size:
        tokenized, rest = fd_lines(buf, line_start, line_end, rest, numbers, origin, keep)
        if tokenized is not None:
            fd = tokenized if len(fd) == 0 else merge(fd, tokenized)
    if rest.size:
        if rest.size <= ONE_BY_ONE:  # headers, events, odd CAN FD lines, the odd line: one by one
            general = _lines_one_by_one(path, block, line_start, line_end, rest, numbers, origin)
        else:
            general = _parse_general(path, block, first_line, origin, rest)
        fd = general if fd is None else merge(fd, general)  # the few lines left first, then the block's
    if fd is not None and (len(fd) or fd.bad):
        chunk = merge(chunk, fd)
    return (chunk, line_start.size) if count_lines else chunk


def _learnable(buf: np.ndarray, line_start: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The rows a classic layout may be learnt from: not the CAN FD lines, which a classic
    block leaves and whose failing tries cost more than finding them."""
    return rows[~says_canfd(buf, line_start[rows])]


_CLASSIC = re.compile(
    r"^\s*(\d+(?:\.\d+)?)\s+(\d+)\s+([0-9A-Fa-f]{1,8})(x?)\s+(?:Rx|Tx)\s+d\s+([0-9A-Fa-f]{1,2})((?:\s+[0-9A-Fa-f]{2})*)(?:\s.*)?$",
    re.IGNORECASE,
)


def _lines_one_by_one(path, block, line_start, line_end, rows, numbers, origin) -> FrameChunk:
    frames = []
    other = []
    for row in rows.tolist():
        text = block[line_start[row] : line_end[row]].decode("utf-8", "replace").rstrip("\r")
        match = _CLASSIC.match(text)
        if match and len(match.group(6).split()) >= classic_length(int(match.group(5), 16)):
            stamp, channel, ident, ext, dlc, payload = match.groups()
            data = bytes(int(b, 16) for b in payload.split()[: classic_length(int(dlc, 16))])
            frames.append((float(stamp) + origin, int(ident, 16), bool(ext), int(channel), data, int(numbers[row])))
        else:
            other.append(row)
    chunk = from_rows(frames)
    if other:
        extra = _other_lines(path, block, np.asarray(line_start), np.asarray(other), numbers, origin)
        if extra is not None:
            chunk = merge(chunk, extra)
    return chunk


def _parse_general(path: Path, block: bytes, first_line: int, origin: float, only: np.ndarray) -> FrameChunk:
    """The general tokenizer, for the lines (``only``) no layout fits."""
    tokens = line_tokens(block, 6)
    buf, count = tokens.buf, tokens.count
    s, e = tokens.start, tokens.end
    lines = count.size
    numbers = np.arange(first_line, first_line + lines, dtype=np.int64)
    # classic frame lines: <time> <channel> <id>[x] Rx|Tx d <dlc> <bytes…>
    direction = gather(buf, s[3], 2)
    frame = (
        (count >= 6)
        & (e[3] - s[3] == 2)
        & ((direction[:, 0] == 82) | (direction[:, 0] == 84))
        & (direction[:, 1] == 120)
        & (e[4] - s[4] == 1)
        & (buf[np.minimum(s[4], buf.size - 1)] == 100)
    )
    selected = np.zeros(lines, bool)
    selected[only] = True
    rows = np.flatnonzero(frame & selected)
    t, ok = parse_floats(buf, s[0][rows], e[0][rows])
    channel, ok_c = parse_floats(buf, s[1][rows], e[1][rows], 8)
    ok &= ok_c & (channel == np.floor(channel))
    id_end = e[2][rows]
    last = buf[np.maximum(id_end - 1, 0)]
    extended = (last == 120) | (last == 88)
    can_id, ok_i = parse_hex(buf, s[2][rows], id_end - extended, 8)
    dlc, ok_d = parse_hex(buf, s[5][rows], e[5][rows], 2)
    dlc = classic_length(dlc.astype(np.int64))
    ok &= ok_i & ok_d & (count[rows] >= 6 + dlc)
    # data bytes: "HH HH …" after the dlc, one space apart, then whitespace
    first = e[5][rows] + 1
    chars = gather(buf, first, 24)
    digits = HEX[chars]
    column = np.arange(24)
    in_bytes = column[None, :] < (3 * dlc - 1)[:, None]
    separator = (column % 3 == 2)[None, :]
    ok &= ~np.any(in_bytes & separator & (chars != 32), axis=1)
    ok &= ~np.any(in_bytes & ~separator & (digits == 255), axis=1)
    after = chars[np.arange(rows.size), np.minimum(3 * dlc - 1, 23)]
    ok &= (dlc == 0) | (after <= 32) | (3 * dlc - 1 >= 24)
    pairs = digits[:, [3 * k + j for k in range(8) for j in (0, 1)]].reshape(rows.size, 8, 2).astype(np.uint16)
    data = (pairs[:, :, 0] * 16 + pairs[:, :, 1]).astype(np.uint8)
    data[np.arange(8)[None, :] >= dlc[:, None]] = 0
    good = rows[ok]
    leftover = selected.copy()
    leftover[good] = False
    leftover &= count > 0
    chunk = frames_of((t, channel, can_id, extended, dlc, data, None), ok, numbers[good], origin)
    extra = _other_lines(path, block, tokens.line_start, np.flatnonzero(leftover), numbers, origin)
    if extra is not None:
        chunk = merge(chunk, extra)
    return chunk


def _other_lines(path, block, line_start, rows, numbers, origin):
    """Lines the bulk parser did not take: headers and events are skipped, CAN FD frames parsed
    one by one, anything else reported as a bad line."""
    if rows.size == 0:
        return None
    starts = np.append(line_start, len(block))
    bad: list[InputError] = []
    fd: list[tuple] = []
    for row in rows.tolist():
        text = block[starts[row] : starts[row + 1]].decode("utf-8", "replace").rstrip("\r\n")
        line = int(numbers[row])
        if FD.match(text):
            parsed = _parse_fd(text)
            if parsed == "remote":
                continue
            if parsed is None:
                bad.append(InputError(path, f"not a CAN FD frame line: {text[:60]!r}", line=line))
            else:
                fd.append((parsed[0] + origin, *parsed[1:], line))
            continue
        if HEADER.match(text) or not text.strip():
            continue
        parts = text.split()
        if len(parts) >= 5 and parts[4].lower() == "r" and FRAME.match(text):
            continue  # a remote frame: no data to decode
        problem = dlc_problem(text) if re.match(r"^\s*\d", text) else None
        bad.append(InputError(path, problem or f"not an ASC header, event or CAN frame line: {text[:60]!r}", line=line))
    return from_rows(fd, bad)


def _parse_fd(text: str):
    """``<t> CANFD <ch> Rx|Tx <id>[x] [name] <brs> <esi> <dlc> <length> <bytes…> …``"""
    parts = text.split()
    try:
        t, channel = float(parts[0]), int(parts[2])
        ident = parts[4]
        extended = ident[-1:].lower() == "x"
        can_id = int(ident[:-1] if extended else ident, 16)
        rest = parts[5:]
        # an optional symbolic name precedes brs and esi (each 0 or 1)
        if not (rest[0] in "01" and rest[1] in "01"):
            rest = rest[1:]
        dlc = int(rest[2], 16)
        length = int(rest[3])
        if length == 0:
            return "remote"  # as python-can reads a CAN FD line without data
        payload = bytes(int(b, 16) for b in rest[4 : 4 + length])
    except (ValueError, IndexError):
        return None
    if len(payload) != length or _FD_DLC.get(dlc, dlc) != length:
        return None
    return t, can_id, extended, channel, payload
