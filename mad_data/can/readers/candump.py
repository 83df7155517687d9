"""candump ``-l`` logs (``(1700000000.123456) can0 123#DEADBEEF``), parsed straight into arrays.

Classic and CAN FD frames (``id##<flags><data>``) go through numpy in bulk, remote frames
(``id#R``) and error frames are recognised there and dropped; anything unusual is handled line
by line.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, from_rows, merge
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits, open_binary
from mad_data.can.readers.text import (
    DIGIT,
    HEX,
    block_by_layouts,
    digits_value,
    gather,
    hex_bytes,
    parse_decimal,
    parse_hex,
    read_blocks,
    tokenize,
)
from mad_data.core.errors import InputError

#: a line the slow path can take apart (FD and remote frames too; payload checked after)
_LINE = re.compile(
    r"^\((\d+(?:\.\d+)?)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#(#?)([0-9A-Fa-f]*|[Rr]\d?)(?:\s+[RT])?$"
)
#: a well-formed frame line, payload included: what the line-by-line check accepts
FRAME = re.compile(
    r"^\(\d+(?:\.\d+)?\)\s+\S+\s+(?:[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#"
    r"(?:R\d?|[0-9A-Fa-f]{0,16}|#[0-9A-Fa-f][0-9A-Fa-f]{0,128})(?:\s+[RT])?$"
)
#: SocketCAN's error-frame flag in the id, and the error classes it defines (CAN_ERR_TX_TIMEOUT
#: to CAN_ERR_CNT): an id with the flag and only those classes is an error frame, dropped; any
#: other id above 29 bits (``3ABCDEF0``, ``FFFFFFFF``) is no frame at all
_ERROR_FLAG, _ERROR_CLASSES = 0x20000000, 0x3FF
#: the payload lengths a CAN FD frame can have
FD_LENGTHS = (*range(9), 12, 16, 20, 24, 32, 48, 64)
FD_LENGTH_OK = np.isin(np.arange(65), FD_LENGTHS)
FD_TEXT = "CAN FD lengths: 0-8, 12, 16, 20, 24, 32, 48, 64"
#: leftover lines of a block parsed one by one; more go through the tokenizer (which costs about
#: as much as 2,000 lines one by one, whatever their number)
ONE_BY_ONE = 2000
#: bytes of text parsed at a time
BLOCK_BYTES = 1 << 20
#: characters an interface name may be longer than the one its layout was learnt from
IFACE_SLACK = 8


def line_problem(text: str) -> str | None:
    """What is wrong with one (non-blank) line of a candump log, or ``None``."""
    if not FRAME.match(text.strip()):
        return f"not a candump frame `(time) iface id#data`: {text[:60]!r}"
    return None


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    """Frame chunks of a candump log; ``keep(ids, extended)``: only those frames' payloads are
    parsed and checked (the others keep their time, id and length)."""
    layouts: list[Layout] = []
    with open_binary(path, limits) as handle:
        blocks = read_blocks(handle, BLOCK_BYTES, limits.max_line_bytes, path)
        item = next(blocks, None)
        while item is not None:
            chunk, lines = _parse_block(path, item[0], item[1], layouts, keep, limits.max_line_bytes)
            yield chunk
            try:
                item = blocks.send(lines)
            except StopIteration:
                item = None


@dataclass(frozen=True)
class Layout:
    """Columns of ``(<time>) <iface> <id>#<data>`` lines in a file written with fixed widths
    (candump writes the time as %.6f): the time and interface columns. Ids of 3 and 8 digits,
    payloads of any length and python-can's trailing direction fit the same layout."""

    dot: int
    decimals: int
    iface: tuple[int, int]


def _layout_of(text: bytes) -> Layout | None:
    match = re.match(
        rb"^\((\d+)\.(\d+)\) (\S+) ([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#[0-9A-Fa-f]*(?: [RT])?$", text.rstrip(b"\r")
    )
    if not match or len(match.group(2)) > 9 or len(match.group(1)) > 12:
        return None
    return Layout(dot=match.end(1), decimals=len(match.group(2)), iface=(match.start(3), match.end(3)))


