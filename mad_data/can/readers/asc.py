"""Vector ASC, parsed straight into arrays.

Classic CAN frame lines (``<time> <channel> <id>[x] Rx|Tx d <dlc> <bytes…>``) are parsed in
bulk with numpy; CAN FD lines one by one (they are rare and their columns vary); header, comment
and event lines are recognised and skipped; anything else is a bad line. Times are relative to
the ``Begin Triggerblock`` date, read as UTC (see :func:`mad_data.can.logs.asc_start`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, parse_decimal, parse_hex, read_blocks, token_equals, tokenize
from mad_data.can.logs import _ASC_FD, _ASC_FRAME, _ASC_HEADER, _asc_dlc_problem, asc_start
from mad_data.can.readers.base import open_binary
from mad_data.errors import InputError

MAX_TOKENS = 14  # time, channel, id, direction, d, dlc, 8 bytes
_FD_DLC = {9: 12, 10: 16, 11: 20, 12: 24, 13: 32, 14: 48, 15: 64}


def iter_chunks(path: Path, block_size: int = 8 << 20):
    start = asc_start(path)
    with open_binary(path) as handle:
        for block, first_line in read_blocks(handle, block_size):
            yield _parse_block(path, block, first_line, start)


def _parse_block(path: Path, block: bytes, first_line: int, origin: float) -> FrameChunk:
    tokens = tokenize(block, MAX_TOKENS)
    count = tokens.count
    lines = count.size
    numbers = np.arange(first_line, first_line + lines, dtype=np.int64)
    frame = (count >= 6) & token_equals(tokens, 3, (b"Rx", b"Tx")) & token_equals(tokens, 4, (b"d",))
    rows = np.flatnonzero(frame)
    buf = tokens.buf
    whole, fraction, ok_t = parse_decimal(buf, tokens.start[rows, 0], tokens.end[rows, 0])
    channel, _, ok_c = parse_decimal(buf, tokens.start[rows, 1], tokens.end[rows, 1], 3)
    id_end = tokens.end[rows, 2]
    last = buf[np.maximum(id_end - 1, 0)]
    extended = (last == ord("x")) | (last == ord("X"))
    can_id, ok_i = parse_hex(buf, tokens.start[rows, 2], id_end - extended, 8)
    dlc, ok_d = parse_hex(buf, tokens.start[rows, 5], tokens.end[rows, 5], 1)
    dlc = dlc.astype(np.int64)
    ok = ok_t & ok_c & ok_i & ok_d & (dlc <= 8) & (count[rows] >= 6 + dlc)
    data = np.zeros((rows.size, 8), np.uint8)
    for k in range(8):
        needed = ok & (dlc > k)
        byte, ok_b = parse_hex(buf, np.maximum(tokens.start[rows, 6 + k], 0), tokens.end[rows, 6 + k], 2)
        two = (tokens.end[rows, 6 + k] - tokens.start[rows, 6 + k]) == 2
        ok &= ~needed | (ok_b & two)
        data[:, k] = np.where(needed, byte, 0).astype(np.uint8)
    # channel is decimal in ASC: reject hex letters
    chan_text_ok = _decimal_only(buf, tokens.start[rows, 1], tokens.end[rows, 1])
    ok &= chan_text_ok
    good = rows[ok]
    bad_rows = np.setdiff1d(np.flatnonzero(count > 0), good)
    t = (whole[ok] + fraction[ok]) + origin
    chunk = FrameChunk(t, can_id[ok].astype(np.uint32), extended[ok], channel[ok].astype(np.int32),
                       dlc[ok].astype(np.int32), data[ok], numbers[good])
    extra = _other_lines(path, block, tokens, bad_rows, numbers, origin)
    if extra is not None:
        chunk = _merge(chunk, extra)
    return chunk


def _decimal_only(buf, starts, ends) -> np.ndarray:
    ok = np.ones(starts.size, bool)
    for k in range(3):
        inside = starts + k < ends
        char = buf[np.minimum(starts + k, buf.size - 1)]
        ok &= ~inside | ((char >= 48) & (char <= 57))
    return ok


def _other_lines(path, block, tokens, rows, numbers, origin):
    """Lines the bulk parser did not take: headers and events are skipped, CAN FD frames parsed
    one by one, anything else reported as a bad line."""
    if rows.size == 0:
        return None
    starts = tokens.line_start
    bad: list[InputError] = []
    fd: list[tuple] = []
    for row in rows.tolist():
        end = starts[row + 1] if row + 1 < starts.size else len(block)
        text = block[starts[row]:end].decode("utf-8", "replace").rstrip("\r\n")
        line = int(numbers[row])
        if _ASC_FD.match(text):
            parsed = _parse_fd(text)
            if parsed is None:
                bad.append(InputError(path, f"not a CAN FD frame line: {text[:60]!r}", line=line))
            else:
                fd.append((*parsed, line))
            continue
        if _ASC_HEADER.match(text) or not text.strip():
            continue
        parts = text.split()
        if len(parts) >= 5 and parts[4].lower() == "r" and _ASC_FRAME.match(text):
            continue  # a remote frame: no data to decode
        problem = _asc_dlc_problem(text) if re.match(r"^\s*\d", text) else None
        bad.append(InputError(path, problem or f"not an ASC header, event or CAN frame line: {text[:60]!r}", line=line))
    if not fd:
        return FrameChunk(np.zeros(0), np.zeros(0, np.uint32), np.zeros(0, bool), np.zeros(0, np.int32),
                          np.zeros(0, np.int32), np.zeros((0, 8), np.uint8), np.zeros(0, np.int64), bad)
    width = max(8, max(len(f[4]) for f in fd))
    data = np.zeros((len(fd), width), np.uint8)
    for i, f in enumerate(fd):
        data[i, : len(f[4])] = np.frombuffer(f[4], np.uint8)
    return FrameChunk(np.array([f[0] + origin for f in fd]), np.array([f[1] for f in fd], np.uint32),
                      np.array([f[2] for f in fd], bool), np.array([f[3] for f in fd], np.int32),
                      np.array([len(f[4]) for f in fd], np.int32), data, np.array([f[5] for f in fd], np.int64), bad)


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
        payload = bytes(int(b, 16) for b in rest[4:4 + length])
    except (ValueError, IndexError):
        return None
    if len(payload) != length or _FD_DLC.get(dlc, dlc) != length:
        return None
    return t, can_id, extended, channel, payload


def _merge(a: FrameChunk, b: FrameChunk) -> FrameChunk:
    width = max(a.data.shape[1], b.data.shape[1])

    def pad(data):
        return np.pad(data, ((0, 0), (0, width - data.shape[1])))

    order = np.argsort(np.concatenate((a.where, b.where)), kind="stable")
    return FrameChunk(
        np.concatenate((a.t, b.t))[order], np.concatenate((a.can_id, b.can_id))[order],
        np.concatenate((a.extended, b.extended))[order], np.concatenate((a.channel, b.channel))[order],
        np.concatenate((a.length, b.length))[order], np.concatenate((pad(a.data), pad(b.data)))[order],
        np.concatenate((a.where, b.where))[order], a.bad + b.bad)
