"""ASAM MDF 4 bus logs (CANedge and similar): the raw ``CAN_DataFrame`` records of every channel
group, read as arrays, decoded by the toolkit like any other log.

The records are read straight from the data blocks (:mod:`.mf4_layout` finds them,
:mod:`.mf4_data` reads them block by block): opening a file with asammdf parses and sorts all
its blocks first, which costs more than reading the frames. A layout those modules do not read
(:func:`why_asammdf` says which) is read through asammdf as before, where

asammdf trusts the file: its compressed blocks are checked first (:mod:`.mf4_blocks`, bounded
by the same limits as BLF and gzip), anything asammdf raises (or logs) on the way is one
:class:`InputError` naming the file and channel group, and a record that cannot be a CAN frame
(a flipped id, length or payload width) is a bad frame counted with its record number — or, when
most of a group is such records, the group is refused as corrupt."""

from __future__ import annotations

import gc
import logging
import mmap
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers import mf4_data
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits
from mad_data.can.readers.mf4_blocks import bomb, check_zipped_blocks
from mad_data.can.readers.mf4_layout import PREFIX, Blocks, Corrupt, Layout, Unsupported, bus_layout
from mad_data.core.errors import InputError

LOG = logging.getLogger(__name__)

#: the most data bytes of a CAN FD frame
MAX_PAYLOAD = 64


def _open(MDF, path: Path):
    """``(mdf, None)`` or ``(None, why)``. asammdf leaves a half-built object behind when a file
    is not MDF, whose ``__del__`` fails later with a traceback on stderr: it is collected here,
    its complaint silenced."""
    try:
        return MDF(str(path)), None
    except Exception as exc:  # asammdf raises many kinds on a bad file
        problem = _text(exc)
    previous = sys.unraisablehook

    def quiet(info):
        if getattr(info.object, "__qualname__", "").endswith("__del__") and "asammdf" in getattr(
            info.object, "__module__", ""
        ):
            return
        previous(info)

    sys.unraisablehook = quiet
    try:
        gc.collect()
    finally:
        sys.unraisablehook = previous
    return None, problem


def _text(exc: BaseException) -> str:
    problem = re.sub(r"'<mmap\.mmap [^>]*>'", "the file", str(exc)) or type(exc).__name__
    return f"{type(exc).__name__}: {problem}"[:300] if problem != type(exc).__name__ else problem