def _by_layout(buf, line_start, line_end, layout: Layout, keep):
    """``(ok, (time, channel, id, extended, length, data))`` of every line, ok where it fits:
    one pass for every id width (see the ASC reader's for the method)."""
    first, fixed = layout.iface
    col = np.ascontiguousarray(gather(buf, line_start, fixed + 10).T)
    n = line_start.size
    ok = (col[0] == 40) & (col[layout.dot] == 46) & (col[layout.dot + 1 + layout.decimals] == 41)
    ok &= col[first - 1] == 32
    value = col[1 : layout.dot] - np.uint8(48)
    ok &= (value < 10).all(axis=0)
    whole = digits_value(value)
    value = col[layout.dot + 1 : layout.dot + 1 + layout.decimals] - np.uint8(48)
    ok &= (value < 10).all(axis=0)
    fraction = digits_value(value)
    # interface: non-space characters up to the first space; its trailing digits are the channel
    if np.all(col[fixed] == 32) and np.all(col[first:fixed] > 32):  # the layout's width throughout
        end, rest = fixed, col[fixed : fixed + 10]
        channel = _channels_of(col[first:fixed])
    else:  # widths that differ from line to line (``vcan5``, ``vcan10``): the columns past the
        # layout's read by one more gather, the id's columns taken per width from the two
        wide = np.concatenate((col, gather(buf, line_start + fixed + 10, IFACE_SLACK).T))
        iface = wide[first : fixed + IFACE_SLACK + 1]
        blank = iface <= 32
        width = np.argmax(blank, axis=0)
        ok &= blank.any(axis=0) & (width >= 1) & (iface[width, np.arange(n)] == 32)
        end = first + width
        counts = np.bincount(width)
        common = int(np.argmax(counts))
        rest = wide[first + common : first + common + 10].copy()
        for size in np.flatnonzero(counts).tolist():
            if size != common:
                rows = np.flatnonzero(width == size)
                rest[:, rows] = wide[first + size : first + size + 10, rows]
        channel = _channels_varying(iface, width)
    # id: 3 or 8 hex digits, then ``#``
    value = np.take(HEX, rest[1:9])
    is_hex = value < 16
    short = rest[4] == 35
    ok &= is_hex[:3].all(axis=0) & (short | (is_hex[3:].all(axis=0) & (rest[9] == 35)))
    value = np.where(is_hex, value, np.uint8(0)).astype(np.uint32)
    ident = np.zeros(n, np.uint32)
    for k in range(8):  # a short id's payload digits fall in the low bits, shifted out below
        ident |= value[k] << np.uint32(4 * (7 - k))
    ident = np.where(short, ident >> np.uint32(20), ident).astype(np.uint64)
    extended = ~short
    hash_at = np.where(short, end + 4, end + 9)
    # python-can's writer ends a line with its direction (`` R`` or `` T``); Windows lines with CR
    length = line_end - line_start
    length = length - (buf[np.maximum(line_end - 1, 0)] == 13)
    tail = buf[np.maximum(line_start + length - 1, 0)]
    before = buf[np.maximum(line_start + length - 2, 0)]
    length = length - 2 * ((before == 32) & ((tail == 82) | (tail == 84)))
    digits = length - hash_at - 1
    # a remote frame, ``#R`` or ``#R<dlc>``: recognised, and dropped as python-can drops it
    first_payload = buf[line_start + hash_at + 1]
    second = buf[line_start + hash_at + 2] - np.uint8(48)
    remote = ok & (first_payload == 82) & ((digits == 1) | ((digits == 2) & (second < 10)))
    # CAN FD, ``##<flags><data>``: up to 64 bytes (flags as python-can reads them, a decimal digit)
    fd = (first_payload == 35) & (DIGIT[buf[line_start + hash_at + 2]] < 10) & (digits >= 2)
    fd_digits = digits - 2
    fd_ok = (fd_digits <= 128) & (fd_digits % 2 == 0) & FD_LENGTH_OK[np.clip(fd_digits // 2, 0, 64)]
    ok &= np.where(fd, fd_ok, (digits >= 0) & (digits <= 16) & (digits % 2 == 0))
    # a data frame (``#R`` is remote, ``#r`` no frame); an error frame (SocketCAN's error flag and
    # bus-error class in the id, ``20000080#…``) is checked as one and dropped
    ok &= (digits == 0) | fd | ((first_payload != 82) & (first_payload != 114) & (first_payload != 35))
    error = (ident & ~np.uint64(_ERROR_CLASSES)) == np.uint64(_ERROR_FLAG)
    # ids a frame cannot have (over 29 bits, a three-digit id over 11) are left to the slow
    # path, which counts them as bad lines
    ok &= ((ident <= np.uint64(0x1FFFFFFF)) | error) & (extended | (ident <= np.uint64(0x7FF)))
    dlc = np.where(fd, fd_digits // 2, np.clip(digits // 2, 0, 8))
    wanted = ok if keep is None else ok & keep(ident, extended)
    fd_rows = np.flatnonzero(wanted & fd)
    wanted = np.flatnonzero(wanted & ~fd)
    payload = hex_bytes(gather(buf, line_start[wanted] + hash_at[wanted] + 1, 16))
    if np.all(dlc[wanted] == 8):  # every wanted frame 8 bytes long (the usual case)
        ok[wanted] = np.all(payload < 256, axis=1)
    else:
        unused = np.arange(8)[None, :] >= dlc[wanted][:, None]
        ok[wanted] = np.all(unused | (payload < 256), axis=1)
        payload[unused] = 0
    width = max(8, int(dlc[fd_rows].max()) if fd_rows.size else 0)
    data = np.zeros((n, width), np.uint8)
    data[wanted, :8] = payload
    if fd_rows.size:  # the FD payloads, as wide as the longest
        payload = hex_bytes(gather(buf, line_start[fd_rows] + hash_at[fd_rows] + 3, 2 * width))
        unused = np.arange(width)[None, :] >= dlc[fd_rows][:, None]
        ok[fd_rows] = np.all(unused | (payload < 256), axis=1)
        payload[unused] = 0
        data[fd_rows] = payload
    frame = ~error & ~remote
    ok |= remote
    return ok, (whole + fraction / (10.0**layout.decimals), channel, ident, extended, dlc, data, frame)


def _channels_varying(iface: np.ndarray, width: np.ndarray) -> np.ndarray:
    """:func:`_channels_of` for interface columns of ``width`` characters each (the rest of a
    column is not the interface's)."""
    n = iface.shape[1]
    if n and int(width.max()) <= 8:  # names of up to 8 characters: by name, a handful of passes
        key = np.zeros(n, np.uint64)
        for row in range(int(width.max())):
            key |= np.where(row < width, iface[row], np.uint8(0)).astype(np.uint64) << np.uint64(8 * row)
        channel = _channels_by_name(key)
        if channel is not None:
            return channel
    channel = np.full(n, -1, np.int64)
    for size in np.unique(width).tolist():
        if size:
            rows = np.flatnonzero(width == size)
            channel[rows] = _channels_of(iface[:size, rows])
    return channel


#: distinct interface names a block is read by name for (more: digit by digit)
MAX_NAMES = 16


def _channels_by_name(key: np.ndarray) -> np.ndarray | None:
    """The channel of each line from its interface name packed little-endian into ``key``
    (``b"can1"`` → 1): one comparison pass per distinct name, ``None`` past :data:`MAX_NAMES`."""
    channel = np.empty(key.size, np.int64)
    left = np.ones(key.size, bool)
    for _ in range(MAX_NAMES):
        at = int(np.argmax(left))
        if not left[at]:
            return channel
        same = key == key[at]
        channel[same] = _channel_of(int(key[at]).to_bytes(8, "little").rstrip(b"\0").decode("latin-1"))
        left &= ~same
    return None if left.any() else channel


def _channels_of(iface: np.ndarray) -> np.ndarray:
    """The channel of each interface column (``can0`` → 0, ``vcan12`` → 12, -1 without digits):
    worked out once when every line names the same interface (the usual case)."""
    n = iface.shape[1]
    if n and np.all(iface == iface[:, :1]):
        name = iface[:, 0].tobytes().decode("latin-1")
        return np.full(n, _channel_of(name), np.int64)
    if iface.shape[0] <= 8:  # a few names (``can0``–``can2``): by name
        key = np.zeros(n, np.uint64)
        for row in range(iface.shape[0]):
            key |= iface[row].astype(np.uint64) << np.uint64(8 * row)
        channel = _channels_by_name(key)
        if channel is not None:
            return channel
    digits = np.take(DIGIT, iface)
    channel = np.zeros(n, np.int64)
    scale = np.ones(n, np.int64)
    running = np.ones(n, bool)
    for row in range(iface.shape[0] - 1, -1, -1):
        running &= digits[row] < 10
        channel += np.where(running, digits[row] * scale, 0)
        scale = np.where(running, scale * 10, scale)
    return np.where(scale > 1, channel, -1)


def _parse_block(
    path: Path,
    block: bytes,
    first_line: int,
    layouts: list[Layout] | None = None,
    keep=None,
    max_line_bytes: int | None = None,
) -> tuple[FrameChunk, int]:
    """The frames of a block of lines, and the number of lines."""
    layouts = [] if layouts is None else layouts
    _, line_start, _, numbers, chunk, rest = block_by_layouts(
        path, block, first_line, max_line_bytes, layouts, _layout_of, _by_layout, keep
    )
    if rest.size > ONE_BY_ONE:
        chunk = merge(chunk, _parse_general(path, block, first_line, rest))
    elif rest.size:  # CAN FD frames, the odd line: cheaper one by one than tokenizing the block
        chunk = _slow_lines(path, block, line_start, rest, numbers, chunk)
    return chunk, line_start.size


def _parse_general(path: Path, block: bytes, first_line: int, only: np.ndarray) -> FrameChunk:
    """The general tokenizer, for the lines (``only``) no layout fits."""
    tokens = tokenize(block, 4)
    buf = tokens.buf
    lines = tokens.count.size
    numbers = np.arange(first_line, first_line + lines, dtype=np.int64)
    selected = np.zeros(lines, bool)
    selected[only] = True
    rows = np.flatnonzero(((tokens.count == 3) | (tokens.count == 4)) & selected)
    t0, t1 = tokens.start[rows, 0], tokens.end[rows, 0]
    ok = (buf[t0] == ord("(")) & (buf[t1 - 1] == ord(")"))
    whole, fraction, ok_t = parse_decimal(buf, t0 + 1, t1 - 1)
    ok &= ok_t
    frame_start, frame_end = tokens.start[rows, 2], tokens.end[rows, 2]
    hashes = np.flatnonzero(buf == ord("#"))
    at = np.searchsorted(hashes, frame_start)
    hash_pos = hashes[np.minimum(at, max(hashes.size - 1, 0))] if hashes.size else np.full(rows.size, -1)
    ok &= (hash_pos > frame_start) & (hash_pos < frame_end)
    id_digits = hash_pos - frame_start
    ok &= (id_digits == 3) | (id_digits == 8)
    can_id, ok_i = parse_hex(buf, frame_start, hash_pos, 8)
    ok &= ok_i & (can_id <= 0x1FFFFFFF) & ((id_digits == 8) | (can_id <= 0x7FF))  # the rest: the slow way
    payload_digits = frame_end - hash_pos - 1
    ok &= (payload_digits % 2 == 0) & (payload_digits <= 16)
    first_payload = buf[np.minimum(hash_pos + 1, buf.size - 1)]
    ok &= ~((first_payload == ord("#")) | (first_payload == ord("R")))  # FD and remote: slow path
    length = np.where(ok, payload_digits // 2, 0)
    data = np.zeros((rows.size, 8), np.uint8)
    for k in range(8):
        byte, ok_b = parse_hex(buf, hash_pos + 1 + 2 * k, hash_pos + 3 + 2 * k, 2)
        needed = ok & (length > k)
        ok &= ~needed | ok_b
        data[:, k] = np.where(needed, byte, 0).astype(np.uint8)
    channel = _channels(buf, tokens.start[rows, 1], tokens.end[rows, 1])
    good = rows[ok]
    chunk = FrameChunk(
        whole[ok] + fraction[ok],
        can_id[ok].astype(np.uint32),
        id_digits[ok] == 8,
        channel[ok],
        length[ok].astype(np.int32),
        data[ok],
        numbers[good],
    )
    leftover = selected & (tokens.count > 0)
    leftover[good] = False
    rest = np.flatnonzero(leftover)
    if rest.size:
        chunk = _slow_lines(path, block, tokens.line_start, rest, numbers, chunk)
    return chunk


def _channels(buf, starts, ends) -> np.ndarray:
    """Trailing digits of the interface name (``can0`` → 0, ``vcan12`` → 12); -1 without digits."""
    value = np.zeros(starts.size, np.int64)
    scale = np.ones(starts.size, np.int64)
    seen = np.zeros(starts.size, bool)
    running = np.ones(starts.size, bool)
    for k in range(1, 6):
        position = ends - k
        inside = position >= starts
        char = buf[np.maximum(position, 0)]
        digit = inside & running & (char >= 48) & (char <= 57)
        value = np.where(digit, value + (char.astype(np.int64) - 48) * scale, value)
        scale = np.where(digit, scale * 10, scale)
        seen |= digit
        running &= digit
    return np.where(seen, value, -1).astype(np.int32)


def _slow_lines(path, block, starts, rows, numbers, chunk: FrameChunk) -> FrameChunk:
    frames, bad = [], []
    for row in rows.tolist():
        end = starts[row + 1] if row + 1 < starts.size else len(block)
        text = block[starts[row] : end].decode("utf-8", "replace").strip()
        line = int(numbers[row])
        match = _LINE.match(text)
        if not match:
            bad.append(InputError(path, f"not a candump frame `(time) iface id#data`: {text[:60]!r}", line=line))
            continue
        stamp, iface, ident, fd, payload = match.groups()
        if payload[:1] in ("R", "r"):
            continue  # remote frame
        can_id = int(ident, 16)
        if can_id > 0x1FFFFFFF:
            if can_id & ~_ERROR_CLASSES == _ERROR_FLAG:
                continue  # an error frame, as SocketCAN flags it
            bad.append(InputError(path, f"id {ident} has more than 29 bits and is no error frame", line=line))
            continue
        if len(ident) == 3 and can_id > 0x7FF:
            bad.append(InputError(path, f"standard id {ident} is above 7FF (11 bits)", line=line))
            continue
        if fd:
            payload = payload[1:]  # the flags nibble
        if len(payload) % 2 or len(payload) > (128 if fd else 16):  # classic CAN: 8 bytes at most
            bad.append(InputError(path, f"odd or overlong payload {payload[:20]!r}", line=line))
            continue
        if fd and len(payload) // 2 not in FD_LENGTHS:
            bad.append(InputError(path, f"a CAN FD frame of {len(payload) // 2} bytes ({FD_TEXT})", line=line))
            continue
        frames.append((float(stamp), can_id, len(ident) == 8, _channel_of(iface), bytes.fromhex(payload), line))
    merged = merge(chunk, from_rows(frames, bad))
    merged.bad = chunk.bad + bad
    return merged


def _channel_of(iface: str) -> int:
    match = re.search(r"(\d+)$", iface)
    return int(match.group(1)) if match else -1
