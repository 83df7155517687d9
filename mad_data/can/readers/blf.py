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
import types
import zlib
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits
from mad_data.can.readers.blf_objects import gather_aligned, gather_bytes, gather_uniform, u32
from mad_data.core.errors import InputError

_inflater: types.ModuleType
try:  # Intel ISA-L inflates about 1.7x faster than zlib, to the same bytes
    from isal import isal_zlib as _inflater
except ImportError:  # pragma: no cover
    _inflater = zlib

FILE_HEADER = struct.Struct("<4sLBBBBBBBBQQLL8H8H")
OBJECT_BASE = struct.Struct("<4sHHLL")
LOG_CONTAINER = 10
BUFFER_BYTES = 8 << 20  # inflate about this much before parsing (measured best of 2, 8, 32 MiB)
#: threads inflating containers side by side (zlib releases the GIL)
THREADS = 2


def start_of(path: Path, header: tuple) -> float:
    year, month, _, day, hour, minute, second, ms = header[14:22]
    try:
        return datetime(year, month, day, hour, minute, second, ms * 1000, tzinfo=timezone.utc).timestamp()
    except ValueError:
        return 0.0


#: the most one LOG_CONTAINER may say it inflates to (writers use 128 KiB)
MAX_CONTAINER_BYTES = 64 << 20
#: the most inflated stream that may pass without one whole object ending in it
MAX_PENDING_BYTES = 64 << 20


def _inflate_one(path: Path, item: tuple[int, int, bytes, int]) -> bytes:
    """One container (``(offset, method, payload, inflated size)``) inflated; one that would
    inflate past the size its header states is refused (a decompression bomb)."""
    offset, method, payload, claimed = item
    if method == 0:
        return payload
    if method != 2:
        raise InputError(path, f"BLF container at byte {offset}: unknown compression method {method}")
    try:
        inflater = _inflater.decompressobj()
        out = inflater.decompress(payload, claimed + 1)
        if len(out) > claimed:
            raise InputError(
                path,
                f"BLF container at byte {offset} inflates to more than the {claimed} "
                "bytes its header states; a decompression bomb?",
            )
        if not inflater.eof:
            raise InputError(path, f"corrupt BLF container at byte {offset}: incomplete or truncated stream")
    except (zlib.error, getattr(_inflater, "error", zlib.error)) as exc:
        raise InputError(path, f"corrupt BLF container at byte {offset}: {exc}") from None
    return out


def _start_inflating(path: Path, containers: list[tuple[int, int, bytes, int]], pool) -> list:
    """A batch of containers handed to the thread pool (zlib and ISA-L release the GIL), so that
    they inflate while the batch before is parsed; without a pool, inflated here."""
    if pool is None or len(containers) <= 4:
        return [_inflate_one(path, item) for item in containers]
    return [pool.submit(_inflate_one, path, item) for item in containers]


def _inflated(pieces: list) -> bytes:
    return b"".join(piece if isinstance(piece, bytes) else piece.result() for piece in pieces)


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    """Frame chunks of a BLF log, every frame; ``keep(ids, extended)``: the CAN FD frames whose
    payloads are wanted (the others keep their length, their payload is zero), so that a log
    with FD traffic nobody decodes does not widen every chunk to 64 bytes.

    Containers are read in batches of about :data:`BUFFER_BYTES`; a batch inflates on the pool
    while the one before is parsed."""
    with open(path, "rb") as handle, ThreadPoolExecutor(max_workers=THREADS) if THREADS > 1 else _NoPool() as pool:
        stream = _Stream(path, _read_header(path, handle), keep)
        inflating: deque = deque()  # (batch handed to the pool, offset of its last container), oldest first
        for batch, offset in _container_batches(path, handle, limits):
            inflating.append((_start_inflating(path, batch, pool), offset))
            if len(inflating) > 1:
                pieces, at = inflating.popleft()
                yield stream.parse(_inflated(pieces), at, final=False)
        while inflating:
            pieces, at = inflating.popleft()
            yield stream.parse(_inflated(pieces), at, final=not inflating)


