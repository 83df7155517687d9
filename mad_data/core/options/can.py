"""``[can]`` and ``[resample]``: where each canonical channel comes from, how logs are read, the
limits that refuse a hostile log, and the tidy time base."""

from __future__ import annotations

import re
from typing import Any, ClassVar, Literal

from pydantic import Field, field_validator

from mad_data.core.bounded import BoundedModel
from mad_data.core.channels import CHANNELS, MessageSignal  # CHANNELS also re-exported from here
from mad_data.core.options import OptionsModel
from mad_data.core.units import units_note


class _Options(OptionsModel):
    pass


class ChannelMap(_Options, MessageSignal):
    """Where one canonical channel comes from: ``MESSAGE.SIGNAL`` in the database."""

    #: printed under the table in docs/config.md: the units the converter accepts
    doc_note: ClassVar[str] = units_note()

    signal: str = Field(description="``MESSAGE.SIGNAL`` as the database names them")
    unit: str | None = Field(
        default=None, description="Unit of the raw signal; when absent the database's unit string is used."
    )
    full_scale: float | None = Field(
        default=None,
        gt=0,
        description="throttle and brake only: the raw value that counts as 100 % (a pressure, a 0-255 count); "
        "the channel is then ``value / full_scale x 100`` whatever the unit says",
    )

    @field_validator("signal")
    @classmethod
    def _message_dot_signal(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z_]\w*\.[A-Za-z_]\w*", value):
            raise ValueError(f"expected MESSAGE.SIGNAL as the database names them, got {value!r}")
        return value


def _check_channels(value: dict[str, ChannelMap], required: bool) -> dict[str, ChannelMap]:
    unknown = sorted(set(value) - set(CHANNELS))
    if unknown:
        raise ValueError(f"unknown channel(s) {unknown}; expected some of {list(CHANNELS)}")
    missing = [c for c in ("speed_mps",) if c not in value]  # without throttle the label rule says so
    if required and missing:
        raise ValueError(f"channel(s) {missing} must be mapped")
    return value


class DriverCan(_Options):
    """Per-driver exceptions: another channel map (merged over the study's) or another bus."""

    channels: dict[str, ChannelMap] = Field(
        default={},
        description="this driver's channel tables, merged over the study's ``[can.channels]`` (a car of another model)",
    )
    bus: int | None = Field(default=None, description="this driver's bus/channel, replacing ``[can] bus``")

    @field_validator("channels")
    @classmethod
    def _known_channels(cls, value: dict[str, ChannelMap]) -> dict[str, ChannelMap]:
        return _check_channels(value, required=False)


def _bound(low: float, high: float, what: str) -> Any:
    return Field(default=(low, high), strict=False, description=f"[least, greatest] {what}")  # a TOML array


class ChannelBounds(_Options):
    """The values each canonical channel can physically take. A log decoded with another car's
    database, or a signal of the wrong byte order, gives values outside them.

    Every decoded sample of a channel (converted, before resampling) is checked; those outside are
    counted in the ingest report (``channel_ranges``) and warned about by ``ingest``, ``build`` and
    ``validate``. They are kept: the bounds find a wrong database, they do not clean a drive. A
    signal's decoded values are checked the same way against the range its database states
    (``signal_ranges``)."""

    speed_mps: tuple[float, float] = _bound(0.0, 100.0, "speed, m/s (100 m/s is 360 km/h)")
    throttle_pct: tuple[float, float] = _bound(0.0, 100.0, "throttle, %")
    brake_pct: tuple[float, float] = _bound(0.0, 100.0, "brake, %")
    steering_deg: tuple[float, float] = _bound(
        -1000.0, 1000.0, "steering wheel angle, degrees (lock to lock is at most about 2 x 600)"
    )

    @field_validator("*")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if not value[0] <= value[1]:
            raise ValueError(f"expected [least, greatest], got [{value[0]:g}, {value[1]:g}]")
        return value


class _Bounded(_Options, BoundedModel):
    """A section with limits, left out of its dump at their defaults (see :mod:`mad_data.core.bounded`)."""


