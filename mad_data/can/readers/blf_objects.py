"""The frames of a BLF's inflated object stream, gathered in bulk once the objects are found
(:mod:`mad_data.can.readers.blf` finds them).

CAN_MESSAGE and CAN_MESSAGE2 objects, CAN_FD_MESSAGE and CAN_FD_MESSAGE_64 are told apart by
the type in their header and decoded group by group: the fixed fields as 32-bit words (or
bytes, for a writer that does not align objects), the payloads of each group as one strided
gather as wide as that group's longest payload. Other objects (error frames, events, …) are
skipped; remote frames are dropped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers.text import gather

CAN_MESSAGE, CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_FD_MESSAGE_64 = 1, 86, 100, 101
FRAME_KINDS = (CAN_MESSAGE, CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_FD_MESSAGE_64)
#: where the payload starts in each kind's body (after the object header)
DATA_OFFSET = {CAN_MESSAGE: 8, CAN_MESSAGE2: 8, CAN_FD_MESSAGE: 20, CAN_FD_MESSAGE_64: 40}
MAX_PAYLOAD = 64
#: the first k bytes of a little-endian uint64, k = 0..8
BYTE_MASK = np.array([(1 << (8 * k)) - 1 for k in range(9)], "<u8")


def u16(buf, at):
    return buf[at].astype(np.uint32) | (buf[at + 1].astype(np.uint32) << 8)


def u32(buf, at):
    return (
        buf[at].astype(np.uint32)
        | (buf[at + 1].astype(np.uint32) << 8)
        | (buf[at + 2].astype(np.uint32) << 16)
        | (buf[at + 3].astype(np.uint32) << 24)
    )


def u64(buf, at):
    return u32(buf, at).astype(np.uint64) | (u32(buf, at + 4).astype(np.uint64) << np.uint64(32))


def _times(flags: np.ndarray, stamp: np.ndarray, start: float) -> np.ndarray:
    """Seconds from the object timestamps: flag 1 counts 10 µs, anything else nanoseconds."""
    stamp = stamp.astype(np.float64)
    ten_microseconds = flags == 1
    if not ten_microseconds.any():
        return stamp * 1e-9 + start
    if ten_microseconds.all():
        return stamp * 1e-5 + start
    return start + np.where(ten_microseconds, stamp * 1e-5, stamp * 1e-9)


def _payloads(
    buf: np.ndarray, data_at: np.ndarray, length: np.ndarray, object_end: np.ndarray, classic: np.ndarray
) -> np.ndarray:
    """``(n, width)`` payloads, zero past each frame's length and its object's end: classic
    frames as one 8-byte gather, CAN FD frames as one gather as wide as their longest."""
    n = data_at.size
    fd_rows = np.flatnonzero(~classic)
    longest = int(length[fd_rows].max()) if fd_rows.size else 0
    width = max(8, min(longest, MAX_PAYLOAD))
    data = np.zeros((n, width), np.uint8)
    for rows, span in ((np.flatnonzero(classic), 8), (fd_rows, width)):
        if rows.size == 0:
            continue
        column = np.arange(span)
        block = gather(buf, data_at[rows], span)
        inside = (column < length[rows, None]) & (data_at[rows, None] + column < object_end[rows, None])
        part = np.where(inside, block, np.uint8(0))
        if rows.size == n:
            data[:, :span] = part
        else:
            data[rows, :span] = part
    return data


def _data_end(size: np.ndarray, ext_offset: np.ndarray) -> np.ndarray:
    """Where each object's data field ends, from its start: its size, or for a CAN_FD_MESSAGE_64
    with an extended-data part (CANoe writes one) that part's offset. A frame whose valid-byte
    count runs past it is padded with zeros, as CANoe, binlog.dll and python-can do."""
    return np.where(ext_offset > 0, ext_offset, size).astype(np.int64)


def _frames(t, raw_id, channel, length, data, remote, frames: int) -> FrameChunk:
    """The chunk of the objects not ``remote`` (nor otherwise dropped): one index array taken
    from every field, an 8-byte payload row as one uint64."""
    keep: slice | np.ndarray
    if not remote.any():
        keep = slice(None)
    else:
        keep = np.flatnonzero(~remote)
        raw_id = raw_id[keep]
        t, channel, length = t[keep], channel[keep], length[keep]
        if data.shape[1] == 8 and data.flags.c_contiguous:
            data = data.view("<u8").reshape(-1)[keep].view(np.uint8).reshape(-1, 8)
        else:
            data = data[keep]
        keep = slice(None)
    chunk = FrameChunk(
        t,
        (raw_id & 0x1FFFFFFF).astype(np.uint32),
        (raw_id & 0x80000000) != 0,
        channel.astype(np.int32),
        length.astype(np.int32),
        data,
        np.zeros(0, np.int64),
        where_kind="frame",
    )
    chunk.where = np.arange(frames, frames + len(chunk), dtype=np.int64)
    return chunk


def gather_uniform(
    path: Path, words: np.ndarray, padded: bytes, at: np.ndarray, stride: int, start: float, frames: int, keep=None
) -> FrameChunk:
    """Objects of one size one after the other: the stream is a table, read column by column."""
    n = at.size
    table = words[: n * stride].reshape(n, stride)
    header_size = int(table[0, 1] & 0xFFFF)
    kinds = table[:, 3]
    versions = table[:, 1] >> 16
    if not (
        np.all(kinds == kinds[0])
        and kinds[0] in (CAN_MESSAGE, CAN_MESSAGE2)
        and np.all(versions == versions[0])
        and versions[0] in (1, 2)
        and np.all((table[:, 1] & 0xFFFF) == header_size)
        and header_size % 4 == 0
    ):
        return gather_aligned(path, words, padded, at, start, frames, keep)
    stamp = table[:, 6].astype(np.uint64) | (table[:, 7].astype(np.uint64) << np.uint64(32))
    t = _times(table[:, 4], stamp, start)
    body = header_size // 4
    first = table[:, body]
    length = np.minimum((first >> 24).astype(np.int32), 8)
    data = np.ascontiguousarray(table[:, body + 2 : body + 4]).view(np.uint8).reshape(n, 8)
    if not np.all(length == 8):
        data = data.copy()
        data[np.arange(8)[None, :] >= length[:, None]] = 0
    remote = (first & 0x800000) != 0
    return _frames(t, table[:, body + 1], first & 0xFFFF, length, data, remote, frames)


class _Words:
    """The 32-bit words of the objects at word offsets ``w``: when every object's header has one
    size (the usual case) one gather of each object's first words into a table, read column by
    column, instead of a random-access gather per field."""

    SPAN = 9  # words of an object's body read (CAN_FD_MESSAGE_64's extended-data offset is the 9th)

    def __init__(self, words: np.ndarray, w: np.ndarray, header_words: np.ndarray):
        self.words, self.w, self.header_words = words, w, header_words
        self.table = None
        if w.size and header_words.min() == header_words.max():
            self.hw = int(header_words[0])
            span = self.hw + self.SPAN
            fits = int(np.searchsorted(w, words.size - span, side="right"))  # w is sorted: a prefix fits
            table = np.empty((w.size, span), words.dtype)
            table[:fits] = np.lib.stride_tricks.sliding_window_view(words, span)[w[:fits]]
            if fits < w.size:  # the last objects, near the stream's end
                table[fits:] = np.take(words, w[fits:, None] + np.arange(span), mode="clip")
            self.table = table

    def head(self, k: int) -> np.ndarray:
        return self.table[:, k] if self.table is not None else self.words[self.w + k]

    def body(self, k: int) -> np.ndarray:
        if self.table is not None:
            return self.table[:, self.hw + k]
        return self.words[np.minimum(self.w + self.header_words + k, self.words.size - 1)]

    def body_at(self) -> np.ndarray:
        """Word offsets of the bodies."""
        return self.w + self.header_words

    def take(self, rows: np.ndarray) -> _Words:
        out = _Words.__new__(_Words)
        out.words, out.w, out.header_words = self.words, self.w[rows], self.header_words[rows]
        out.table = None if self.table is None else self.table[rows]
        out.hw = getattr(self, "hw", 0)
        return out


def gather_aligned(
    path: Path, words: np.ndarray, padded: bytes, at: np.ndarray, start: float, frames: int, keep=None
) -> FrameChunk:
    """Fields of objects on 4-byte boundaries, read as 32-bit words; ``keep(ids, extended)``: the
    CAN FD frames whose payloads are wanted (the others' are zero).

    Every field is read for every object and the objects that are no frame (error frames,
    events) or remote frames dropped once at the end: one selection, not one per kind of object
    to skip (in a mixed log that filtering cost more than reading the fields)."""
    w = at // 4
    head = words[w + 1]
    header_size = (head & 0xFFFF).astype(np.int64)
    if np.any(header_size % 4):
        return gather_bytes(path, np.frombuffer(padded, np.uint8), at, start, frames)
    kind = words[w + 3]
    frame = np.isin(kind, FRAME_KINDS) & ((head >> 16) - 1 <= 1)  # header version 1 or 2
    stamp = words[w + 6].astype(np.uint64) | (words[w + 7].astype(np.uint64) << np.uint64(32))
    t = _times(words[w + 4], stamp, start)
    # (an object that is no frame may end before its would-be fields: read within the stream, dropped)
    body = np.minimum(w + header_size // 4, words.size - 4)
    first = words[body]
    raw_id = words[body + 1]
    classic = (kind == CAN_MESSAGE) | (kind == CAN_MESSAGE2)
    fourth = words[body + 3]  # a classic frame's last data word; CAN_FD_MESSAGE: valid bytes in bits 16-23; _64: flags
    if classic.all():
        length = np.minimum((first >> 24).astype(np.int32), 8)
        payload = np.empty((at.size, 2), "<u4")
        payload[:, 0] = words[body + 2]
        payload[:, 1] = fourth
        data = payload.view(np.uint8).reshape(at.size, 8)
        data[np.arange(8)[None, :] >= length[:, None]] = 0
        return _frames(t, raw_id, first & 0xFFFF, length, data, ~frame | ((first & 0x800000) != 0), frames)
    fd, fd64 = kind == CAN_FD_MESSAGE, kind == CAN_FD_MESSAGE_64
    drop = ~frame | np.where(fd64, (fourth & 0x10) != 0, (first & 0x800000) != 0)  # remote frames too
    channel = np.where(fd64, first & 0xFF, first & 0xFFFF)
    fd_valid = np.minimum((fourth >> 16) & 0xFF, MAX_PAYLOAD)  # python-can: at most the 64 bytes there are
    length = np.where(classic, np.minimum(first >> 24, 8), np.where(fd, fd_valid, (first >> 16) & 0xFF))
    wide = ~classic & ~drop
    if keep is not None and wide.any():
        # CAN FD frames nobody decodes keep their length, not their payload: the chunk stays 8 wide
        wide &= keep(raw_id & 0x1FFFFFFF, (raw_id & 0x80000000) != 0)
    fetch = np.where(classic | wide, length, 0).astype(np.int64)
    fd_rows = np.flatnonzero(wide)
    data_w = body[fd_rows] + np.where(fd[fd_rows], 5, 10)
    ext_offset = np.where(fd64[fd_rows], words[np.minimum(body[fd_rows] + 8, words.size - 1)] >> 24, 0)
    object_end = w[fd_rows] * 4 + _data_end(words[w[fd_rows] + 2], ext_offset)
    data = _word_payloads(words, (words[body + 2], fourth), fetch, fd_rows, data_w, object_end)
    return _frames(t, raw_id, channel, length, data, drop, frames)


def _word_payloads(
    words: np.ndarray,
    classic_words: tuple[np.ndarray, np.ndarray],
    length: np.ndarray,
    fd_rows: np.ndarray,
    data_w: np.ndarray,
    object_end: np.ndarray,
) -> np.ndarray:
    """:func:`_payloads` for objects on 4-byte boundaries: the two words of every frame read as
    a classic frame (the columns a 64-byte matrix needs, not a gather; zero past ``length``), the
    CAN FD rows ``fd_rows`` (their data at word ``data_w``, their objects ending at byte
    ``object_end``) as one word gather as wide as the longest."""
    n = length.size
    longest = int(length[fd_rows].max()) if fd_rows.size else 0
    width = max(8, -(-min(longest, MAX_PAYLOAD) // 4) * 4)
    low, high = classic_words
    eight = (low.astype("<u8") | (high.astype("<u8") << np.uint64(32))) & BYTE_MASK[np.minimum(length, 8)]
    if width == 8:
        return eight.view(np.uint8).reshape(n, 8)
    data = np.zeros((n, width), np.uint8)
    data[:, :8] = eight.view(np.uint8).reshape(n, 8)
    if fd_rows.size:
        index = np.minimum(data_w[:, None] + np.arange(width // 4), words.size - 1)
        block = words[index].view(np.uint8).reshape(fd_rows.size, width)
        column = np.arange(width)
        at = data_w[:, None] * 4 + column
        inside = (column < length[fd_rows, None]) & (at < object_end[:, None])
        data[fd_rows] = np.where(inside, block, np.uint8(0))
    return data


def gather_bytes(path: Path, buf: np.ndarray, at: np.ndarray, start: float, frames: int) -> FrameChunk:
    """Fields of objects anywhere in the stream, byte by byte (writers that do not align)."""
    header_size = u16(buf, at + 4).astype(np.int64)
    version = u16(buf, at + 6)
    kind = u32(buf, at + 12)
    wanted = np.isin(kind, FRAME_KINDS) & np.isin(version, (1, 2))
    at, header_size, kind = at[wanted], header_size[wanted], kind[wanted]
    t = _times(u32(buf, at + 16), u64(buf, at + 24), start)
    body = at + header_size
    classic = (kind == CAN_MESSAGE) | (kind == CAN_MESSAGE2)
    fd = kind == CAN_FD_MESSAGE
    fd64 = kind == CAN_FD_MESSAGE_64
    channel = np.where(fd64, buf[body].astype(np.uint32), u16(buf, body))
    raw_id = u32(buf, body + 4)
    msg_flags = buf[body + 2]
    dlc = np.where(fd64, buf[body + 1], buf[body + 3]).astype(np.int64)
    remote = np.where(classic | fd, (msg_flags & 0x80) != 0, (u32(buf, body + 12) & 0x10) != 0)
    length = np.where(classic, np.minimum(dlc, 8), 0)
    length = np.where(fd, np.minimum(buf[body + 14], MAX_PAYLOAD).astype(np.int64), length)  # valid data bytes
    length = np.where(fd64, buf[body + 2].astype(np.int64), length)
    data_at = np.where(classic, body + 8, np.where(fd, body + 20, body + 40))
    object_end = at + _data_end(u32(buf, at + 8), np.where(fd64, buf[np.minimum(body + 35, buf.size - 1)], 0))
    data = _payloads(buf, data_at, length, object_end, classic)
    return _frames(t, raw_id, channel, length, data, remote, frames)
