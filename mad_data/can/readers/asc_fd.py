"""ASC CAN FD frame lines parsed in bulk: ``<t> CANFD <ch> Rx|Tx <id>[x] <brs> <esi> <dlc>
<length> <bytes…> …`` (the layout python-can and CANoe write when a frame has no symbolic
name).

Lines whose writer pads the fields to fixed widths (python-can and CANoe do) are read by
column arithmetic first, as the classic lines are: a :class:`FdLayout` learnt from one line
(an extended id one column wider gives a second), checked column by column on every line. The
others are tokenized: the first tokens of each candidate line are found in a fixed window, the
payload read as two-digit hex pairs three columns apart, as wide as the longest payload. Only
lines in that strict form are taken; any other (a symbolic name, odd spacing, a payload that is
not pairs of hex digits) is left to the line-by-line parser, which reports what is wrong.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

import numpy as np

from mad_data.can.readers.text import HEX, PAIR, digits_value, frames_of, gather, layout_frames, parse_floats

#: DLC → payload length of CAN FD
FD_LENGTH = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64], np.int64)
#: columns searched for the tokens before the payload
WINDOW = 160
TOKENS = 10  # time, CANFD, channel, direction, id, brs, esi, dlc, length, first data byte
_CANFD = np.frombuffer(b"CANFD", np.uint8)


def fd_lines(
    buf: np.ndarray, line_start: np.ndarray, line_end: np.ndarray, rows: np.ndarray, numbers, origin: float, keep=None
):
    """``(chunk, leftover rows)``: the CAN FD lines among ``rows`` in the strict form, parsed
    (those without data dropped, as python-can reads them as remote frames). ``keep(ids,
    extended)``: the frames whose payloads are wanted; the others keep their time, id and length
    and a zero payload that was not read (so FD traffic nobody decodes leaves the chunk 8 wide)."""
    if rows.size == 0:
        return None, rows
    candidate = says_canfd(buf, line_start[rows])
    if not candidate.all():
        chunk, left = (
            fd_lines(buf, line_start, line_end, rows[candidate], numbers, origin, keep)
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
    frame = ok & ~remote
    unread = np.zeros(rows.size, bool)  # frames whose payloads nobody wants: taken unread
    if keep is not None and frame.any():
        unread = frame & ~keep(ident, extended)
    take = np.flatnonzero(frame & ~unread)
    # the payload: ``HH HH …`` from the token after the length, one space apart, then the end or a space
    first = starts[take] + np.where(token_start[9][take] >= 0, token_start[9][take], WINDOW)
    data, fine = fd_payloads(buf, first, ends[take], length[take])
    fine &= token_start[9][take] >= 0
    take, data = take[fine], data[fine]
    taken = remote | unread
    taken[take] = True
    full = np.zeros((rows.size, data.shape[1] if take.size else 8), np.uint8)
    if take.size:
        full[take] = data
    take = np.flatnonzero(taken & ~remote)
    chunk = frames_of((t, channel, ident, extended, length, full, None), take, numbers[rows[take]], origin)
    return chunk, rows[~taken]


def says_canfd(buf: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Where the lines starting at ``starts`` have ``CANFD`` in their first 32 characters."""
    head = gather(buf, starts, 32)
    candidate = (head[:, :-4] == 67) & (head[:, 1:-3] == 65) & (head[:, 2:-2] == 78)
    return np.any(candidate & (head[:, 3:-1] == 70) & (head[:, 4:] == 68), axis=1)


