"""ASC CAN FD frame lines parsed in bulk: ``<t> CANFD <ch> Rx|Tx <id>[x] <brs> <esi> <dlc>
<length> <bytes…> …`` (the layout python-can and CANoe write when a frame has no symbolic
name).

The first tokens of each candidate line are found in a fixed window, the payload read as
two-digit hex pairs three columns apart, as wide as the longest payload. Only lines in that
strict form are taken; any other (a symbolic name, odd spacing, a payload that is not pairs of
hex digits) is left to the line-by-line parser, which reports what is wrong.
"""

from __future__ import annotations

import numpy as np

from mad_data.can.readers.text import HEX, PAIR, frames_of, gather, parse_floats

#: DLC → payload length of CAN FD
FD_LENGTH = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64], np.int64)
#: columns searched for the tokens before the payload
WINDOW = 160
TOKENS = 10  # time, CANFD, channel, direction, id, brs, esi, dlc, length, first data byte
_CANFD = np.frombuffer(b"CANFD", np.uint8)


def fd_lines(buf: np.ndarray, line_start: np.ndarray, line_end: np.ndarray, rows: np.ndarray, numbers, origin: float):
    """``(chunk, leftover rows)``: the CAN FD lines among ``rows`` in the strict form, parsed
    (those without data dropped, as python-can reads them as remote frames)."""
    if rows.size == 0:
        return None, rows
    head = gather(buf, line_start[rows], 32)
    candidate = (head[:, :-4] == 67) & (head[:, 1:-3] == 65) & (head[:, 2:-2] == 78)  # "CANFD" anywhere
    candidate = np.any(candidate & (head[:, 3:-1] == 70) & (head[:, 4:] == 68), axis=1)
    if not candidate.all():
        chunk, left = (
            fd_lines(buf, line_start, line_end, rows[candidate], numbers, origin)
            if candidate.any()
            else (None, rows[:0])
        )
        return chunk, np.sort(np.concatenate((rows[~candidate], left)))
    starts, ends = line_start[rows], line_end[rows]
    window = gather(buf, starts, WINDOW).copy()
    window[np.arange(WINDOW)[None, :] >= (ends - starts)[:, None]] = 0
    solid = window > 32
    begins = solid & ~np.concatenate((np.zeros((rows.size, 1), bool), solid[:, :-1]), axis=1)
    finishes = solid & ~np.concatenate((solid[:, 1:], np.zeros((rows.size, 1), bool)), axis=1)
    rank = np.cumsum(begins, axis=1)
    token_start = np.full((TOKENS, rows.size), -1, np.int64)
    token_end = np.full((TOKENS, rows.size), -1, np.int64)
    line = np.arange(rows.size)
    for marks, out, shift in ((begins, token_start, 0), (finishes, token_end, 1)):
        row, column = np.nonzero(marks)
        k = rank[row, column] - 1
        first = k < TOKENS
        out[k[first], row[first]] = column[first] + shift
    length_of = token_end - token_start
    ok = np.all(token_start[:9] >= 0, axis=0) & (token_end[8] > 0) & (token_end[8] < WINDOW)  # not cut by the window
    # "CANFD" as the second token
    ok &= length_of[1] == 5
    second = window[line[:, None], np.maximum(token_start[1], 0)[:, None] + np.arange(5)]
    ok &= np.all(second == _CANFD, axis=1)
    # direction Rx or Tx; brs and esi single 0/1; dlc one hex digit; length 1-2 decimal digits
    direction = window[line[:, None], np.maximum(token_start[3], 0)[:, None] + np.arange(2)]
    ok &= (length_of[3] == 2) & ((direction[:, 0] == 82) | (direction[:, 0] == 84)) & (direction[:, 1] == 120)
    for k in (5, 6):
        flag = window[line, np.maximum(token_start[k], 0)]
        ok &= (length_of[k] == 1) & ((flag == 48) | (flag == 49))
    dlc = HEX[window[line, np.maximum(token_start[7], 0)]].astype(np.int64)
    ok &= (length_of[7] == 1) & (dlc < 16)
    tens, units = (window[line, np.maximum(token_start[8] + j, 0)] - np.uint8(48) for j in (0, 1))
    two = length_of[8] == 2
    ok &= (tens < 10) & (~two | (units < 10)) & ((length_of[8] == 1) | two)
    length = np.where(two, tens.astype(np.int64) * 10 + units, tens.astype(np.int64))
    ok &= FD_LENGTH[np.minimum(dlc, 15)] == length
    # the id: 1-8 hex digits, optionally x; the channel: decimal digits
    id_chars = window[line[:, None], np.maximum(token_start[4], 0)[:, None] + np.arange(9)]
    last = id_chars[line, np.clip(length_of[4] - 1, 0, 8)]
    extended = (last == 120) | (last == 88)
    digits = length_of[4] - extended
    ok &= (digits >= 1) & (digits <= 8)
    values = HEX[id_chars[:, :8]].astype(np.uint64)
    used = np.arange(8)[None, :] < digits[:, None]
    ok &= np.all(~used | (values < 16), axis=1)
    ident = np.zeros(rows.size, np.uint64)
    for k in range(8):
        ident = np.where(used[:, k], (ident << np.uint64(4)) | np.where(used[:, k], values[:, k], 0), ident)
    chars = window[line[:, None], np.maximum(token_start[2], 0)[:, None] + np.arange(4)]
    channel_used = np.arange(4)[None, :] < length_of[2][:, None]
    channel_digits = chars - np.uint8(48)
    ok &= (length_of[2] >= 1) & (length_of[2] <= 4) & np.all(~channel_used | (channel_digits < 10), axis=1)
    channel = np.zeros(rows.size, np.int64)
    for k in range(4):
        channel = np.where(channel_used[:, k], channel * 10 + channel_digits[:, k], channel)
    t, ok_t = parse_floats(buf, starts + np.maximum(token_start[0], 0), starts + token_end[0])
    ok &= ok_t
    remote = ok & (length == 0)  # python-can reads a CAN FD line without data as a remote frame: dropped
    take = np.flatnonzero(ok & ~remote)
    # the payload: ``HH HH …`` from the token after the length, one space apart, then the end or a space
    width = int(length[take].max()) if take.size else 0
    data = np.zeros((take.size, max(width, 8)), np.uint8)
    if take.size and width:
        first = starts[take] + np.where(token_start[9][take] >= 0, token_start[9][take], WINDOW)
        part = np.ascontiguousarray(gather(buf, first, 3 * width))
        pairs = PAIR[np.ndarray((take.size, width), "<u2", part, strides=(3 * width, 3))]
        n_bytes = length[take]
        byte = np.arange(width)[None, :]
        used = byte < n_bytes[:, None]
        separators = part[:, 2::3][:, : width - 1] if width > 1 else np.zeros((take.size, 0), np.uint8)
        fine = np.all(~used | (pairs < 256), axis=1) & (token_start[9][take] >= 0)
        fine &= np.all((byte[:, : width - 1] >= (n_bytes - 1)[:, None]) | (separators == 32), axis=1)
        end = first + 3 * n_bytes - 1
        fine &= (n_bytes == 0) | (end == ends[take]) | ((end < ends[take]) & (buf[np.minimum(end, buf.size - 1)] <= 32))
        data[:, :width] = np.where(used, pairs, 0).astype(np.uint8)
        take, data = take[fine], data[fine]
    taken = remote.copy()
    taken[take] = True
    full = np.zeros((rows.size, data.shape[1]), np.uint8)
    full[take] = data
    chunk = frames_of((t, channel, ident, extended, length, full, None), take, numbers[rows[take]], origin)
    return chunk, rows[~taken]
