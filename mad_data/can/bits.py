"""Signal bit fields on whole arrays of 8-byte payloads, DBC bit numbering.

Intel (little-endian) signals start at their least significant bit, counted from bit 0 of byte 0
upwards. Motorola (big-endian) signals start at their most significant bit, numbered the DBC way
(bit 7 of byte 0 is start bit 7, bit 0 of byte 1 is start bit 8), and run towards the last byte.
"""

from __future__ import annotations

import numpy as np


def _shift(start: int, length: int, big_endian: bool) -> int:
    """Shift of the signal's least significant bit within the payload read as one 64-bit
    integer (little-endian word for Intel, big-endian word for Motorola)."""
    if not big_endian:
        return start
    msb = (start // 8) * 8 + (7 - start % 8)  # position counted from the first bit sent
    return 63 - (msb + length - 1)


def to_raw(physical: np.ndarray, scale: float, offset: float, length: int, signed: bool) -> np.ndarray:
    """Physical values → raw unsigned field values (two's complement for signed signals)."""
    raw = np.rint((np.asarray(physical, dtype=np.float64) - offset) / scale).astype(np.int64)
    low, high = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
    raw = np.clip(raw, low, high)
    return (raw & ((1 << length) - 1)).astype(np.uint64) if length < 64 else raw.astype(np.uint64)


def pack(fields: list[tuple[np.ndarray, int, int, bool]], count: int) -> np.ndarray:
    """Pack raw field values into ``count`` 8-byte payloads (uint8 array of shape (count, 8)).

    Each field is ``(raw_uint64, start_bit, length, big_endian)``."""
    little = np.zeros(count, dtype=np.uint64)
    big = np.zeros(count, dtype=np.uint64)
    for raw, start, length, big_endian in fields:
        word = np.asarray(raw, dtype=np.uint64) << np.uint64(_shift(start, length, big_endian))
        if big_endian:
            big |= word
        else:
            little |= word
    payload = little.astype("<u8").view(np.uint8).reshape(count, 8)
    payload |= big.astype(">u8").view(np.uint8).reshape(count, 8)
    return payload
