"""Decoded values against the range they can take: a signal against the range its database
states (``[0|250] "km/h"``), a canonical channel against its physical bounds (``can.bounds``).

A database whose ids match the log but whose layout does not (another car's file, a signal of the
wrong byte order) decodes without an error into values that cannot be true; counting the samples
outside is what tells. The tallies take the samples chunk by chunk (the fast path) or all at once
(the reference path) and give the same counts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pydantic's record: imported where one is made (a single log's ingest makes none)
    from mad_data.core.records import ValueRange

#: channel units, for the warning and the report
CHANNEL_UNITS = {"speed_mps": "m/s", "throttle_pct": "%", "brake_pct": "%", "steering_deg": "deg"}


@dataclass
class RangeTally:
    """Samples seen, samples outside ``[minimum, maximum]``, and the finite extremes."""

    minimum: float | None
    maximum: float | None
    unit: str | None
    source: str
    samples: int = 0
    outside: int = 0
    low: float | None = None
    high: float | None = None

    def add(self, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=np.float64)
        if not values.size:
            return
        self.samples += int(values.size)
        if self.minimum is not None or self.maximum is not None:
            # a hair of slack: a bound is often a scaled raw extreme (25000 x 0.01) computed in float
            low = -np.inf if self.minimum is None else self.minimum - 1e-9 * max(1.0, abs(self.minimum))
            high = np.inf if self.maximum is None else self.maximum + 1e-9 * max(1.0, abs(self.maximum))
            self.outside += int(values.size - np.count_nonzero((values >= low) & (values <= high)))
        finite = values[np.isfinite(values)]
        if finite.size:
            lo, hi = float(finite.min()), float(finite.max())
            self.low = lo if self.low is None else min(self.low, lo)
            self.high = hi if self.high is None else max(self.high, hi)

    def record(self, kind=None) -> ValueRange:
        """The tally as a :class:`ValueRange` (``kind``: another type taking its fields)."""
        if kind is None:
            from mad_data.core.records import ValueRange as kind
        return kind(
            minimum=self.minimum,
            maximum=self.maximum,
            unit=self.unit,
            source=self.source,
            samples=self.samples,
            outside=self.outside,
            observed_min=self.low,
            observed_max=self.high,
        )


def signal_tally(signal, database_name: str) -> RangeTally:
    """The tally of a mapped signal (:class:`mad_data.can.ingest.MappedSignal`) against its database."""
    return RangeTally(signal.minimum, signal.maximum, signal.unit, database_name)


def channel_tally(channel: str, bounds) -> RangeTally:
    """The tally of a canonical channel against ``can.bounds`` (a :class:`ChannelBounds`)."""
    low, high = getattr(bounds, channel)
    return RangeTally(low, high, CHANNEL_UNITS[channel], f"can.bounds.{channel}")


class Tallies:
    """One tally per mapped signal and per mapped channel of a log."""

    def __init__(self, mapped, bounds, database_name: str) -> None:
        self.signals = {f"{m.message}.{m.signal}": signal_tally(m, database_name) for m in mapped}
        self.channels = {m.channel: channel_tally(m.channel, bounds) for m in mapped}

    def add(self, signal, raw: np.ndarray, converted: np.ndarray) -> None:
        self.signals[f"{signal.message}.{signal.signal}"].add(raw)
        self.channels[signal.channel].add(converted)

    def report_fields(self, log_name: str, kind=None) -> dict:
        """The ingest report's ``signal_ranges``, ``channel_ranges`` (of ``kind``, default
        :class:`ValueRange`) and range warnings."""
        signals = {k: v.record(kind) for k, v in sorted(self.signals.items())}
        channels = {k: v.record(kind) for k, v in sorted(self.channels.items())}
        return {
            "signal_ranges": signals,
            "channel_ranges": channels,
            "warnings": range_warnings(log_name, signals, channels),
        }


def _number(value: float | None, digits: int = 6) -> str:
    return "" if value is None else f"{value:.{digits}g}"


def range_text(found: ValueRange) -> str:
    """``[0, 250] km/h``; an open side is empty (``[0, ]``). Bounds are as stated (10 digits)."""
    bounds = f"[{_number(found.minimum, 10)}, {_number(found.maximum, 10)}]"
    return bounds + (f" {found.unit}" if found.unit else "")


def observed_text(found: ValueRange) -> str:
    if found.observed_min is None:
        return "no finite value"
    return f"observed {_number(found.observed_min)} to {_number(found.observed_max)}"


def range_warnings(log_name: str, signals: dict[str, ValueRange], channels: dict[str, ValueRange]) -> list[str]:
    """One line per signal or channel with samples outside its range, naming the log."""
    lines = []
    for name, found in signals.items():
        if found.outside:
            lines.append(
                f"{log_name}: {name}: {found.outside} of {found.samples} samples outside the range "
                f"{found.source} states, {range_text(found)} ({observed_text(found)}); another car's "
                "database, or a wrong byte order, scale or offset?"
            )
    for name, found in channels.items():
        if found.outside:
            lines.append(
                f"{log_name}: {name}: {found.outside} of {found.samples} samples outside the physical bounds "
                f"{range_text(found)} ({found.source}; {observed_text(found)})"
            )
    return lines
