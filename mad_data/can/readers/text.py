"""What the text readers (ASC, candump, panda CSV) share: blocks of whole lines read with a
bound on line length, and vectorised tokenizing and number parsing of those blocks."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, payload_rows
from mad_data.can.readers.base import DEFAULT_LIMITS, Limits, open_binary
from mad_data.core.errors import InputError

HEX = np.full(256, 255, np.uint8)
for _i, _c in enumerate(b"0123456789abcdef"):
    HEX[_c] = _i
for _i, _c in enumerate(b"ABCDEF"):
    HEX[_c] = 10 + _i
DIGIT = np.full(256, 255, np.uint8)
for _i, _c in enumerate(b"0123456789"):
    DIGIT[_c] = _i


def _pair_table() -> np.ndarray:
    """Two ASCII hex digits read as one little-endian uint16 → their byte value; 0xFFFF where
    either is no hex digit."""
    pair = np.arange(1 << 16)
    high, low = HEX[pair & 0xFF].astype(np.uint16), HEX[pair >> 8].astype(np.uint16)
    return np.where((high < 16) & (low < 16), high * 16 + low, 0xFFFF).astype(np.uint16)


PAIR = _pair_table()


def hex_bytes(chars: np.ndarray) -> np.ndarray:
    """``(n, 2k)`` (or ``(n, k, 2)``) ASCII hex digits → ``(n, k)`` byte values (uint16; above 255
    where not hex), two digits at a time by one table look-up."""
    pairs = int(np.prod(chars.shape[1:])) // 2
    return PAIR[np.ascontiguousarray(chars).view("<u2").reshape(chars.shape[0], pairs)]


def digits_value(digits: np.ndarray) -> np.ndarray:
    """The decimal value of rows of digit values (most significant row first), as float64:
    a matrix product, exact while the value is below 2**53."""
    weights = 10.0 ** np.arange(digits.shape[0] - 1, -1, -1)
    return weights @ digits.astype(np.float64)


def hex_digits(chars: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ASCII hex digits → (values, valid), by arithmetic (a lookup table is 40x slower here)."""
    decimal = chars - np.uint8(48)
    letter = (chars | np.uint8(0x20)) - np.uint8(97)
    is_decimal = decimal < 10
    valid = is_decimal | (letter < 6)
    return np.where(is_decimal, decimal, letter + np.uint8(10)), valid


def horner(digits: np.ndarray) -> np.ndarray:
    """The decimal value of digit rows, most significant row first."""
    value = np.zeros(digits.shape[1], np.int64)
    for row in digits:
        value = value * 10 + row
    return value


class Assembly:
    """Frames of a block's lines filled in by several passes (one per line layout), kept in
    line order without a sort."""

    def __init__(self, lines: int):
        self.found = np.zeros(lines, bool)
        self.t = np.zeros(lines)
        self.can_id = np.zeros(lines, np.uint32)
        self.extended = np.zeros(lines, bool)
        self.channel = np.zeros(lines, np.int32)
        self.length = np.zeros(lines, np.int32)
        self.data = np.zeros((lines, 8), np.uint8)

    def put(self, rows, t, can_id, extended, channel, length, data) -> None:
        if data.shape[1] > self.data.shape[1]:  # CAN FD payloads: widen
            self.data = np.pad(self.data, ((0, 0), (0, data.shape[1] - self.data.shape[1])))
        elif data.shape[1] < self.data.shape[1]:
            data = np.pad(data, ((0, 0), (0, self.data.shape[1] - data.shape[1])))
        self.found[rows] = True
        self.t[rows], self.can_id[rows], self.extended[rows] = t, can_id, extended
        self.channel[rows], self.length[rows] = channel, length
        if self.data.shape[1] == 8 and data.flags.c_contiguous:  # as uint64s: see payload_rows
            self.data.view("<u8").reshape(-1)[rows] = data.view("<u8").reshape(-1)
        else:
            self.data[rows] = data

    def chunk(self, numbers: np.ndarray) -> FrameChunk:
        rows = np.flatnonzero(self.found)
        return FrameChunk(
            self.t[rows],
            self.can_id[rows],
            self.extended[rows],
            self.channel[rows],
            self.length[rows],
            payload_rows(self.data, rows),
            numbers[rows],
        )