class CanSection(_Bounded):
    limit_fields: ClassVar[tuple[str, ...]] = ("max_line_bytes", "max_inflate_ratio", "max_inflated_bytes")

    database: str = Field(
        default="can/vehicle.dbc", description="The signal database (DBC, KCD, SYM, ARXML) shared by the study's logs."
    )
    channels: dict[str, ChannelMap] = Field(
        description="one table per canonical channel (``speed_mps``, ``throttle_pct``, ``brake_pct``, ``steering_deg``); "
        "``speed_mps`` and ``throttle_pct`` are required, an unmapped optional channel is an all-NaN column"
    )
    on_bad_frame: Literal["error", "skip"] = Field(
        default="error",
        description="``error``: a malformed frame or line stops the build; ``skip``: it is counted and skipped.",
    )
    reader: Literal["fast", "python-can"] = Field(
        default="fast",
        description=(
            "``fast``: the toolkit's array readers and decoder; ``python-can``: LogReader + cantools frame "
            "by frame (the reference; slow)."
        ),
    )
    id_match: Literal["auto", "exact", "j1939"] = Field(
        default="auto",
        description=(
            "how log ids find database messages: ``exact`` id and id type; ``j1939``: 29-bit ids by "
            "parameter group number (priority and source address ignored); ``auto``: ``j1939`` for the "
            "messages the database marks as J1939, ``exact`` for the rest."
        ),
    )
    bus: int | None = Field(
        default=None,
        description=(
            "only frames of this bus/channel, numbered as the log writes it (BLF, ASC and MF4 count from 1; "
            "candump's ``can0`` and the panda CSV ``Bus`` column from 0); none: every bus."
        ),
    )
    drivers: dict[str, DriverCan] = Field(default={}, description="per-driver exceptions, keyed by driver id")
    bounds: ChannelBounds = Field(
        default=ChannelBounds(), description="the physical bounds of the channels, checked on every decoded sample"
    )
    max_line_bytes: int = Field(
        default=64 << 10,
        ge=256,
        description=(
            "a text log line (ASC, candump, CSV) longer than this many bytes is refused: real lines are "
            "under 300 characters"
        ),
    )
    max_inflate_ratio: float = Field(
        default=100.0,
        gt=0,
        description=(
            "a compressed log (``.gz``, BLF containers) may inflate to at most ``max_inflate_ratio`` times "
            "its size on disk (real logs: 5-10x), never less than 64 MiB, never more than "
            "``max_inflated_bytes``; past that it is refused as a decompression bomb"
        ),
    )
    max_inflated_bytes: int = Field(
        default=16 << 30, gt=0, description="and never to more than this many bytes, whatever its size (16 GiB)"
    )

    @field_validator("channels")
    @classmethod
    def _known_channels(cls, value: dict[str, ChannelMap]) -> dict[str, ChannelMap]:
        return _check_channels(value, required=True)

    def channels_for(self, driver_id: str) -> dict[str, ChannelMap]:
        override = self.drivers.get(driver_id)
        return {**self.channels, **override.channels} if override else dict(self.channels)

    def bus_for(self, driver_id: str) -> int | None:
        override = self.drivers.get(driver_id)
        return override.bus if override and override.bus is not None else self.bus


class ResampleSection(_Bounded):
    """The tidy time base: a grid at ``rate_hz`` from the log's first frame. Each grid point
    takes the last value received at or before it, if it is at most ``max_gap_s`` old, else
    none (NaN): a value is never carried across a longer gap between frames."""

    limit_fields: ClassVar[tuple[str, ...]] = ("max_samples", "max_jump_s")

    rate_hz: float = Field(
        default=10.0, gt=0, le=1000, description="the tidy time base: a grid at this rate from the log's first frame"
    )
    max_gap_s: float = Field(
        default=1.0,
        gt=0,
        description="a grid point takes the last value received at or before it if that value is at most this old "
        "(seconds), else none (NaN); a value is never carried across a longer gap",
    )
    max_duration_s: float = Field(
        default=86400.0,
        gt=0,
        description="a log spanning longer than this is refused: a corrupt timestamp, not a drive",
    )
    max_samples: int = Field(
        default=10_000_000,
        gt=0,
        description=(
            "a grid of more samples than this is refused (duration x rate_hz; 10 M samples are 11.6 days at "
            "10 Hz, 2.8 hours at 1 kHz), so that memory stays bounded whatever the timestamps say"
        ),
    )
    max_jump_s: float = Field(
        default=3600.0,
        gt=0,
        description=(
            "two frames one after the other in the log more than this far apart in time (forwards or "
            "backwards) are refused: a corrupt timestamp, not a pause (raise it for a log that really pauses"
            " that long)"
        ),
    )