class _Quiet(logging.Handler):
    """asammdf's log records while a file is read: kept (the last names the block that failed),
    not printed on stderr."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.last: str | None = None

    def emit(self, record: logging.LogRecord) -> None:
        self.last = record.getMessage()[:200]


@contextmanager
def _quiet_asammdf():
    logger = logging.getLogger("asammdf")
    handler = _Quiet()
    own = list(logger.handlers)  # asammdf prints its records with a handler of its own
    for other in own:
        logger.removeHandler(other)
    logger.addHandler(handler)
    propagate, logger.propagate = logger.propagate, False
    try:
        yield handler
    finally:
        logger.removeHandler(handler)
        for other in own:
            logger.addHandler(other)
        logger.propagate = propagate


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    """The frames of every CAN_DataFrame channel group, block by block (``keep`` is not needed:
    a record's payload costs no parsing)."""
    with open(path, "rb") as handle:
        size = path.stat().st_size
        if size:
            with mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as data:
                plan = _plan(path, data, size, limits)
                if plan is not None and not plan[1].vlsd_payloads:
                    yield from _direct(path, *plan)
                    return
                if plan is not None:
                    # groups whose payloads would be VLSD records (CAN FD over 8 bytes), which
                    # this reader leaves to asammdf: read whole, kept only if none has records
                    try:
                        chunks = list(_direct(path, *plan))
                    except Unsupported as exc:
                        LOG.info("%s: read through asammdf: %s", path, exc)
                    else:
                        yield from chunks
                        return
    yield from _through_asammdf(path, limits)


def why_asammdf(path: Path) -> str | None:
    """Why ``path`` is read through asammdf (a layout the direct reader does not read), or ``None``."""
    with open(path, "rb") as handle:
        size = path.stat().st_size
        if not size:
            return "an empty file"
        with mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as data:
            try:
                layout = bus_layout(data, size)
            except Unsupported as exc:
                return str(exc)
            except Corrupt:
                return None
    # groups whose payloads are VLSD records go to asammdf once they hold records (a logger's
    # unfinished file may state 0 records for a group that has some: told only when read)
    if any(g.fields["DataBytes"].kind == "vlsd" and g.cycles for dg in layout.data_groups for g in dg.groups):
        return "CAN_DataFrame payloads in VLSD records"
    return None


def reader_name(path: Path) -> str:
    """The reader's name in the ingest report: the direct reader, or asammdf and why."""
    try:
        why = why_asammdf(path)
    except OSError:
        why = None
    return "mad-data mf4" if why is None else f"asammdf ({why})"


def _plan(path: Path, data, size: int, limits: Limits):
    """``(blocks, layout, leaves per data group)``, or ``None`` for a layout left to asammdf; a
    corrupt block is an :class:`InputError` naming its offset."""
    blocks = Blocks(data, size)
    try:
        layout = bus_layout(data, size)
        blocks.seen = layout.addresses
        found = [mf4_data.leaves(blocks, group.data) for group in layout.data_groups]
    except Unsupported as exc:
        LOG.info("%s: read through asammdf: %s", path, exc)
        return None
    except Corrupt as exc:
        raise InputError(path, f"cannot open as MDF: {exc.what}", field=f"offset {exc.offset}") from None
    if not layout.any_bus_group:
        raise InputError(path, "no CAN_DataFrame channel group: not a CAN bus-logging MF4 (or a corrupt one)")
    cap, total = limits.inflated_cap(size), 0
    for offset, stated in (item for leaves in found for item in mf4_data.stated_inflated(blocks, leaves)):
        total += stated
        if total > cap:
            raise bomb(path, offset, total, limits, size)
    return blocks, layout, found


def _direct(path: Path, blocks: Blocks, layout: Layout, found: list) -> Iterator[FrameChunk]:
    origin = datetime.fromtimestamp(layout.start_ns / 1e9, timezone.utc).timestamp()
    seen = 0
    ends = sorted(layout.addresses | {blocks.size})
    for group_data, leaves in zip(layout.data_groups, found, strict=True):
        by_id = {g.record_id: g for g in group_data.groups}
        counts = dict.fromkeys(by_id, 0)

        def pieces(leaves=leaves):
            for number, (offset, ident) in enumerate(leaves):
                end = None
                if layout.last_dt_unknown and ident == b"##DT" and number == len(leaves) - 1:
                    end = next(a for a in ends if a > offset)  # the next block, or the file's end
                yield offset, mf4_data.block_bytes(blocks, offset, ident, end)

        try:
            for split in mf4_data.records(group_data, pieces()):
                for rid, rows in split.items():
                    group = by_id[rid]
                    if group.fields["DataBytes"].kind == "vlsd":
                        raise Unsupported("CAN_DataFrame payloads in VLSD records")
                    t = origin + mf4_data.values(group.time, rows, counts[rid]).astype(np.float64)
                    fields = {
                        f"{PREFIX}.{name}": mf4_data.values(member, rows, counts[rid])
                        for name, member in group.fields.items()
                    }
                    counts[rid] += rows.shape[0]
                    chunk = _chunk(path, group.index, fields, rows.shape[0], t, seen)
                    seen += len(chunk) + len(chunk.bad)
                    yield chunk
        except Corrupt as exc:
            raise InputError(path, f"cannot open as MDF: {exc.what}", field=f"offset {exc.offset}") from None


def _through_asammdf(path: Path, limits: Limits) -> Iterator[FrameChunk]:
    try:
        from asammdf import MDF
    except ImportError:  # pragma: no cover - asammdf is a dependency
        raise InputError(path, "reading MF4 needs asammdf (pip install asammdf)") from None
    check_zipped_blocks(path, limits)
    with _quiet_asammdf() as log:
        mdf, problem = _open(MDF, path)
        if mdf is None:
            raise InputError(path, f"cannot open as MDF: {problem}", field="offset 0")
        index = None
        try:
            origin = mdf.header.start_time.timestamp()
            seen = 0
            buses = 0
            for index, group in enumerate(mdf.groups):
                names = {str(channel.name) for channel in group.channels}
                if "CAN_DataFrame.ID" not in names:
                    continue
                buses += 1
                if not group.channel_group.cycles_nr:
                    continue
                frames = mdf.get("CAN_DataFrame", index, raw=False)
                records = frames.samples
                fields = {name: records[name] for name in records.dtype.names}
                t = origin + frames.timestamps.astype(np.float64)
                chunk = _chunk(path, index, fields, records.shape[0], t, seen)
                seen += len(chunk) + len(chunk.bad)
                yield chunk
            index = None
            if not buses:  # a name flipped in a bus log reads as a log of nothing
                raise InputError(path, "no CAN_DataFrame channel group: not a CAN bus-logging MF4 (or a corrupt one)")
        except InputError:
            raise
        except Exception as exc:  # asammdf (and numpy on what it returns) fail in many ways on a corrupt file
            where = "the file" if index is None else f"channel group {index}"
            said = f" (asammdf: {log.last})" if log.last and log.last not in str(exc) else ""
            raise InputError(path, f"cannot read {where} as MDF: {_text(exc)}{said}") from None
        finally:
            mdf.close()


def _chunk(path: Path, group: int, records: dict, count: int, t: np.ndarray, first: int) -> FrameChunk:
    """The frames of ``count`` of one channel group's ``CAN_DataFrame`` records (numbered from
    ``first``; ``records``: member name → values); records that cannot be CAN frames are counted
    as bad, a group mostly of them refused."""
    fields = records
    if t.shape != (count,):
        raise InputError(path, f"channel group {group}: {t.size} timestamps for {count} records")
    ident = records["CAN_DataFrame.ID"].astype(np.uint64)
    raw = np.asarray(records["CAN_DataFrame.DataBytes"], np.uint8).reshape(count, -1)
    length = (
        records["CAN_DataFrame.DataLength"].astype(np.int64)
        if "CAN_DataFrame.DataLength" in fields
        else np.full(count, raw.shape[1], np.int64)
    )
    extended = records["CAN_DataFrame.IDE"].astype(bool) if "CAN_DataFrame.IDE" in fields else (ident & 0x80000000) != 0
    bus = (
        records["CAN_DataFrame.BusChannel"].astype(np.int64)
        if "CAN_DataFrame.BusChannel" in fields
        else np.full(count, -1, np.int64)
    )
    ident = ident & ~np.uint64(0x80000000)  # bit 31: the extended flag of the id, when IDE is absent
    wrong = {  # the last that applies names a record's problem
        "data length": (length < 0) | (length > min(raw.shape[1], MAX_PAYLOAD)),
        "id": ident > np.where(extended, 0x1FFFFFFF, 0x7FF),
        "bus channel": (bus < -1) | (bus > 0xFFFF),
    }
    good = ~(wrong["data length"] | wrong["id"] | wrong["bus channel"])
    bad_rows = np.flatnonzero(~good)
    problem = {row: name for name, rows in wrong.items() for row in np.flatnonzero(rows).tolist()}
    if bad_rows.size * 2 > count:
        row = int(bad_rows[0])
        raise InputError(
            path,
            f"channel group {group}: {bad_rows.size} of {count} CAN_DataFrame records cannot be CAN frames "
            f"(the first, frame {first + row}: {_describe(ident, length, bus, row)}); a corrupt file?",
        )
    bad = [
        InputError(
            path,
            f"bad frame: {problem[row]} out of range ({_describe(ident, length, bus, row)})",
            field=f"frame {first + row}",
        )
        for row in bad_rows.tolist()
    ]
    width = max(8, min(raw.shape[1], MAX_PAYLOAD))
    payload = np.zeros((count, width), np.uint8)
    payload[:, : min(raw.shape[1], width)] = raw[:, :width]
    if (length < raw.shape[1]).any():  # bytes past a frame's length are zero in a chunk
        payload[np.arange(width)[None, :] >= length[:, None]] = 0
    chunk = FrameChunk(
        t,
        ident.astype(np.uint32),
        extended,
        bus.astype(np.int32),
        length.astype(np.int32),
        payload,
        np.arange(first, first + count, dtype=np.int64),
        where_kind="frame",
    )
    if bad_rows.size:
        chunk = chunk.take(good)
    chunk.bad = bad
    return chunk


def _describe(ident, length, bus, row: int) -> str:
    return f"id 0x{int(ident[row]):X}, data length {int(length[row])}, bus {int(bus[row])}"
