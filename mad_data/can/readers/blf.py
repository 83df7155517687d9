"""Vector BLF, parsed straight into arrays.

The file is a header and a run of LOG_CONTAINER objects, each a zlib-compressed (or stored)
slice of one stream of objects; an object may continue in the next container. The containers
are inflated into a buffer; object positions are found with numpy by looking for every ``LOBJ``
signature and keeping the ones that chain (each object's size leads to the next, after 0–3 bytes
of padding), falling back to a walk object by object if the chain breaks; then the fields of
CAN_MESSAGE, CAN_MESSAGE2, CAN_FD_MESSAGE and CAN_FD_MESSAGE_64 objects are gathered in bulk.
"""

from __future__ import annotations

import struct
import zlib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.errors import InputError

FILE_HEADER = struct.Struct("<4sLBBBBBBBBQQLL8H8H")
OBJECT_BASE = struct.Struct("<4sHHLL")
LOG_CONTAINER = 10
CAN_MESSAGE, CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_FD_MESSAGE_64 = 1, 86, 100, 101
FD_LENGTHS = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64], np.int32)
BUFFER_BYTES = 32 << 20  # inflate about this much before parsing


def start_of(path: Path, header: tuple) -> float:
    year, month, _, day, hour, minute, second, ms = header[14:22]
    try:
        return datetime(year, month, day, hour, minute, second, ms * 1000, tzinfo=timezone.utc).timestamp()
    except ValueError:
        return 0.0


def iter_chunks(path: Path):
    with open(path, "rb") as handle:
        raw = handle.read(FILE_HEADER.size)
        if len(raw) < FILE_HEADER.size or raw[:4] != b"LOGG":
            raise InputError(path, "not a BLF file (no LOGG header)", field="offset 0")
        header = FILE_HEADER.unpack(raw)
        header_size, file_size = header[1], header[10]
        actual = path.stat().st_size
        if file_size and actual < file_size:
            raise InputError(path, f"truncated BLF: the header says {file_size} bytes, the file ends at byte {actual}")
        start = start_of(path, header)
        handle.seek(header_size)
        pending = bytearray()
        consumed = 0  # stream offset of pending[0]
        frames = 0  # frames yielded so far
        while True:
            offset = handle.tell()
            base = handle.read(OBJECT_BASE.size)
            if len(base) < OBJECT_BASE.size:
                if base.strip(b"\0"):
                    raise InputError(path, f"truncated BLF object at byte {offset}")
                break
            signature, _, _, size, kind = OBJECT_BASE.unpack(base)
            if signature != b"LOBJ" or size < OBJECT_BASE.size:
                raise InputError(path, f"corrupt BLF: no object signature at byte {offset}")
            body = handle.read(size - OBJECT_BASE.size)
            if len(body) < size - OBJECT_BASE.size:
                raise InputError(path, f"truncated BLF object at byte {offset}")
            handle.read(size % 4)
            if kind != LOG_CONTAINER:
                continue
            method = struct.unpack_from("<H", body, 0)[0]
            payload = body[16:]
            if method == 0:
                pending += payload
            elif method == 2:
                try:
                    pending += zlib.decompress(payload)
                except zlib.error as exc:
                    raise InputError(path, f"corrupt BLF container at byte {offset}: {exc}") from None
            else:
                raise InputError(path, f"BLF container at byte {offset}: unknown compression method {method}")
            if len(pending) >= BUFFER_BYTES:
                chunk, used = _parse_stream(path, bytes(pending), start, consumed, frames, final=False)
                del pending[:used]
                consumed += used
                frames += len(chunk)
                yield chunk
        if pending:
            chunk, used = _parse_stream(path, bytes(pending), start, consumed, frames, final=True)
            yield chunk


def _u16(buf, at):
    return buf[at].astype(np.uint32) | (buf[at + 1].astype(np.uint32) << 8)


def _u32(buf, at):
    return (buf[at].astype(np.uint32) | (buf[at + 1].astype(np.uint32) << 8) | (buf[at + 2].astype(np.uint32) << 16)
            | (buf[at + 3].astype(np.uint32) << 24))


def _u64(buf, at):
    return _u32(buf, at).astype(np.uint64) | (_u32(buf, at + 4).astype(np.uint64) << np.uint64(32))