def fd_payloads(buf: np.ndarray, first: np.ndarray, ends: np.ndarray, n_bytes: np.ndarray):
    """``(data, fine)``: payloads of ``n_bytes`` bytes written ``HH HH …`` from ``first``, one
    space apart, then the line's end (``ends``) or a space; ``data`` as wide as the longest (at
    least 8), ``fine`` where the text is in that form."""
    width = int(n_bytes.max()) if n_bytes.size else 0
    data = np.zeros((n_bytes.size, max(width, 8)), np.uint8)
    fine = np.ones(n_bytes.size, bool)
    if n_bytes.size and width:
        part = np.ascontiguousarray(gather(buf, first, 3 * width))
        pairs = PAIR[np.ndarray((n_bytes.size, width), "<u2", part, strides=(3 * width, 3))]
        byte = np.arange(width)[None, :]
        used = byte < n_bytes[:, None]
        separators = part[:, 2::3][:, : width - 1] if width > 1 else np.zeros((n_bytes.size, 0), np.uint8)
        fine = np.all(~used | (pairs < 256), axis=1)
        fine &= np.all((byte[:, : width - 1] >= (n_bytes - 1)[:, None]) | (separators == 32), axis=1)
        end = first + 3 * n_bytes - 1
        fine &= (n_bytes == 0) | (end == ends) | ((end < ends) & (buf[np.minimum(end, buf.size - 1)] <= 32))
        data[:, :width] = np.where(used, pairs, 0).astype(np.uint8)
    return data, fine


@dataclass(frozen=True)
class FdLayout:
    """Columns of a CAN FD line written with padded fields and no symbolic name:
    ``<time> CANFD <ch> Rx|Tx <id>[x] <brs> <esi> <dlc> <length> <bytes…>``, the channel, id and
    length right-aligned in their fields, only spaces between the id and ``brs``."""

    first: int  # first column of the time
    dot: int
    decimals: int
    canfd: int
    channel_end: int
    direction: int
    id_end: int
    brs: int  # esi at brs + 2, the dlc at brs + 4, the length in brs + 6 .. brs + 8

    @property
    def head(self) -> int:
        return self.brs + 9  # up to the space after the length


_FD_LINE = re.compile(
    rb"^( *)(\d+)\.(\d+) (CANFD) +(\d+) (?:Rx|Tx) +[0-9A-Fa-f]{1,8}[xX]? +([01]) [01] [0-9A-Fa-f] +\d{1,2}\b"
)


def learn_fd(text: bytes) -> FdLayout | None:
    """The layout of one CAN FD line, if its fields sit where padding puts them."""
    match = _FD_LINE.match(text)
    if not match or len(match.group(3)) > 9:
        return None
    direction = match.end(5) + len(text[match.end(5) :]) - len(text[match.end(5) :].lstrip(b" "))
    at = direction + 3
    while text[at : at + 1] == b" ":
        at += 1
    id_end = text.index(b" ", at)
    if text[direction + 2 : direction + 3] != b" " or match.end(5) > id_end:
        return None
    return FdLayout(
        match.start(2),
        match.end(2),
        len(match.group(3)),
        match.start(4),
        match.end(5),
        direction,
        id_end,
        match.start(6),
    )


def _right_aligned(col: np.ndarray, digit_table: np.ndarray, base: int):
    """``(value, ok)`` of fields of digits right-aligned in columns (rows of ``col``): leading
    spaces, then at least one digit, none of them a space."""
    value = np.take(digit_table, col)
    is_digit = value < base
    space = col == 32
    ok = np.all(is_digit | space, axis=0) & is_digit[-1]
    if col.shape[0] > 1:
        ok &= ~np.any(is_digit[:-1] & space[1:], axis=0)
    # one matrix product, not a multiply-add per column (the few hundred CAN FD lines of a block
    # make this a fixed cost per call); exact in float64: at most 9 hex digits, below 2**53
    weights = float(base) ** np.arange(col.shape[0] - 1, -1, -1)
    return (weights @ np.where(is_digit, value, np.uint8(0))).astype(np.uint64), ok


_DECIMAL = np.full(256, 255, np.uint8)
_DECIMAL[48:58] = np.arange(10)


@functools.lru_cache(maxsize=64)
def _fixed_columns(layout: FdLayout) -> tuple[np.ndarray, np.ndarray]:
    """``(columns, characters)`` of a layout's columns that hold one fixed character, the
    characters as a column vector."""
    d, b = layout.direction, layout.brs
    fixed = {layout.dot: b".", layout.dot + 1 + layout.decimals: b" ", layout.channel_end: b" "}
    fixed.update({layout.canfd + k: b"CANFD "[k : k + 1] for k in range(6)})
    fixed.update({d + 1: b"x", d + 2: b" ", b + 1: b" ", b + 3: b" ", b + 5: b" "})
    fixed.update({column: b" " for column in range(layout.id_end, b)})
    columns = np.array(sorted(fixed), np.intp)
    chars = np.frombuffer(b"".join(fixed[c] for c in sorted(fixed)), np.uint8)[:, None]
    return columns, chars


