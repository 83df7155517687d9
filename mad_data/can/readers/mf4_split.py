"""The records of an unsorted MDF 4 data block, found with numpy.

An unsorted block is a stream of records, each its channel group's record id (1, 2, 4 or 8
bytes) then the record: a fixed number of bytes per channel group, or, for a VLSD channel group,
a 4-byte length and that many bytes. Where a record starts depends on every record before it, so
the obvious scan is a loop over records; here it is a loop over *steps* instead, taken by many
walkers at once:

* the block is cut into windows; a walker starts at every window's first byte and jumps record
  by record (the size its id says; an id no group has, a byte inside some record, moves it one
  byte) through its window and the next;
* a walker starting inside a record reads garbage at first, but lands on a record start within a
  few jumps (the records' sizes differ, and garbage ids move by one byte), and from there on
  follows the true records. The walker of window ``c - 1`` is true all through window ``c`` once
  it has met the true records in window ``c - 1``: so the records of window ``c`` are walker
  ``c - 1``'s positions there, and walker ``c`` is checked to meet them;
* where a walker never meets them (records all of one size, as a walker off by some bytes stays
  off), the walk restarts at the last true position. One record size is handled by arithmetic;
  after a few restarts the rest of the block is scanned record by record.

Every record on the true chain must have a known id, or the block is corrupt.
"""

from __future__ import annotations

import numpy as np

from mad_data.can.readers.mf4_layout import Corrupt

_DTYPES = {1: np.uint8, 2: np.dtype("<u2"), 4: np.dtype("<u4"), 8: np.dtype("<u8")}
#: restarts of the walk before the rest of a block is scanned record by record
RESTARTS = 4
#: blocks shorter than this are scanned record by record (numpy costs more there)
SMALL = 4096
#: the longest VLSD record a walker follows (longer ones: the block is scanned record by record)
LONG = 512