def _positions(path: Path, buf: np.ndarray, base: int, final: bool) -> tuple[np.ndarray, int]:
    """Start offsets of the whole objects in ``buf`` and the bytes they use up."""
    n = buf.size
    if n < OBJECT_BASE.size:
        return np.zeros(0, np.int64), 0
    hits = np.flatnonzero((buf[:-3] == 76) & (buf[1:-2] == 79) & (buf[2:-1] == 66) & (buf[3:] == 74))  # LOBJ
    hits = hits[hits + OBJECT_BASE.size <= n]
    if hits.size == 0:
        return hits, 0
    size = _u32(buf, hits + 8).astype(np.int64)
    ends = hits + size
    following = np.searchsorted(hits, ends)  # first hit at or after each object's end
    nxt = np.where(following < hits.size, hits[np.minimum(following, hits.size - 1)], n)
    chains = (size >= OBJECT_BASE.size) & ((nxt - ends < 4) | (ends >= n))
    pointed = np.zeros(hits.size, bool)
    pointed[0] = hits[0] == 0
    targets = following[chains & (following < hits.size) & (nxt - ends < 4)]
    pointed[targets] = True
    keep = hits[pointed & chains]
    # verify: every kept object's successor is the next kept object
    keep_ends = keep + _u32(buf, keep + 8).astype(np.int64)
    if keep.size and (keep[0] != 0 or np.any((keep[1:] - keep_ends[:-1] >= 4) | (keep[1:] < keep_ends[:-1]))):
        keep = _walk(path, buf, base)
        keep_ends = keep + _u32(buf, keep + 8).astype(np.int64)
    whole = keep_ends <= n
    keep, keep_ends = keep[whole], keep_ends[whole]
    used = int(keep_ends[-1]) if keep.size else 0
    if final:
        rest = buf[used:]
        if rest.size and np.any(rest != 0) and rest.size >= 4:
            raise InputError(path, f"truncated BLF: an object at stream offset {base + used} is cut off")
        used = n
    else:
        used = min(used + int(_padding(buf, used)), n)
    return keep, used


def _padding(buf: np.ndarray, at: int) -> int:
    for pad in range(4):
        if at + pad + 4 <= buf.size and bytes(buf[at + pad: at + pad + 4]) == b"LOBJ":
            return pad
    return 0


def _walk(path: Path, buf: np.ndarray, base: int) -> np.ndarray:
    data = buf.tobytes()
    positions = []
    at = 0
    while at + OBJECT_BASE.size <= len(data):
        found = data.find(b"LOBJ", at, at + 8)
        if found < 0:
            if data[at:].strip(b"\0"):
                raise InputError(path, f"corrupt BLF: no object signature at stream offset {base + at}")
            break
        size = struct.unpack_from("<L", data, found + 8)[0]
        if size < OBJECT_BASE.size:
            raise InputError(path, f"corrupt BLF: object of {size} bytes at stream offset {base + found}")
        positions.append(found)
        at = found + size
    return np.asarray(positions, np.int64)


def _parse_stream(path: Path, stream: bytes, start: float, base: int, frames: int,
                  final: bool) -> tuple[FrameChunk, int]:
    buf = np.frombuffer(stream, np.uint8)
    at, used = _positions(path, buf, base, final)
    header_size = _u16(buf, at + 4).astype(np.int64)
    version = _u16(buf, at + 6)
    kind = _u32(buf, at + 12)
    wanted = np.isin(kind, (CAN_MESSAGE, CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_FD_MESSAGE_64)) & np.isin(version, (1, 2))
    at, header_size, kind = at[wanted], header_size[wanted], kind[wanted]
    flags = _u32(buf, at + 16)
    stamp = _u64(buf, at + 24).astype(np.float64)
    t = start + np.where(flags == 1, stamp * 1e-5, stamp * 1e-9)
    body = at + header_size
    classic = (kind == CAN_MESSAGE) | (kind == CAN_MESSAGE2)
    fd = kind == CAN_FD_MESSAGE
    fd64 = kind == CAN_FD_MESSAGE_64
    channel = np.where(fd64, buf[body].astype(np.uint32), _u16(buf, body)).astype(np.int32)
    raw_id = _u32(buf, body + 4)
    msg_flags = buf[body + 2]
    dlc = np.where(fd64, buf[body + 1], buf[body + 3]).astype(np.int64)
    remote = np.where(classic | fd, (msg_flags & 0x80) != 0, (_u32(buf, body + 12) & 0x10) != 0)
    length = np.where(classic, np.minimum(dlc, 8), 0)
    length = np.where(fd, buf[body + 14].astype(np.int64), length)  # valid data bytes
    length = np.where(fd64, buf[body + 2].astype(np.int64), length)
    width = 8 if not np.any(fd | fd64) else 64
    data_at = np.where(classic, body + 8, np.where(fd, body + 20, body + 40))
    object_end = at + _u32(buf, at + 8).astype(np.int64)
    index = data_at[:, None] + np.arange(width)
    inside = (np.arange(width)[None, :] < length[:, None]) & (index < object_end[:, None]) & (index < buf.size)
    data = np.zeros(index.shape, np.uint8)
    data[inside] = buf[index[inside]]
    keep = ~remote
    count = int(keep.sum())
    chunk = FrameChunk(t[keep], (raw_id & 0x1FFFFFFF)[keep].astype(np.uint32), ((raw_id & 0x80000000) != 0)[keep],
                       channel[keep], length[keep].astype(np.int32), data[keep],
                       np.arange(frames, frames + count, dtype=np.int64), where_kind="frame")
    return chunk, used