def by_fd_layout(buf: np.ndarray, line_start: np.ndarray, line_end: np.ndarray, layout: FdLayout, keep=None):
    """``(ok, (time, channel, id, extended, length, data, frame))`` of CAN FD lines in ``layout``;
    ``frame`` false for lines without data (python-can reads them as remote frames: dropped).
    ``keep(ids, extended)``: the frames whose payloads are read; the others' are zero."""
    col = np.ascontiguousarray(gather(buf, line_start, layout.head).T)
    length_of = line_end - line_start
    space = np.uint8(32)
    # the columns that hold one fixed character (the dot, ``CANFD``, the spaces between fields,
    # the x of Rx/Tx) checked in one comparison: a fixed cost per call saved, not per line
    fixed, chars = _fixed_columns(layout)
    ok = (length_of >= layout.brs + 8) & np.all(col[fixed] == chars, axis=0)
    whole, fine = _right_aligned(col[: layout.dot], _DECIMAL, 10)
    ok &= fine & (col[layout.first : layout.dot] != space).all(axis=0)
    value = col[layout.dot + 1 : layout.dot + 1 + layout.decimals] - np.uint8(48)
    ok &= (value < 10).all(axis=0)
    channel, fine = _right_aligned(col[layout.canfd + 6 : layout.channel_end], _DECIMAL, 10)
    ok &= fine
    d = layout.direction
    ok &= (col[d] == 82) | (col[d] == 84)
    field = col[d + 3 : layout.id_end]
    extended = (field[-1] | np.uint8(0x20)) == 120
    digits = field.copy()  # an extended id's digits moved one column right, over its x
    if extended.any() and field.shape[0] > 1:
        digits[1:, extended] = field[:-1, extended]
        digits[0, extended] = space
    ident, fine = _right_aligned(digits, HEX, 16)
    ok &= fine & (np.add.reduce(digits != space, axis=0, dtype=np.uint8) <= 8)
    b = layout.brs
    for flag in (col[b], col[b + 2]):
        ok &= (flag == 48) | (flag == 49)
    dlc = np.take(HEX, col[b + 4]).astype(np.int64)
    ok &= dlc < 16
    length, fine = _right_aligned(col[b + 6 : b + 8], _DECIMAL, 10)
    length = length.astype(np.int64)
    ok &= fine & (col[b + 8] <= space) & (FD_LENGTH[np.minimum(dlc, 15)] == length)
    frame = ok & (length > 0)  # python-can reads a CAN FD line without data as a remote frame
    wanted = np.flatnonzero(frame if keep is None else frame & keep(ident, extended))
    data, fine = fd_payloads(buf, line_start[wanted] + b + 9, line_end[wanted], length[wanted])
    ok[wanted] &= fine
    full = np.zeros((ok.size, data.shape[1]), np.uint8)
    full[wanted] = data
    seconds = whole.astype(np.float64) + digits_value(value) / (10.0**layout.decimals)
    return ok, (seconds, channel.astype(np.int64), ident, extended, length, full, frame)


def fd_layout_lines(buf, line_start, line_end, rows, numbers, origin: float, layouts: list, keep=None):
    """``(chunk, leftover rows)``: the CAN FD lines among ``rows`` that the layouts in
    ``layouts`` (learnt here as needed, kept for the next block) fit."""
    return layout_frames(
        buf,
        buf,
        line_start,
        line_end,
        rows,
        numbers,
        layouts,
        lambda text: learn_fd(text.tobytes()),
        lambda layout, chosen: by_fd_layout(buf, line_start[chosen], line_end[chosen], layout, keep),
        origin,
    )
