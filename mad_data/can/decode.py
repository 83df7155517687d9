"""Decoding signals of whole payload matrices at once, to the same values as cantools.

A :class:`SignalPlan` is compiled once per signal from the cantools model (start bit, length,
byte order, sign, float or integer, scale, offset, multiplexer); :func:`decode` then extracts the
raw field from every row, applies sign, float reinterpretation, scale and offset, and says which
rows carry the signal (multiplexed signals only appear under their selector values).
Scaling is ``raw * scale + offset`` in float64, as cantools computes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SignalPlan:
    name: str
    start: int
    length: int
    big_endian: bool
    signed: bool
    is_float: bool
    scale: float
    offset: float
    selector: SignalPlan | None = None  # the multiplexer this signal depends on
    selector_values: tuple[int, ...] = ()

    @property
    def bytes_needed(self) -> int:
        """Payload bytes the field reaches into."""
        if self.big_endian:
            first = (self.start // 8) * 8 + (7 - self.start % 8)
            return (first + self.length - 1) // 8 + 1
        return (self.start + self.length - 1) // 8 + 1


def plan_problem(signal) -> str | None:
    """Why a cantools signal cannot be decoded as planned here, or ``None``: a negative start
    bit, a float neither 32 nor 64 bits long, a scale or offset that is not a finite float64 or
    that overflows float64 over the field's raw range."""
    if int(signal.start) < 0:
        return f"start bit {signal.start} is negative"
    length = int(signal.length)
    if signal.is_float and length not in (32, 64):
        return f"a float signal of {length} bits (IEEE floats are 32 or 64)"
    try:
        scale, offset = float(signal.scale), float(signal.offset)
    except (OverflowError, TypeError, ValueError):
        return f"scale {signal.scale!r} or offset {signal.offset!r} is not a float64"
    if not (math.isfinite(scale) and math.isfinite(offset)):
        return f"scale {scale!r} and offset {offset!r} must be finite"
    if not signal.is_float and 1 <= length <= 64:
        low, high = (-(2.0 ** (length - 1)), 2.0 ** (length - 1)) if signal.is_signed else (0.0, 2.0**length)
        if not all(math.isfinite(raw * scale + offset) for raw in (low, high)):
            return f"scale {scale!r} and offset {offset!r} overflow float64 over the {length}-bit raw range"
    return None


def plan_signal(message, name: str) -> SignalPlan:
    """Compile ``message.name`` (a cantools Message) into a plan, multiplexers included; a
    ValueError for a signal :func:`plan_problem` refuses."""
    signal = message.get_signal_by_name(name)
    problem = plan_problem(signal)
    if problem:
        raise ValueError(f"message {message.name}, signal {name}: {problem}")
    selector = None
    values: tuple[int, ...] = ()
    if signal.multiplexer_ids is not None and signal.multiplexer_signal is not None:
        selector = plan_signal(message, signal.multiplexer_signal)
        values = tuple(int(v) for v in signal.multiplexer_ids)
    return SignalPlan(
        name=signal.name,
        start=signal.start,
        length=signal.length,
        big_endian=signal.byte_order == "big_endian",
        signed=bool(signal.is_signed),
        is_float=bool(signal.is_float),
        scale=float(signal.scale),
        offset=float(signal.offset),
        selector=selector,
        selector_values=values,
    )


def _window(data: np.ndarray, first_byte: int, big_endian: bool) -> np.ndarray:
    """The 8 bytes from ``first_byte`` of every row as one uint64 (zero past the payload)."""
    n, width = data.shape
    window = np.zeros((n, 8), np.uint8)
    take = max(0, min(8, width - first_byte))
    if take:
        window[:, :take] = data[:, first_byte : first_byte + take]
    word = window.view(">u8" if big_endian else "<u8").reshape(n)
    return word.astype(np.uint64)


