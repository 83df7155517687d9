"""``mad-data.toml``: where each input of a study is, how CAN signals map to channels, and the
options of every stage. Loaded once, validated early, passed on as data.

Every path in the file is relative to the raw folder that holds it and may not leave it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from mad_data.can.options import CHANNELS, CanSection, ChannelMap, DriverCan, ResampleSection  # noqa: F401
from mad_data.core.errors import ConfigError, read_text
from mad_data.core.files import MAX_TOML_DEPTH, parse_toml, toml_line_of, toml_validation_error  # noqa: F401
from mad_data.dataset.options import DatasetSection
from mad_data.demos.options import DemosSection
from mad_data.evaluate.options import EvaluateSection
from mad_data.interviews.options import InterviewOptions
from mad_data.report.options import ReportSection
from mad_data.survey.options import HumanEvalSection

CONFIG_NAME = "mad-data.toml"


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class StudySection(_Section):
    name: str = "unnamed study"
    #: CSV with columns driver_id, group and optional can_log, label (``risky``, ``cautious`` or
    #: empty: a label given by hand) and mdsi/interview columns.
    drivers: str = "drivers.csv"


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
    #: ``true``: a label needs the MDSI self-report to agree with the driving; ``false``: the
    #: outlier tests alone decide (for studies without MDSI answers)
    require_questionnaire: bool = True


class Config(_Section):
    study: StudySection = StudySection()
    #: absent: the study has no CAN logs (labels come from drivers.csv)
    can: CanSection | None = None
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
        data = {name: _dump(getattr(self, name)) for name in names}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _dump(section: BaseModel | None):
    return None if section is None else section.model_dump(mode="json")


def declared(section: BaseModel | None, field: str) -> bool:
    """Whether ``mad-data.toml`` set ``field`` of ``section`` itself (a path the user named must
    exist; a default path that is missing only means the study lacks that input)."""
    return section is not None and field in section.model_fields_set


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
    if config.can is not None:
        yield "can.database", config.can.database
    yield "mdsi.answers", config.mdsi.answers
    yield "mdsi.key", config.mdsi.key
    yield "interviews.folder", config.interviews.folder


def resolve_in(
    raw_dir: str | Path, rel: str, source: str | Path, field: str | None = None, line: int | None = None
) -> Path:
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
