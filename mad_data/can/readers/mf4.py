"""ASAM MDF 4 bus logs (CANedge and similar) through asammdf: the raw ``CAN_DataFrame`` records
of every channel group, read as arrays, decoded by the toolkit like any other log."""

from __future__ import annotations

import gc
import re
import sys
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.can.readers.base import DEFAULT_LIMITS, Limits
from mad_data.core.errors import InputError


def _open(MDF, path: Path):
    """``(mdf, None)`` or ``(None, why)``. asammdf leaves a half-built object behind when a file
    is not MDF, whose ``__del__`` fails later with a traceback on stderr: it is collected here,
    its complaint silenced."""
    try:
        return MDF(str(path)), None
    except Exception as exc:  # asammdf raises many kinds on a bad file
        problem = re.sub(r"'<mmap\.mmap [^>]*>'", "the file", str(exc)) or type(exc).__name__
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


def iter_chunks(path: Path, limits: Limits = DEFAULT_LIMITS, keep=None):
    try:
        from asammdf import MDF
    except ImportError:  # pragma: no cover - asammdf is a dependency
        raise InputError(path, "reading MF4 needs asammdf (pip install asammdf)") from None
    mdf, problem = _open(MDF, path)
    if mdf is None:
        raise InputError(path, f"cannot open as MDF: {problem}", field="offset 0")
    try:
        origin = mdf.header.start_time.timestamp()
        seen = 0
        for index, group in enumerate(mdf.groups):
            names = {str(channel.name) for channel in group.channels}
            if "CAN_DataFrame.ID" not in names or not group.channel_group.cycles_nr:
                continue
            frames = mdf.get("CAN_DataFrame", index, raw=False)
            records = frames.samples
            fields = records.dtype.names
            count = records.shape[0]
            ident = records["CAN_DataFrame.ID"].astype(np.uint64)
            raw = np.asarray(records["CAN_DataFrame.DataBytes"], np.uint8).reshape(count, -1)
            length = (
                records["CAN_DataFrame.DataLength"].astype(np.int32)
                if "CAN_DataFrame.DataLength" in fields
                else np.full(count, raw.shape[1], np.int32)
            )
            extended = (
                records["CAN_DataFrame.IDE"].astype(bool)
                if "CAN_DataFrame.IDE" in fields
                else (ident & 0x80000000) != 0
            )
            bus = (
                records["CAN_DataFrame.BusChannel"].astype(np.int32)
                if "CAN_DataFrame.BusChannel" in fields
                else np.full(count, -1, np.int32)
            )
            width = max(8, raw.shape[1])
            payload = np.zeros((count, width), np.uint8)
            payload[:, : raw.shape[1]] = raw
            payload[np.arange(width)[None, :] >= length[:, None]] = 0
            yield FrameChunk(
                origin + frames.timestamps.astype(np.float64),
                (ident & 0x1FFFFFFF).astype(np.uint32),
                extended,
                bus,
                length,
                payload,
                np.arange(seen, seen + count, dtype=np.int64),
                where_kind="frame",
            )
            seen += count
    finally:
        mdf.close()