#: how many column layouts a text reader remembers, and tries on one block
MAX_LAYOUTS = 8
MAX_ATTEMPTS = 6


def by_layouts(block: bytes, line_start, line_end, rest: np.ndarray, layouts: list, learn, apply, learnable=None):
    """Fit the lines ``rest`` of a block to column layouts: ``apply(layout, rows)`` returns
    ``(ok, fields)`` for those rows; ``learn(text)`` a layout from one line, or ``None``;
    ``learnable(rows)``, when given, the rows worth learning from (lines of another kind that
    the layout's passes leave, such as ASC's CAN FD lines, cost a failing ``learn`` each).

    The layout that fitted last is tried first (the usual case: one pass per block); then,
    while lines are left, a layout learnt from the first of them that gives a new one (a log's
    time column widens as it goes, channels and ids change width). Yields ``(rows, ok, fields)``
    for each pass; the rows left over are returned by the generator (``StopIteration.value``)."""
    tried: list = []
    while rest.size and len(tried) < MAX_ATTEMPTS:
        layout = layouts[0] if layouts and not tried else None
        if layout is None:
            # the first lines left, and lines spread over the rest (the first may all be events)
            pool = rest if learnable is None else learnable(rest)
            for row in np.concatenate((pool[:50], pool[50 :: max(1, pool.size // 50)])).tolist():
                layout = learn(block[line_start[row] : line_end[row]])
                if layout is not None and layout not in tried:
                    break
                layout = None
            if layout is None:
                break
        tried.append(layout)
        ok, fields = apply(layout, rest)
        if ok.any():
            if layout in layouts:
                layouts.remove(layout)
            layouts.insert(0, layout)
            del layouts[MAX_LAYOUTS:]
        yield rest, ok, fields
        rest = rest[~ok]
    return rest


def layout_frames(block, buf, line_start, line_end, rest, numbers, layouts, learn, apply, origin=0.0, learnable=None):
    """``(chunk, leftover rows)``: the frames of the lines ``rest`` that column layouts fit
    (see :func:`by_layouts`; ``apply`` returns ``(ok, (t, channel, id, extended, length, data,
    frame))``, ``frame`` false for lines it recognised as no frame to keep: remote and error
    frames), in line order, times plus ``origin``. When the first layout fits every line (the
    usual case) its arrays are the chunk as they are."""
    passes = by_layouts(block, line_start, line_end, rest, layouts, learn, apply, learnable)
    fitted = []  # (rows, ok, fields) of the passes that fitted lines
    while True:
        try:
            rows, ok, fields = next(passes)
        except StopIteration as done:
            left = rest[:0] if done.value is None else done.value
            break
        if not fitted and rows.size == rest.size and ok.all():
            frame = fields[6]
            keep = slice(None) if frame.all() else np.flatnonzero(frame)
            return frames_of(fields, keep, numbers[rows[keep]], origin), rest[:0]
        if ok.any():
            fitted.append((rows, ok, fields))
    if len(fitted) == 1:  # one layout, and lines it leaves (CAN FD, events): no assembly needed
        rows, ok, fields = fitted[0]
        keep = np.flatnonzero(ok & fields[6])
        return frames_of(fields, keep, numbers[rows[keep]], origin), left
    # assembled over the rows tried, not the block's lines (the CAN FD passes see a few of them)
    out = Assembly(rest.size)
    for rows, ok, (t, channel, ident, extended, length, data, frame) in fitted:
        take = ok & frame
        at = np.searchsorted(rest, rows[take])  # rows of a pass: sorted, a subset of ``rest``
        out.put(at, t[take] + origin, ident[take], extended[take], channel[take], length[take], data[take])
    return out.chunk(numbers[rest]), left


def frames_of(fields, keep, where: np.ndarray, origin: float) -> FrameChunk:
    """The chunk of rows ``keep`` of ``(t, channel, id, extended, length, data, _)``, times plus
    ``origin``."""
    t, channel, ident, extended, length, data, _ = fields
    return FrameChunk(
        t[keep] + origin,
        ident[keep].astype(np.uint32),
        extended[keep],
        channel[keep].astype(np.int32),
        length[keep].astype(np.int32),
        payload_rows(data, keep),
        where,
    )


def decimal_digits(chars: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    values = chars - np.uint8(48)
    return values, values < 10


PAD = 64  # bytes of zeros the text parsers keep after a block, so fixed-width reads never run off


def gather(buf: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """``(n, width)`` bytes of ``buf`` from each start (zero past the end of ``buf``)."""
    starts = np.asarray(starts, np.int64)
    if buf.size >= width and (starts.size == 0 or (starts.min() >= 0 and starts.max() + width <= buf.size)):
        return np.lib.stride_tricks.sliding_window_view(buf, width)[starts]
    index = starts[:, None] + np.arange(width)
    inside = (index < buf.size) & (index >= 0)
    out = np.zeros(index.shape, np.uint8)
    out[inside] = buf[index[inside]]
    return out


def parse_hex(
    buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, max_digits: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Hex tokens → (uint64 values, ok mask). A token longer than ``max_digits`` is not ok."""
    lengths = ends - starts
    chars = gather(buf, starts, max_digits)
    digits, valid = hex_digits(chars)
    position = np.arange(max_digits)
    used = position[None, :] < lengths[:, None]
    ok = (lengths > 0) & (lengths <= max_digits) & ~np.any(used & ~valid, axis=1)
    value = np.zeros(starts.size, np.uint64)
    for k in range(max_digits):
        take = used[:, k]
        value = np.where(take, (value << np.uint64(4)) | digits[:, k].astype(np.uint64), value)
    return value, ok


def parse_decimal(
    buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, max_chars: int = 24
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unsigned decimal tokens ``123.456789`` → (whole seconds int64, fraction float64, ok).

    Whole and fractional parts are kept apart so that an absolute Unix time keeps its
    microseconds; the caller adds them after subtracting a common origin."""
    lengths = ends - starts
    chars = gather(buf, starts, max_chars)
    position = np.arange(max_chars)
    used = position[None, :] < lengths[:, None]
    is_dot = used & (chars == ord("."))
    dots = is_dot.sum(axis=1)
    digit = DIGIT[chars]
    ok = (lengths > 0) & (lengths <= max_chars) & (dots <= 1) & ~np.any(used & ~is_dot & (digit == 255), axis=1)
    dot_at = np.where(dots == 1, np.argmax(is_dot, axis=1), lengths)
    whole = np.zeros(starts.size, np.int64)
    fraction = np.zeros(starts.size, np.int64)
    scale = np.ones(starts.size, np.int64)
    for k in range(max_chars):
        take = used[:, k] & ~is_dot[:, k]
        value = digit[:, k].astype(np.int64)
        before = take & (k < dot_at)
        after = take & (k > dot_at)
        whole = np.where(before, whole * 10 + value, whole)
        fraction = np.where(after, fraction * 10 + value, fraction)
        scale = np.where(after, scale * 10, scale)
    ok &= (dot_at - 0 > 0) & (dot_at <= 18)
    return whole, fraction / scale, ok


@dataclass
class Tokens:
    """Whitespace-separated tokens of a block of text lines."""

    buf: np.ndarray
    line_start: np.ndarray  # byte offset where each line starts
    start: np.ndarray  # (lines, k) token start offsets, -1 where a line has fewer tokens
    end: np.ndarray
    count: np.ndarray  # tokens per line


def tokenize(block: bytes, max_tokens: int) -> Tokens:
    """Split a block of complete lines into up to ``max_tokens`` tokens per line."""
    buf = np.frombuffer(block, np.uint8)
    space = (buf == 32) | (buf == 9) | (buf == 13) | (buf == 10)
    newline = np.flatnonzero(buf == 10)
    lines = newline.size + (0 if buf.size and buf[-1] == 10 else 1) if buf.size else 0
    line_start = np.concatenate(([0], newline + 1))[:lines]
    before = np.concatenate(([True], space[:-1])) if buf.size else np.zeros(0, bool)
    after = np.concatenate((space[1:], [True])) if buf.size else np.zeros(0, bool)
    starts = np.flatnonzero(~space & before)
    ends = np.flatnonzero(~space & after) + 1
    line_of = np.searchsorted(newline, starts)  # lines end at their newline
    first = np.searchsorted(line_of, np.arange(lines))
    rank = np.arange(starts.size) - first[line_of]
    count = np.bincount(line_of, minlength=lines)
    keep = rank < max_tokens
    start = np.full((lines, max_tokens), -1, np.int64)
    end = np.full((lines, max_tokens), -1, np.int64)
    start[line_of[keep], rank[keep]] = starts[keep]
    end[line_of[keep], rank[keep]] = ends[keep]
    return Tokens(buf, line_start, start, end, count)


def read_blocks(handle, block_size: int = 8 << 20, max_line_bytes: int | None = None, path=None):
    """Blocks of complete lines from a binary file object, with the 1-based number of each
    block's first line. A caller that counts the lines itself can ``send`` the count back and
    spare the generator counting them again.

    A line still unfinished after ``max_line_bytes`` is an :class:`InputError` (the limit is
    ``can.max_line_bytes``); blocks of nothing but whitespace are counted and not yielded. The
    unfinished tail is kept as a list of pieces, so a file without newlines costs linear time."""
    line = 1
    pieces: list[bytes] = []  # the unfinished last line, as read
    pending = 0
    while True:
        data = handle.read(block_size)
        if not data:
            if pending:
                yield b"".join(pieces), line
            return
        cut = data.rfind(b"\n")
        if cut < 0:
            pieces.append(data)
            pending += len(data)
            if max_line_bytes is not None and pending > max_line_bytes:
                raise InputError(
                    path,
                    f"line longer than can.max_line_bytes = {max_line_bytes} bytes (no newline within that many bytes)",
                    line=line,
                )
            continue
        head = data[: cut + 1]
        block = b"".join(pieces) + head if pieces else head
        pieces = [data[cut + 1 :]] if cut + 1 < len(data) else []
        pending = len(data) - cut - 1
        if block.isspace():  # blank lines only: nothing to parse
            line += block.count(b"\n")
            continue
        counted = yield block, line  # a caller that has counted the block's lines may send the count
        line += counted if counted is not None else block.count(b"\n")


def check_line_lengths(
    path, line_start: np.ndarray, line_end: np.ndarray, first_line: int, max_line_bytes: int | None
) -> None:
    """An :class:`InputError` for the first line of a block longer than ``max_line_bytes``."""
    if max_line_bytes is None or line_start.size == 0 or int(line_end[-1]) - int(line_start[0]) <= max_line_bytes:
        return
    long = np.flatnonzero(line_end - line_start > max_line_bytes)
    if long.size:
        raise InputError(
            path, f"line longer than can.max_line_bytes = {max_line_bytes} bytes", line=first_line + int(long[0])
        )


@dataclass
class LineTokens:
    """The first few tokens of every line of a block, found without a per-line loop.

    ``start[k]``/``end[k]`` are the byte offsets of token ``k`` of each line (meaningless where
    ``count <= k``)."""

    buf: np.ndarray
    line_start: np.ndarray
    line_end: np.ndarray  # offset of the line's newline (or the block's end)
    count: np.ndarray
    start: list[np.ndarray]
    end: list[np.ndarray]


def block_lines(block: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(buf, line_start, line_end)``: the block followed by :data:`PAD` zero bytes, and where
    each line starts and ends (the offset of its newline, or the block's end)."""
    n = len(block)
    buf = np.frombuffer(block + bytes(PAD), np.uint8)
    newline = np.flatnonzero(buf[:n] == 10)
    line_end = newline if (n and block[-1] == 10) else np.append(newline, n)
    line_start = np.concatenate(([0], newline + 1))[: line_end.size]
    return buf, line_start, line_end


def not_blank(buf: np.ndarray, line_start: np.ndarray, line_end: np.ndarray) -> np.ndarray:
    """Rows of the lines that are not empty (nor a lone carriage return): blank lines cost one
    comparison each, not a parse."""
    length = line_end - line_start
    if line_start.size == 0 or length.min() > 1:
        return np.arange(line_start.size)
    return np.flatnonzero((length > 1) | ((length == 1) & (buf[line_start] != 13)))


def block_by_layouts(
    path, block, first_line, max_line_bytes, layouts, learn, apply, keep=None, origin=0.0, learnable=None
):
    """A block's lines and what column layouts make of them, the common start of the text
    readers: ``(buf, line_start, line_end, numbers, chunk, leftover rows)``. Lines over
    ``max_line_bytes`` are refused first; ``apply(buf, starts, ends, layout, keep)`` reads the
    rows a layout fits (see :func:`layout_frames`); ``learnable(buf, starts, rows)`` the rows
    a layout may be learnt from (see :func:`by_layouts`)."""
    buf, line_start, line_end = block_lines(block)
    check_line_lengths(path, line_start, line_end, first_line, max_line_bytes)
    numbers = np.arange(first_line, first_line + line_start.size, dtype=np.int64)
    chunk, rest = layout_frames(
        block,
        buf,
        line_start,
        line_end,
        not_blank(buf, line_start, line_end),
        numbers,
        layouts,
        learn,
        lambda layout, rows: apply(buf, line_start[rows], line_end[rows], layout, keep),
        origin,
        None if learnable is None else lambda rows: learnable(buf, line_start, rows),
    )
    return buf, line_start, line_end, numbers, chunk, rest


def line_tokens(block: bytes, first_k: int) -> LineTokens:
    """``buf`` is the block followed by :data:`PAD` zero bytes."""
    n = len(block)
    buf, line_start, line_end = block_lines(block)
    text = buf[:n]
    solid = text > 32
    edges = np.flatnonzero(solid[1:] != solid[:-1]) + 1  # token starts and ends alternate
    if n and solid[0]:
        edges = np.concatenate(([0], edges))
    if n and solid[-1]:
        edges = np.append(edges, n)
    starts, ends = edges[0::2], edges[1::2]
    first = np.searchsorted(starts, line_start)
    following = np.searchsorted(starts, line_end)
    count = following - first
    last = max(starts.size - 1, 0)
    start, end = [], []
    for k in range(first_k):
        at = np.minimum(first + k, last)
        start.append(starts[at] if starts.size else np.zeros(line_start.size, np.int64))
        end.append(ends[at] if ends.size else np.zeros(line_start.size, np.int64))
    return LineTokens(buf, line_start, line_end, count, start, end)


def parse_floats(
    buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, width: int = 24
) -> tuple[np.ndarray, np.ndarray]:
    """Decimal tokens → (float64, ok), converted by numpy's C string parser."""
    lengths = ends - starts
    chars = gather(buf, starts, width).copy()
    chars[np.arange(width)[None, :] >= lengths[:, None]] = 0
    digit_or_dot = (chars == 46) | ((chars >= 48) & (chars <= 57)) | (chars == 0)
    ok = (lengths > 0) & (lengths < width) & digit_or_dot.all(axis=1) & ((chars == 46).sum(axis=1) <= 1)
    chars[~ok] = 48  # "000…": converts, and is dropped by ok
    return chars.view(f"S{width}").reshape(-1).astype(np.float64), ok


def text_lines(path: Path, limits: Limits | None = None) -> Iterator[tuple[int, str]]:
    """``(number, text)`` of every line of a text log (gzip or not), read in bounded blocks:
    a line longer than ``can.max_line_bytes`` or a gzip past its inflated cap is an InputError."""
    limits = limits or DEFAULT_LIMITS
    with open_binary(path, limits) as handle:
        for block, first in read_blocks(handle, 1 << 20, limits.max_line_bytes, path):
            lines = block.split(b"\n")
            if lines and not lines[-1]:
                lines.pop()
            for offset, raw in enumerate(lines):
                if len(raw) > limits.max_line_bytes:
                    raise InputError(
                        path,
                        f"line longer than can.max_line_bytes = {limits.max_line_bytes} bytes",
                        line=first + offset,
                    )
                yield first + offset, raw.decode("utf-8", "replace")
