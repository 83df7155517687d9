"""Frames as arrays, in chunks: the one frame record every CAN log reader yields (the fast
readers and the python-can reference path alike).

A chunk holds up to a few hundred thousand frames: timestamps, ids, extended flags, bus channel,
data length and the payload as a zero-padded ``(n, width)`` byte matrix (width 8 for classic CAN,
up to 64 for CAN FD). ``where`` locates each frame in its file — a 1-based line for text logs, a
byte offset or record index for binary ones — so that a bad frame can be named.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mad_data.core.errors import InputError


def payload_rows(data: np.ndarray, keep) -> np.ndarray:
    """``data[keep]``. Rows picked by an index array are taken with ``np.take``, an 8-byte row
    as one uint64: several times faster than numpy's fancy indexing of byte rows (about 8x for
    8-byte rows, 5x for 64-byte CAN FD rows)."""
    if isinstance(keep, np.ndarray) and keep.dtype != bool and data.ndim == 2:
        if data.shape[1] == 8 and data.flags.c_contiguous:
            return np.take(data.view("<u8").reshape(-1), keep).view(np.uint8).reshape(-1, 8)
        return np.take(data, keep, axis=0)
    return data[keep]


@dataclass
class FrameChunk:
    """Frames of (part of) one log as parallel arrays; error and remote frames are never in it."""

    t: np.ndarray  # float64, seconds (absolute where the log says so)
    can_id: np.ndarray  # uint32, 11 or 29 bits
    extended: np.ndarray  # bool
    channel: np.ndarray  # int32, -1 where the log does not say
    length: np.ndarray  # int32, payload bytes
    data: np.ndarray  # uint8 (n, width)
    where: np.ndarray  # int64: 1-based line (text logs) or 0-based frame number (binary logs)
    bad: list[InputError] = field(default_factory=list)  # malformed lines or records in this chunk
    where_kind: str = "line"  # "line" or "frame"

    def __len__(self) -> int:
        return int(self.t.size)

    def take(self, mask: np.ndarray) -> FrameChunk:
        return FrameChunk(
            self.t[mask],
            self.can_id[mask],
            self.extended[mask],
            self.channel[mask],
            self.length[mask],
            self.data[mask],
            self.where[mask],
            self.bad,
            self.where_kind,
        )


def empty_chunk(width: int = 8) -> FrameChunk:
    return FrameChunk(
        np.zeros(0),
        np.zeros(0, np.uint32),
        np.zeros(0, bool),
        np.zeros(0, np.int32),
        np.zeros(0, np.int32),
        np.zeros((0, width), np.uint8),
        np.zeros(0, np.int64),
    )


def from_messages(messages, first_where: int = 0) -> FrameChunk:
    """A chunk from python-can ``Message`` objects (the reference path and formats without a
    fast reader); error and remote frames are dropped."""
    kept = [m for m in messages if not m.is_error_frame and not m.is_remote_frame]
    width = max([8] + [len(m.data) for m in kept])
    data = np.zeros((len(kept), width), np.uint8)
    for row, message in enumerate(kept):
        data[row, : len(message.data)] = np.frombuffer(bytes(message.data), np.uint8)
    channel = [m.channel if isinstance(m.channel, int) else _channel_number(m.channel) for m in kept]
    return FrameChunk(
        np.array([m.timestamp for m in kept], np.float64),
        np.array([m.arbitration_id for m in kept], np.uint32),
        np.array([m.is_extended_id for m in kept], bool),
        np.array(channel, np.int32),
        np.array([len(m.data) for m in kept], np.int32),
        data,
        np.arange(first_where, first_where + len(kept), dtype=np.int64),
        where_kind="frame",
    )


def _channel_number(channel) -> int:
    """``can0`` → 0, ``vcan1`` → 1, ``None`` → -1."""
    if channel is None:
        return -1
    digits = "".join(ch for ch in str(channel) if ch.isdigit())
    return int(digits) if digits else -1


def from_rows(rows: list[tuple], bad: list[InputError] | None = None) -> FrameChunk:
    """A chunk from frames parsed one by one, each ``(t, can_id, extended, channel, payload,
    where)``, with the bad lines found beside them."""
    width = max([8] + [len(row[4]) for row in rows])
    data = np.zeros((len(rows), width), np.uint8)
    for number, row in enumerate(rows):
        data[number, : len(row[4])] = np.frombuffer(row[4], np.uint8)
    return FrameChunk(
        np.array([row[0] for row in rows], np.float64),
        np.array([row[1] for row in rows], np.uint32),
        np.array([row[2] for row in rows], bool),
        np.array([row[3] for row in rows], np.int32),
        np.array([len(row[4]) for row in rows], np.int32),
        data,
        np.array([row[5] for row in rows], np.int64),
        list(bad or []),
    )


def concat(chunks: list[FrameChunk]) -> FrameChunk:
    """The chunks one after the other, as one (payloads padded to the widest)."""
    if not chunks:
        return empty_chunk()
    width = max(chunk.data.shape[1] for chunk in chunks)

    def joined(name: str) -> np.ndarray:
        return np.concatenate([getattr(chunk, name) for chunk in chunks])

    data = np.concatenate([np.pad(chunk.data, ((0, 0), (0, width - chunk.data.shape[1]))) for chunk in chunks])
    return FrameChunk(
        joined("t"),
        joined("can_id"),
        joined("extended"),
        joined("channel"),
        joined("length"),
        data,
        joined("where"),
        [problem for chunk in chunks for problem in chunk.bad],
        chunks[0].where_kind,
    )


def merge(a: FrameChunk, b: FrameChunk) -> FrameChunk:
    """The frames of two chunks of one text block, back in line order (each chunk in line
    order already: ``b``'s frames are slotted in by a binary search, not a sort)."""
    if not (np.all(a.where[1:] >= a.where[:-1]) and np.all(b.where[1:] >= b.where[:-1])):
        both = concat([a, b])
        return both.take(np.argsort(both.where, kind="stable"))
    n = len(a) + len(b)
    into = np.searchsorted(a.where, b.where, side="right") + np.arange(len(b))
    from_b = np.zeros(n, bool)
    from_b[into] = True
    from_a = ~from_b
    width = max(a.data.shape[1], b.data.shape[1])

    def slotted(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        if x.ndim == 2 and width == 8 and x.shape[1] == y.shape[1] == 8 and x.dtype == y.dtype == np.uint8:
            # 8-byte payloads slotted as one uint64 each: several times faster than rows of bytes
            return slotted(_as_u64(x), _as_u64(y)).view(np.uint8).reshape(n, 8)
        out = np.zeros((n, width) if x.ndim == 2 else n, np.result_type(x, y))
        if x.ndim == 2:
            out[from_a, : x.shape[1]] = x
            out[into, : y.shape[1]] = y
        else:
            out[from_a] = x
            out[into] = y
        return out

    return FrameChunk(
        slotted(a.t, b.t),
        slotted(a.can_id, b.can_id),
        slotted(a.extended, b.extended),
        slotted(a.channel, b.channel),
        slotted(a.length, b.length),
        slotted(a.data, b.data),
        slotted(a.where, b.where),
        a.bad + b.bad,
    )


def _as_u64(data: np.ndarray) -> np.ndarray:
    """An ``(n, 8)`` uint8 payload matrix as ``n`` little-endian uint64s."""
    return np.ascontiguousarray(data).view("<u8").reshape(-1)
