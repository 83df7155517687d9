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
    keep = ~remote
    if keep.all():
        keep = slice(None)
    chunk = FrameChunk(
        t[keep],
        (raw_id & 0x1FFFFFFF)[keep].astype(np.uint32),
        ((raw_id & 0x80000000) != 0)[keep],
        channel[keep].astype(np.int32),
        length[keep].astype(np.int32),
        data[keep],
        np.zeros(0, np.int64),
        where_kind="frame",
    )
    chunk.where = np.arange(frames, frames + len(chunk), dtype=np.int64)
    return chunk


def gather_uniform(
    path: Path, words: np.ndarray, padded: bytes, at: np.ndarray, stride: int, start: float, frames: int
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
        return gather_aligned(path, words, padded, at, start, frames)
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


def gather_aligned(
    path: Path, words: np.ndarray, padded: bytes, at: np.ndarray, start: float, frames: int
) -> FrameChunk:
    """Fields of objects on 4-byte boundaries, read as 32-bit words, kind by kind."""
    w = at // 4
    head = words[w + 1]
    header_size = (head & 0xFFFF).astype(np.int64)
    if np.any(header_size % 4):
        return gather_bytes(path, np.frombuffer(padded, np.uint8), at, start, frames)
    kind = words[w + 3]
    wanted = np.isin(kind, FRAME_KINDS) & np.isin(head >> 16, (1, 2))
    if not wanted.all():
        w, header_size, kind, at = w[wanted], header_size[wanted], kind[wanted], at[wanted]
    stamp = words[w + 6].astype(np.uint64) | (words[w + 7].astype(np.uint64) << np.uint64(32))
    t = _times(words[w + 4], stamp, start)
    body = w + header_size // 4
    first = words[body]
    raw_id = words[body + 1]
    classic = (kind == CAN_MESSAGE) | (kind == CAN_MESSAGE2)
    if classic.all():
        length = np.minimum((first >> 24).astype(np.int32), 8)
        payload = np.empty((at.size, 2), "<u4")
        payload[:, 0] = words[body + 2]
        payload[:, 1] = words[body + 3]
        data = payload.view(np.uint8).reshape(at.size, 8).copy()
        data[np.arange(8)[None, :] >= length[:, None]] = 0
        return _frames(t, raw_id, first & 0xFFFF, length, data, (first & 0x800000) != 0, frames)
    fd, fd64 = kind == CAN_FD_MESSAGE, kind == CAN_FD_MESSAGE_64
    fourth = words[body + 3]  # CAN_FD_MESSAGE: valid data bytes in bits 16-23; _64: flags
    remote = np.where(fd64, (fourth & 0x10) != 0, (first & 0x800000) != 0)
    if remote.any():  # dropped before any payload is read
        keep = ~remote
        t, first, raw_id, fourth, classic, fd, fd64 = (a[keep] for a in (t, first, raw_id, fourth, classic, fd, fd64))
        w, body, remote = w[keep], body[keep], remote[keep]
    channel = np.where(fd64, first & 0xFF, first & 0xFFFF)
    fd_valid = np.minimum((fourth >> 16) & 0xFF, MAX_PAYLOAD)  # python-can: at most the 64 bytes there are
    length = np.where(classic, np.minimum(first >> 24, 8), np.where(fd, fd_valid, (first >> 16) & 0xFF))
    data_w = body + np.where(classic, 2, np.where(fd, 5, 10))
    object_end = w * 4 + _data_end(words[w + 2], np.where(fd64, words[np.minimum(body + 8, words.size - 1)] >> 24, 0))
    data = _word_payloads(words, data_w, length.astype(np.int64), object_end, classic)
    return _frames(t, raw_id, channel, length, data, remote, frames)


def _word_payloads(
    words: np.ndarray, data_w: np.ndarray, length: np.ndarray, object_end: np.ndarray, classic: np.ndarray
) -> np.ndarray:
    """:func:`_payloads` for objects on 4-byte boundaries: two words per classic frame (the
    columns a 64-byte matrix needs, not a gather), the CAN FD rows as one word gather."""
    n = data_w.size
    fd_rows = np.flatnonzero(~classic)
    longest = int(length[fd_rows].max()) if fd_rows.size else 0
    width = max(8, -(-min(longest, MAX_PAYLOAD) // 4) * 4)
    data = np.zeros((n, width), np.uint8)
    as_words = data.view("<u4")
    as_words[:, 0] = words[data_w]
    as_words[:, 1] = words[np.minimum(data_w + 1, words.size - 1)]
    short = np.flatnonzero(classic & (length < 8))
    if short.size:
        data[short[:, None], np.arange(8)] *= (np.arange(8) < length[short, None]).astype(np.uint8)
    if fd_rows.size:
        index = np.minimum(data_w[fd_rows, None] + np.arange(width // 4), words.size - 1)
        block = words[index].view(np.uint8).reshape(fd_rows.size, width)
        column = np.arange(width)
        at = data_w[fd_rows, None] * 4 + column
        inside = (column < length[fd_rows, None]) & (at < object_end[fd_rows, None])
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