class _Stream:
    """The jump of a record at any byte of ``buf``: its id's record size plus the id."""

    def __init__(self, buf: np.ndarray, id_size: int, sizes: dict[int, int]):
        self.buf, self.n, self.id_size = buf, buf.size, id_size
        # a table over every id a byte (or two) can hold, else up to the largest id (clipped)
        top = 256 if id_size == 1 else 65536 if id_size == 2 else max(sizes) + 1
        self.top = top
        self.jump = np.ones(top + 1, np.int64)  # unknown ids (and ids past the table) move one byte
        self.known = np.zeros(top + 1, bool)
        for rid, size in sizes.items():
            self.jump[rid] = id_size + size if size else -1
            self.known[rid] = True
        self.vlsd = any(size == 0 for size in sizes.values())
        # walkers treat a VLSD id as unknown: a VLSD record on the true chain is checked after
        self.walk_jump = np.where(self.jump < 0, 1, self.jump)
        self.ids_view = self._view(_DTYPES[id_size], id_size)
        self.len_view = self._view(np.dtype("<u4"), 4) if self.vlsd else None
        self.clip = id_size > 2
        fixed = self.jump[self.jump > 1]
        self.shortest = int(fixed.min()) if fixed.size else 0  # 0: no fixed records, walkers useless

    def _view(self, dtype, width: int) -> np.ndarray:
        count = self.n - width + 1
        if count < 1:  # too short for even one: reads give 0 (the caller keeps such a tail)
            return np.zeros(1, dtype)
        if width == 1:
            return self.buf
        return np.ndarray((count,), dtype, buffer=self.buf, offset=0, strides=(1,))

    def read(self, view: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """``view`` at ``pos`` (clipped): ``take`` for the block itself, indexing for a strided
        view of wider ids (``take`` would copy the whole view first)."""
        if view is self.buf:
            return view.take(pos, mode="clip")
        return view[np.minimum(pos, view.size - 1)]

    def ids(self, pos: np.ndarray) -> np.ndarray:
        raw = self.read(self.ids_view, pos)
        return np.minimum(raw, self.top).astype(np.intp) if self.clip else raw.astype(np.intp)

    def jumps(self, pos: np.ndarray) -> np.ndarray:
        j = self.jump[self.ids(pos)]
        if self.len_view is not None:  # a VLSD group: its records' lengths are read from the block
            v = j < 0
            if v.any():
                j[v] = self.id_size + 4 + self.read(self.len_view, pos[v] + self.id_size).astype(np.int64)
        return j


def split(buf: np.ndarray, id_size: int, sizes: dict[int, int], wanted: dict[int, int], offset: int):
    """``({record id: (n, size) uint8 records of the wanted groups}, where the cut record at the
    end starts)`` of an unsorted block's bytes ``buf``; :class:`Corrupt` (at ``offset``, the
    block) for a record id no channel group has."""
    n = buf.size
    if n < id_size:
        return {}, 0
    stream = _Stream(buf, id_size, sizes)
    fixed = set(sizes.values())
    if len(fixed) == 1 and not stream.vlsd:
        step = id_size + fixed.pop()
        starts = np.arange(0, n // step * step, step, dtype=np.int64)
        tail = int(starts[-1]) + step if starts.size else 0
    else:
        starts, tail = _walk(stream)
    ids = stream.ids(starts)
    unknown = np.flatnonzero(~stream.known[ids])
    if unknown.size:
        at = int(starts[unknown[0]])
        rid = int(stream.ids_view[at]) if at < stream.ids_view.size else -1
        raise Corrupt(offset, f"record id {rid} at byte {at} of the block's records: no channel group has it")
    out = {}
    # the records grouped by id: a stable (radix, for ids of one or two bytes) sort of the ids
    small = ids.astype(np.uint16) if stream.top <= 65536 else ids
    order = np.argsort(small, kind="stable")
    bounds = np.searchsorted(small[order], np.array(sorted(wanted), small.dtype), side="left")
    ends = np.searchsorted(small[order], np.array(sorted(wanted), small.dtype), side="right")
    for rid, lo, hi in zip(sorted(wanted), bounds.tolist(), ends.tolist(), strict=True):
        if hi > lo:
            size = wanted[rid]  # a record found fits in the block: n >= size
            rows = np.lib.stride_tricks.as_strided(buf, (n - size + 1, size), (1, 1))
            out[rid] = rows[starts[order[lo:hi]] + id_size]
    return out, tail


def _walk(stream: _Stream) -> tuple[np.ndarray, int]:
    """The record starts of the whole records and where the cut one starts."""
    n = stream.n
    found: list[np.ndarray] = []
    base, done = 0, False
    if stream.top <= 1 << 20 and stream.shortest:  # larger record ids: a table too large to build per block
        for _ in range(RESTARTS):
            if n - base < SMALL:
                break
            window = int(min(max(1024, (n - base) // 1000), 1 << 16))
            starts, done, base = _walkers(stream, base, window)
            found.append(starts)
            if done or stream.vlsd and (stream.jump[stream.ids(starts)] < 0).any():
                break
    if found and stream.vlsd:  # a VLSD record on the chain, which walkers stepped over: scan
        all_found = np.concatenate(found)
        if (stream.jump[stream.ids(all_found)] < 0).any():
            found, base, done = [], 0, False
    if not done and base < n:
        found.append(_scan(stream, base))
    starts = np.concatenate(found) if len(found) > 1 else found[0] if found else np.zeros(0, np.int64)
    # a record whose id is cut by the end is the last: walkers read on past it (garbage)
    whole = int(np.searchsorted(starts, n - stream.id_size, side="right"))
    if whole < starts.size:
        return starts[:whole], int(starts[whole])
    if not starts.size:
        return starts, 0
    last = int(starts[-1])
    rid = min(int(stream.ids(starts[-1:])[0]), stream.top)
    if stream.jump[rid] < 0 and last + stream.id_size + 4 > n:
        return starts[:-1], last
    end = last + int(stream.jumps(starts[-1:])[0])
    if end > n:
        return starts[:-1], last
    return starts, end


def _walkers(stream: _Stream, base: int, window: int) -> tuple[np.ndarray, bool, int]:
    """``(true record starts found, whether the block's end was reached, where to go on)``."""
    n = stream.n
    lo = np.arange(base, n, window, dtype=np.int64)
    count = lo.size
    edges = np.append(lo, n)
    limit = np.minimum(lo + 2 * window, n)
    view, table = stream.ids_view, stream.walk_jump
    # record by record a true walker needs 2 * window / shortest steps; garbage ids move a
    # walker one byte a step until it lands on a record, so room for that too
    steps = 4 * window // stream.shortest + 16
    path = np.empty((steps, count), np.int64)
    path[0] = lo
    cur = path[0]
    taken = 1
    while taken < steps:
        for k in range(taken, min(taken + 16, steps)):
            raw = stream.read(view, cur)
            if stream.clip:
                raw = np.minimum(raw, stream.top)
            cur = np.add(cur, table[raw.astype(np.intp)], out=path[k])
        taken = min(taken + 16, steps)
        if (cur >= limit).all():
            break
    path = path[:taken].T  # one row per walker, its positions in order
    # walker c meets the true records in its window when it leaves it where walker c - 1 does
    # (walker c - 1 is true there), and is true from then on
    nxt = edges[1:]
    last = path.shape[1] - 1
    exit_own = path[np.arange(count), np.minimum((path < nxt[:, None]).sum(axis=1), last)]
    exit_prev = np.empty(count, np.int64)
    exit_prev[0] = exit_own[0]
    if count > 1:
        prev = path[:-1]
        exit_prev[1:] = prev[np.arange(count - 1), np.minimum((prev < nxt[1:, None]).sum(axis=1), last)]
    met = exit_own == exit_prev
    # the last walker's next window is past the end: it need not meet them, but the walker
    # before it must reach the end
    met[-1] = count == 1 or exit_prev[-1] >= n
    first = path[0][path[0] < edges[1]]
    bad = count if met.all() else int(np.argmin(met))
    # the true records: walker 0's in its own window, walker c's in window c + 1 (c < bad)
    win_lo = edges[np.minimum(np.arange(1, count + 1), count)]
    win_hi = np.append(edges[2:], n)
    win_hi[bad:] = win_lo[bad:]  # nothing from walkers that did not meet them
    take = (path >= win_lo[:, None]) & (path < win_hi[:, None])
    true = np.concatenate([first, path[take]])
    if bad == count:
        return true, True, n
    # walker bad - 1 leaves window bad on a true record (or stops on one, out of steps)
    go_on = int(exit_prev[bad])
    return true[true < go_on], False, go_on


def _scan(stream: _Stream, at: int) -> np.ndarray:
    """Record starts from ``at`` to the end, one record at a time (small or unsyncable blocks)."""
    buf, n, size = stream.buf, stream.n, stream.id_size
    jump, top = stream.jump.tolist(), stream.top
    data = buf.tobytes() if n < SMALL * 4 else memoryview(buf.data).cast("B")
    out = []
    while at + size <= n:
        rid = int.from_bytes(data[at : at + size], "little")
        step = jump[min(rid, top)]
        if step < 0:
            if at + size + 4 > n:
                out.append(at)
                break
            step = size + 4 + int.from_bytes(data[at + size : at + size + 4], "little")
        out.append(at)
        at += step
    if at < n and (not out or out[-1] != at):
        out.append(at)  # the cut record (its id cut too): the caller keeps it as the carry
    return np.asarray(out, np.int64)
