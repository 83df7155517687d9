"""``mad-data.toml``: where each input of a study is, how CAN signals map to channels, and the
options of every stage. Loaded once, validated early, passed on as data.

Every path in the file is relative to the raw folder that holds it and may not leave it.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from mad_data.core.bounded import BoundedModel
from mad_data.core.errors import ConfigError, read_text
from mad_data.core.files import MAX_TOML_DEPTH, parse_toml, toml_line_of, toml_validation_error  # noqa: F401
from mad_data.dataset.options import DatasetSection
from mad_data.demos.options import DemosSection
from mad_data.evaluate.options import EvaluateSection
from mad_data.interviews.options import InterviewOptions
from mad_data.report.options import ReportSection
from mad_data.survey.options import HumanEvalSection

CONFIG_NAME = "mad-data.toml"

#: The canonical channels every driver's telemetry has, in this column order.
CHANNELS = ("speed_mps", "throttle_pct", "brake_pct", "steering_deg")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class StudySection(_Section):
    name: str = "unnamed study"
    #: CSV with columns driver_id, group, can_log (and optional mdsi/interview columns).
    drivers: str = "drivers.csv"


class ChannelMap(_Section):
    """Where one canonical channel comes from: ``MESSAGE.SIGNAL`` in the database."""

    signal: str
    #: Unit of the raw signal; when absent the database's unit string is used.
    unit: str | None = None
    #: For pressures: the value that counts as 100 % (in the signal's unit).
    full_scale: float | None = Field(default=None, gt=0)

    @field_validator("signal")
    @classmethod
    def _message_dot_signal(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z_]\w*\.[A-Za-z_]\w*", value):
            raise ValueError(f"expected MESSAGE.SIGNAL as the database names them, got {value!r}")
        return value

    @property
    def message(self) -> str:
        return self.signal.split(".", 1)[0]

    @property
    def signal_name(self) -> str:
        return self.signal.split(".", 1)[1]


def _check_channels(value: dict[str, ChannelMap], required: bool) -> dict[str, ChannelMap]:
    unknown = sorted(set(value) - set(CHANNELS))
    if unknown:
        raise ValueError(f"unknown channel(s) {unknown}; expected some of {list(CHANNELS)}")
    missing = [c for c in ("speed_mps", "throttle_pct") if c not in value]
    if required and missing:
        raise ValueError(f"channel(s) {missing} must be mapped")
    return value


class DriverCan(_Section):
    """Per-driver exceptions: another channel map (merged over the study's) or another bus."""

    channels: dict[str, ChannelMap] = {}
    bus: int | None = None

    @field_validator("channels")
    @classmethod
    def _known_channels(cls, value: dict[str, ChannelMap]) -> dict[str, ChannelMap]:
        return _check_channels(value, required=False)


class _Bounded(_Section, BoundedModel):
    """A section with limits, left out of its dump at their defaults (see :mod:`mad_data.core.bounded`)."""


class CanSection(_Bounded):
    limit_fields: ClassVar[tuple[str, ...]] = ("max_line_bytes", "max_inflate_ratio", "max_inflated_bytes")

    #: The signal database (DBC, KCD, SYM, ARXML) shared by the study's logs.
    database: str = "can/vehicle.dbc"
    channels: dict[str, ChannelMap]
    #: ``error``: a malformed frame or line stops the build; ``skip``: it is counted and skipped.
    on_bad_frame: Literal["error", "skip"] = "error"
    #: ``fast``: the toolkit's array readers and decoder; ``python-can``: LogReader + cantools
    #: frame by frame (the reference; slow).
    reader: Literal["fast", "python-can"] = "fast"
    #: how log ids find database messages: ``exact`` id and id type; ``j1939``: 29-bit ids by
    #: parameter group number (priority and source address ignored); ``auto``: ``j1939`` for the
    #: messages the database marks as J1939, ``exact`` for the rest.
    id_match: Literal["auto", "exact", "j1939"] = "auto"
    #: only frames of this bus/channel, numbered as the log writes it (BLF, ASC and MF4 count
    #: from 1; candump's ``can0`` and the panda CSV ``Bus`` column from 0); none: every bus.
    bus: int | None = None
    #: per-driver exceptions, keyed by driver id
    drivers: dict[str, DriverCan] = {}
    #: a text log line (ASC, candump, CSV) longer than this many bytes is refused: real lines are
    #: under 300 characters
    max_line_bytes: int = Field(default=64 << 10, ge=256)
    #: a compressed log (``.gz``, BLF containers) may inflate to at most ``max_inflate_ratio``
    #: times its size on disk (real logs: 5-10x), never less than 64 MiB, never more than
    #: ``max_inflated_bytes``; past that it is refused as a decompression bomb
    max_inflate_ratio: float = Field(default=100.0, gt=0)
    max_inflated_bytes: int = Field(default=16 << 30, gt=0)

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

    rate_hz: float = Field(default=10.0, gt=0, le=1000)
    max_gap_s: float = Field(default=1.0, gt=0)
    #: a log spanning longer than this is refused: a corrupt timestamp, not a drive
    max_duration_s: float = Field(default=86400.0, gt=0)
    #: a grid of more samples than this is refused (duration x rate_hz; 10 M samples are 11.6
    #: days at 10 Hz, 2.8 hours at 1 kHz), so that memory stays bounded whatever the timestamps say
    max_samples: int = Field(default=10_000_000, gt=0)
    #: two frames one after the other in the log more than this far apart in time (forwards or
    #: backwards) are refused: a corrupt timestamp, not a pause (raise it for a log that really
    #: pauses that long)
    max_jump_s: float = Field(default=3600.0, gt=0)


class DriverStatsSection(_Section):
    """How per-driver means treat a stopped car.

    ``include`` (default): every sample counts, stops at lights included; the study reports the
    human drivers' average speed over the drive (6.40 m/s over a 5.7 km urban route is about
    15 minutes, stops included). ``exclude``: samples below ``stationary_speed_mps`` are dropped,
    as the paper does for the agents' metrics."""

    stationary: Literal["include", "exclude"] = "include"
    stationary_speed_mps: float = Field(default=0.1, ge=0)


class MdsiSection(_Section):
    """MDSI answers, the scoring key, and how a self-reported style is read from the scores."""

    answers: str = "mdsi/answers.csv"
    key: str = "mdsi/key.csv"
    #: a factor with fewer than this fraction of its items answered is missing
    min_answered: float = Field(default=0.75, gt=0, le=1)
    #: ``threshold``: the risky (cautious) group mean is at least ``style_threshold`` and above the
    #: other group's; ``dominant``: the style of the driver's single highest factor
    style_rule: Literal["threshold", "dominant"] = "threshold"
    style_threshold: float = Field(default=4.0, ge=1, le=6)


class StyleSection(_Section):
    """The driving side of a label: which outlier test decides, and its parameters.

    All three tests are computed and reported; ``speed_test`` is the one the label uses. The
    default, the generalised ESD (Grubbs' test iterated), suits a cohort of a few dozen drivers
    with several outliers on both sides, where one extreme driver inflates the standard
    deviation enough to hide the next (masking) under a plain z-score."""

    speed_test: Literal["esd", "z", "iqr"] = "esd"
    alpha: float = Field(default=0.05, gt=0, lt=1)
    #: upper bound on outliers for the generalised ESD; default: a quarter of the cohort
    max_outliers: int | None = Field(default=None, ge=1)
    z_threshold: float = Field(default=2.0, gt=0)
    iqr_k: float = Field(default=1.5, gt=0)
    #: ``above_mean``: a risky label also needs throttle above the cohort mean (cautious: below);
    #: ``outlier``: throttle must be an outlier too; ``ignore``: speed alone decides
    throttle_rule: Literal["above_mean", "outlier", "ignore"] = "above_mean"


class Config(_Section):
    study: StudySection = StudySection()
    can: CanSection
    resample: ResampleSection = ResampleSection()
    driver_stats: DriverStatsSection = DriverStatsSection()
    mdsi: MdsiSection = MdsiSection()
    style: StyleSection = StyleSection()
    evaluate: EvaluateSection = EvaluateSection()
    interviews: InterviewOptions = InterviewOptions()
    demos: DemosSection = DemosSection()
    report: ReportSection = ReportSection()
    humaneval: HumanEvalSection = HumanEvalSection()
    dataset: DatasetSection = DatasetSection()

    def section_digest(self, *names: str) -> str:
        """sha256 of the named sections, so a stage reruns only when its own options change."""
        data = {name: getattr(self, name).model_dump(mode="json") for name in names}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def load_config(raw_dir: str | Path, overrides: dict | tuple = ()) -> Config:
    """Read and validate ``<raw_dir>/mad-data.toml``; ``overrides`` maps dotted keys
    (``can.on_bad_frame``) to values that replace the file's (the command line's options)."""
    path = Path(raw_dir) / CONFIG_NAME
    if not path.is_file():
        raise ConfigError(path, f"no {CONFIG_NAME} here; `mad-data sample --out DIR` writes an example")
    text = read_text(path)
    data = parse_toml(text, path)
    for dotted, value in dict(overrides).items():
        table = data
        *parents, leaf = dotted.split(".")
        for key in parents:
            table = table.setdefault(key, {})
        table[leaf] = value
    try:
        config = Config.model_validate(data)
    except ValidationError as exc:
        raise toml_validation_error(path, text, exc) from None
    for field, rel in _paths_of(config):
        resolve_in(raw_dir, rel, path, field)
    return config


def _paths_of(config: Config):
    yield "study.drivers", config.study.drivers
    yield "can.database", config.can.database
    yield "mdsi.answers", config.mdsi.answers
    yield "mdsi.key", config.mdsi.key
    yield "interviews.folder", config.interviews.folder


def resolve_in(raw_dir: str | Path, rel: str, source: str | Path, field: str | None = None, line: int | None = None) -> Path:
    """Resolve a path named by an input file, refusing anything outside the raw folder."""
    root = Path(raw_dir).resolve()
    if "\0" in rel:
        raise ConfigError(source, f"{rel!r} contains a NUL byte", field=field, line=line)
    candidate = Path(rel)
    if candidate.is_absolute():
        raise ConfigError(source, f"{rel!r} is absolute; paths are relative to the raw folder", field=field, line=line)
    full = (root / candidate).resolve()
    if full != root and root not in full.parents:
        raise ConfigError(source, f"{rel!r} leaves the raw folder", field=field, line=line)
    return full