def raw_field(data: np.ndarray, plan: SignalPlan) -> np.ndarray:
    """The unsigned raw bits of the signal in every row (uint64)."""
    length = plan.length
    mask = np.uint64((1 << length) - 1) if length < 64 else np.uint64(0xFFFFFFFFFFFFFFFF)
    if plan.big_endian:
        first = (plan.start // 8) * 8 + (7 - plan.start % 8)  # the MSB's bit index in send order
        last = first + length - 1
        window = 0 if last < 64 else first // 8
        if last - 8 * window < 64:
            return (_window(data, window, True) >> np.uint64(63 - (last - 8 * window))) & mask
    else:
        window = 0 if plan.start + length <= 64 else plan.start // 8
        if plan.start - 8 * window + length <= 64:
            return (_window(data, window, False) >> np.uint64(plan.start - 8 * window)) & mask
    return _raw_field_slow(data, plan)


def _raw_field_slow(data: np.ndarray, plan: SignalPlan) -> np.ndarray:
    """Fields that straddle more than 8 bytes (long signals at odd offsets in CAN FD frames)."""
    out = np.zeros(data.shape[0], np.uint64)
    for row in range(data.shape[0]):
        payload = bytes(data[row])
        if plan.big_endian:
            first = (plan.start // 8) * 8 + (7 - plan.start % 8)
            value = int.from_bytes(payload, "big")
            shift = len(payload) * 8 - (first + plan.length)
        else:
            value = int.from_bytes(payload, "little")
            shift = plan.start
        out[row] = (value >> shift) & ((1 << plan.length) - 1)
    return out


def physical(raw: np.ndarray, plan: SignalPlan) -> np.ndarray:
    """Raw bits → scaled float64 values."""
    if plan.is_float:
        if plan.length == 32:
            with np.errstate(invalid="ignore"):  # signalling NaNs stay NaN, as in cantools
                value = raw.astype(np.uint32).view(np.float32).astype(np.float64)
        elif plan.length == 64:
            value = raw.view(np.float64).copy()
        else:
            raise ValueError(f"float signal {plan.name} of {plan.length} bits")
    else:
        if plan.signed and plan.length == 64:
            integer = raw.view(np.int64)
        elif plan.signed:
            signed = raw.astype(np.int64)
            integer = signed - (((signed >> (plan.length - 1)) & 1) << plan.length)
        else:
            integer = raw
        if plan.scale.is_integer() and plan.offset.is_integer():
            # cantools keeps integer conversions in exact integer arithmetic: round once, at the end
            if plan.length <= 52 and abs(plan.scale) < 2**10 and abs(plan.offset) < 2**52:
                return (integer.astype(np.int64) * int(plan.scale) + int(plan.offset)).astype(np.float64)
            return np.array([float(int(v) * int(plan.scale) + int(plan.offset)) for v in integer.tolist()], np.float64)
        value = integer.astype(np.float64)
    return value * plan.scale + plan.offset


def present(data: np.ndarray, plan: SignalPlan) -> np.ndarray:
    """Rows that carry the signal: all, or those whose multiplexer selects it (recursively)."""
    if plan.selector is None:
        return np.ones(data.shape[0], bool)
    selector = plan.selector
    raw = raw_field(data, selector)
    if selector.signed and selector.length < 64:
        raw = physical(
            raw, SignalPlan(selector.name, selector.start, selector.length, selector.big_endian, True, False, 1.0, 0.0)
        ).astype(np.int64)
    chosen = np.isin(raw.astype(np.int64), np.asarray(plan.selector_values, np.int64))
    return chosen & present(data, selector)


def decode(data: np.ndarray, plan: SignalPlan) -> tuple[np.ndarray, np.ndarray]:
    """(values, rows that carry the signal) for every row of ``data``."""
    return physical(raw_field(data, plan), plan), present(data, plan)


def undecodable(data: np.ndarray, length: np.ndarray, message) -> np.ndarray:
    """Rows cantools refuses for ``message``: payload shorter than the message, or a
    multiplexer value the database does not define (top-level multiplexers)."""
    bad = length < message.length
    for signal in message.signals:
        if not signal.is_multiplexer or signal.multiplexer_ids is not None:
            continue
        defined = {
            int(v) for s in message.signals if s.multiplexer_signal == signal.name for v in (s.multiplexer_ids or ())
        }
        plan = plan_signal(message, signal.name)
        values, _ = decode(data, plan)
        bad |= ~np.isin(values.astype(np.int64), np.asarray(sorted(defined), np.int64))
    return bad
