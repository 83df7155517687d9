"""ASAM MDF 4 bus logs (CANedge and similar) through asammdf: the raw ``CAN_DataFrame`` records
of every channel group, read as arrays, decoded by the toolkit like any other log.

asammdf trusts the file: its compressed blocks are checked first (:mod:`.mf4_blocks`, bounded
by the same limits as BLF and gzip), anything asammdf raises (or logs) on the way is one
:class:`InputError` naming the file and channel group, and a record that cannot be a CAN frame
(a flipped id, length or payload width) is a bad frame counted with its record number — or, when
most of a group is such records, the group is refused as corrupt."""

from __future__ import annotations

import gc
import logging
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits
from mad_data.can.readers.mf4_blocks import check_zipped_blocks
from mad_data.core.errors import InputError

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
                chunk = _chunk(path, index, frames.samples, origin + frames.timestamps.astype(np.float64), seen)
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


def _chunk(path: Path, group: int, records, t: np.ndarray, first: int) -> FrameChunk:
    """The frames of one channel group's ``CAN_DataFrame`` records (numbered from ``first``);
    records that cannot be CAN frames are counted as bad, a group mostly of them refused."""
    fields = records.dtype.names
    count = records.shape[0]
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
    problem = np.full(count, "", object)
    problem[(length < 0) | (length > min(raw.shape[1], MAX_PAYLOAD))] = "data length"
    problem[ident > np.where(extended, 0x1FFFFFFF, 0x7FF)] = "id"
    problem[(bus < -1) | (bus > 0xFFFF)] = "bus channel"
    bad_rows = np.flatnonzero(problem != "")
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
    good = problem == ""
    width = max(8, min(raw.shape[1], MAX_PAYLOAD))
    payload = np.zeros((count, width), np.uint8)
    payload[:, : min(raw.shape[1], width)] = raw[:, :width]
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
    ).take(good)
    chunk.bad = bad
    return chunk


def _describe(ident, length, bus, row: int) -> str:
    return f"id 0x{int(ident[row]):X}, data length {int(length[row])}, bus {int(bus[row])}"