def _read_header(path: Path, handle) -> float:
    """Check the file header, leave ``handle`` at the first object; the log's start time."""
    raw = handle.read(FILE_HEADER.size)
    if len(raw) < FILE_HEADER.size or raw[:4] != b"LOGG":
        raise InputError(path, "not a BLF file (no LOGG header)", field="offset 0")
    header = FILE_HEADER.unpack(raw)
    header_size, file_size = header[1], header[10]
    actual = path.stat().st_size
    if file_size and actual < file_size:
        raise InputError(path, f"truncated BLF: the header says {file_size} bytes, the file ends at byte {actual}")
    handle.seek(header_size)
    return start_of(path, header)


def _container_batches(path: Path, handle, limits: Limits):
    """``(containers, offset of the last)`` in batches inflating to about :data:`BUFFER_BYTES`,
    each container ``(offset, method, payload, inflated size)``; objects outside containers
    are skipped. Bombs (a container claiming more than any writer's, or the file past its
    inflated cap) are refused before anything is inflated."""
    cap = limits.inflated_cap(path.stat().st_size)
    inflated = 0  # bytes the containers say they inflate to, so far
    batch: list[tuple[int, int, bytes, int]] = []
    batch_bytes = 0
    offset = handle.tell()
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
        method, inflated_size = struct.unpack_from("<H6xL", body, 0)
        if inflated_size > MAX_CONTAINER_BYTES:
            raise InputError(
                path,
                f"BLF container at byte {offset} says it inflates to {inflated_size} bytes, "
                f"more than any writer's ({MAX_CONTAINER_BYTES})",
            )
        inflated += inflated_size if method else len(body) - 16
        if inflated > cap:
            raise InputError(
                path,
                f"BLF containers up to byte {offset} inflate to more than "
                f"{limits.describe_cap(path.stat().st_size)}; a decompression bomb? "
                "(raise the limit in the [can] section if the log is real)",
            )
        batch.append((offset, method, body[16:], inflated_size))
        batch_bytes += inflated_size
        if batch_bytes >= BUFFER_BYTES:
            yield batch, offset
            batch, batch_bytes = [], 0
    if batch:
        yield batch, offset


class _Stream:
    """The inflated object stream, parsed as it comes: what is left of an object cut by a
    batch's end waits for the next batch."""

    def __init__(self, path: Path, start: float, keep: Keep | None = None):
        self.path, self.start, self.keep = path, start, keep
        self.pending = b""  # inflated stream not parsed yet
        self.consumed = 0  # stream offset of pending[0]
        self.frames = 0  # frames parsed so far

    def parse(self, data: bytes, offset: int, final: bool) -> FrameChunk:
        self.pending = self.pending + data if self.pending else data
        chunk, used = _parse_stream(
            self.path, self.pending, self.start, self.consumed, self.frames, final=final, keep=self.keep
        )
        self.pending = self.pending[used:]
        self.consumed += used
        if len(self.pending) > MAX_PENDING_BYTES:
            raise InputError(
                self.path,
                f"corrupt BLF: no object ends in the {len(self.pending)} bytes of stream from "
                f"offset {self.consumed} (containers up to byte {offset})",
            )
        self.frames += len(chunk)
        return chunk


class _NoPool:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def _positions(path: Path, buf: np.ndarray, base: int, final: bool) -> tuple[np.ndarray, int]:
    """Start offsets of the whole objects in ``buf`` and the bytes they use up."""
    n = buf.size
    if n < OBJECT_BASE.size:
        return np.zeros(0, np.int64), 0
    hits = np.flatnonzero((buf[:-3] == 76) & (buf[1:-2] == 79) & (buf[2:-1] == 66) & (buf[3:] == 74))  # LOBJ
    hits = hits[hits + OBJECT_BASE.size <= n]
    if hits.size == 0:
        return hits, 0
    size = u32(buf, hits + 8).astype(np.int64)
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
    keep_ends = keep + u32(buf, keep + 8).astype(np.int64)
    if keep.size and (keep[0] != 0 or np.any((keep[1:] - keep_ends[:-1] >= 4) | (keep[1:] < keep_ends[:-1]))):
        keep = _walk(path, buf, base)
        keep_ends = keep + u32(buf, keep + 8).astype(np.int64)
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
        if at + pad + 4 <= buf.size and bytes(buf[at + pad : at + pad + 4]) == b"LOBJ":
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


_MAGIC = np.frombuffer(b"LOBJ", "<u4")[0]


