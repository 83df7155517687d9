"""The sample's BLF writer: classic CAN frames as Vector's Binary Logging Format, byte for byte
the file python-can's ``BLFWriter`` (4.6, default compression) wrote for the committed sample, but
without python-can: the sample must regenerate to identical bytes under every python-can the
bounds allow, and python-can 4.3 wrote other timestamps (relative to the first frame, where later
4.6 counts from the header's millisecond) and so other bytes.

The layout: a 144-byte ``LOGG`` header (application 5, BLF version 2.6.8.1, sizes, object
count, start and stop as SYSTEMTIME in UTC), then ``LOG_CONTAINER`` objects each holding up to
128 KiB of the object stream, zlib-compressed at level 6 (an object may continue in the next
container). The stream is one ``CAN_MESSAGE`` object (header v1, nanosecond timestamps) a frame.
"""

from __future__ import annotations

import struct
import zlib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

HEADER_SIZE = 144
CONTAINER_SIZE = 128 * 1024
_HEADER = struct.Struct("<4sLBBBBBBBBQQLL8H8H")
_OBJECT_BASE = struct.Struct("<4sHHLL")  # signature, header size, header version, object size, type
_CONTAINER = struct.Struct("<H6xL4x")  # compression method, uncompressed size
_LOG_CONTAINER, _CAN_MESSAGE, _ZLIB = 10, 1, 2
_TIME_ONE_NANS = 2
_EXTENDED = 0x80000000
#: the BLF channel of every frame: 2, as the committed sample has it (python-can's writer adds one
#: to a message's channel, counting from 0, and the sample's messages said channel 1)
CHANNEL = 2

#: one CAN_MESSAGE object: base header, v1 header, then channel, flags, dlc, id and 8 data bytes
_MESSAGE = np.dtype(
    [
        ("signature", "S4"),
        ("header_size", "<u2"),
        ("header_version", "<u2"),
        ("object_size", "<u4"),
        ("object_type", "<u4"),
        ("time_flags", "<u4"),
        ("client", "<u2"),
        ("version", "<u2"),
        ("timestamp", "<u8"),
        ("channel", "<u2"),
        ("flags", "u1"),
        ("dlc", "u1"),
        ("id", "<u4"),
        ("data", "u1", (8,)),
    ]
)


def _system_time(timestamp: float) -> tuple[int, ...]:
    """SYSTEMTIME (year, month, weekday with Sunday 0, day, hour, minute, second, millisecond)."""
    t = datetime.fromtimestamp(round(timestamp, 3), tz=timezone.utc)
    return (t.year, t.month, t.isoweekday() % 7, t.day, t.hour, t.minute, t.second, t.microsecond // 1000)


def message_stream(timestamp: np.ndarray, arbitration_id: np.ndarray, is_extended: np.ndarray, data: np.ndarray):
    """(object stream, start) of received classic frames on :data:`CHANNEL` at Unix times
    ``timestamp``: each object's time is nanoseconds after ``start``, the first frame's time cut
    to the millisecond the header can hold (truncated, as BLF writers do)."""
    start = int(float(timestamp[0]) * 1000) / 1000
    objects = np.zeros(len(timestamp), _MESSAGE)
    objects["signature"], objects["header_size"], objects["header_version"] = b"LOBJ", 32, 1
    objects["object_size"], objects["object_type"], objects["time_flags"] = (
        _MESSAGE.itemsize,
        _CAN_MESSAGE,
        _TIME_ONE_NANS,
    )
    # float64 arithmetic then truncation toward zero: the value int((t - start) * 1e9) has
    objects["timestamp"] = np.maximum(((np.asarray(timestamp, dtype=float) - start) * 1e9).astype(np.int64), 0)
    objects["channel"], objects["dlc"] = CHANNEL, data.shape[1]
    objects["id"] = np.asarray(arbitration_id, dtype=np.uint32) | np.where(is_extended, _EXTENDED, 0).astype(np.uint32)
    objects["data"] = data
    return objects.tobytes(), start


def write_blf(path: Path, timestamp: np.ndarray, arbitration_id: np.ndarray, is_extended: np.ndarray, data: np.ndarray):
    """Write the frames (``data``: n × 8 bytes, ``timestamp`` ascending, n ≥ 1) to ``path``."""
    stream, start = message_stream(timestamp, arbitration_id, is_extended, data)
    body = bytearray()
    uncompressed = HEADER_SIZE
    for at in range(0, len(stream), CONTAINER_SIZE):
        piece = stream[at : at + CONTAINER_SIZE]
        packed = zlib.compress(piece, 6)
        size = _OBJECT_BASE.size + _CONTAINER.size + len(packed)
        body += _OBJECT_BASE.pack(b"LOBJ", _OBJECT_BASE.size, 1, size, _LOG_CONTAINER)
        body += _CONTAINER.pack(_ZLIB, len(piece)) + packed + b"\0" * (size % 4)
        uncompressed += _OBJECT_BASE.size + _CONTAINER.size + len(piece)
    header = _HEADER.pack(
        b"LOGG",
        HEADER_SIZE,
        5,  # the application id python-can writes
        0,
        0,
        0,
        2,  # BLF version 2.6.8.1
        6,
        8,
        1,
        HEADER_SIZE + len(body),
        uncompressed,
        len(timestamp),
        0,
        *_system_time(start),
        *_system_time(float(timestamp[-1])),
    )
    Path(path).write_bytes(header + b"\0" * (HEADER_SIZE - len(header)) + bytes(body))