def _as_table(words: np.ndarray, n: int) -> np.ndarray | None:
    """The stream as a (objects, words) table when every whole object in it has the first one's
    size (a multiple of 4) and sits right after the previous one; ``None`` otherwise (the
    general search then finds the objects)."""
    if n < OBJECT_BASE.size or words[0] != _MAGIC:
        return None
    size = int(words[2])
    if size < OBJECT_BASE.size or size % 4:
        return None
    stride = size // 4
    count = n // size
    if count == 0:
        return None
    table = words[: count * stride].reshape(count, stride)
    head = table[:256]  # a stream of mixed objects is told apart by its first few
    if not (np.all(head[:, 0] == _MAGIC) and np.all(head[:, 2] == size)):
        return None
    if not (np.all(table[:, 0] == _MAGIC) and np.all(table[:, 2] == size)):
        return None
    # what follows the table must be the start of an object cut by the batch's end, not a whole
    # object of another size (a CAN FD stream ending in a classic frame)
    rest = n - count * size
    if rest >= OBJECT_BASE.size and words[count * stride] == _MAGIC and int(words[count * stride + 2]) <= rest:
        return None
    return table


def _aligned_positions(words: np.ndarray, n: int) -> np.ndarray | None:
    """Object starts when every object sits on a 4-byte boundary (what writers do in practice):
    the ``LOBJ`` words that chain, each object's size (rounded up to 4) leading to the next."""
    hits = np.flatnonzero(words == _MAGIC).astype(np.int64)
    hits = hits[hits * 4 + OBJECT_BASE.size <= n]
    if hits.size == 0 or hits[0] != 0:
        return None
    size = words[hits + 2].astype(np.int64)
    step = (size + 3) // 4
    if np.all(hits[1:] == hits[:-1] + step[:-1]):
        return hits * 4
    # a stray LOBJ inside a payload: keep the chain from the first object
    pointed = np.isin(hits, hits + step)
    pointed[0] = True
    keep = hits[pointed]
    keep_step = (words[keep + 2].astype(np.int64) + 3) // 4
    if np.all(keep[1:] == keep[:-1] + keep_step[:-1]):
        return keep * 4
    return None


def _parse_stream(
    path: Path, stream: bytes, start: float, base: int, frames: int, final: bool, keep: Keep | None = None
) -> tuple[FrameChunk, int]:
    n = len(stream)
    padded = stream if n % 4 == 0 else stream + b"\0" * (-n % 4)
    words = np.frombuffer(padded, "<u4")
    table = _as_table(words, n)
    if table is not None:  # objects of one size back to back: no search needed
        at = np.arange(table.shape[0], dtype=np.int64) * table.shape[1] * 4
        used = at.size * table.shape[1] * 4
        if final:
            if used < n and np.any(np.frombuffer(stream[used:], np.uint8) != 0):
                raise InputError(path, f"truncated BLF: an object at stream offset {base + used} is cut off")
            used = n
        return gather_uniform(path, words, padded, at, table.shape[1], start, frames, keep), used
    at = _aligned_positions(words, n)
    if at is None:
        buf = np.frombuffer(stream, np.uint8)
        at, used = _positions(path, buf, base, final)
    else:
        ends = at + words[at // 4 + 2].astype(np.int64)
        whole = ends <= n
        at = at[whole]
        used = int(ends[whole][-1] + (-ends[whole][-1] % 4)) if at.size else 0
        if final:
            if used < n and np.any(np.frombuffer(stream[used:], np.uint8) != 0):
                raise InputError(path, f"truncated BLF: an object at stream offset {base + used} is cut off")
            used = n
    if at.size > 1 and at[0] == 0:
        stride = int(at[1] - at[0])
        # one kind of object throughout (the last one's size too: it may be another kind's)
        if stride % 4 == 0 and np.all(np.diff(at) == stride) and -(-int(words[at[-1] // 4 + 2]) // 4) * 4 == stride:
            return gather_uniform(path, words, padded, at, stride // 4, start, frames, keep), used
    if at.size and np.all(at % 4 == 0):
        return gather_aligned(path, words, padded, at, start, frames, keep), used
    return gather_bytes(path, np.frombuffer(padded, np.uint8), at, start, frames), used
