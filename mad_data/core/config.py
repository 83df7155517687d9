"""``mad-data.toml``: where each input of a study is, how CAN signals map to channels, and the
options of every stage. Loaded once, validated early, passed on as data.

Every path in the file is relative to the raw folder that holds it and may not leave it.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field, ValidationError

from mad_data.core.errors import ConfigError
from mad_data.core.files import (  # noqa: F401
    MAX_TOML_DEPTH,
    load_toml_bounded,
    parse_toml,
    toml_line_of,
    toml_validation_error,
)
from mad_data.core.options import OptionsModel
from mad_data.core.options.can import CHANNELS, CanSection, ChannelMap, DriverCan, ResampleSection  # noqa: F401
from mad_data.core.options.dataset import DatasetSection
from mad_data.core.options.demos import DemosSection
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.core.options.interviews import InterviewOptions
from mad_data.core.options.report import ReportSection
from mad_data.core.options.survey import HumanEvalSection

CONFIG_NAME = "mad-data.toml"


class _Section(OptionsModel):
    pass


class StudySection(_Section):
    name: str = Field(default="unnamed study", description="the study's name, shown in reports")
    drivers: str = Field(
        default="drivers.csv",
        description=(
            "CSV with columns driver_id, group and optional can_log, label (``risky``, ``cautious`` or "
            "empty: a label given by hand) and mdsi/interview columns."
        ),
    )


class DriverStatsSection(_Section):
    """How per-driver means treat a stopped car.

    ``include`` (default): every sample counts, stops at lights included; the study reports the
    human drivers' average speed over the drive (6.40 m/s over a 5.7 km urban route is about
    15 minutes, stops included). ``exclude``: samples below ``stationary_speed_mps`` are dropped,
    as the paper does for the agents' metrics."""

    stationary: Literal["include", "exclude"] = Field(
        default="include",
        description="``include``: every sample with a speed counts, stops at red lights included (the study's "
        "human average speed); ``exclude``: samples below ``stationary_speed_mps`` are left out of all means",
    )
    stationary_speed_mps: float = Field(default=0.1, ge=0, description="threshold for ``exclude``, m/s")


class MdsiSection(_Section):
    """MDSI answers, the scoring key, and how a self-reported style is read from the scores."""

    answers: str = Field(
        default="mdsi/answers.csv",
        description="one row per driver: ``driver_id`` then one column per item, integers 1-6, empty for unanswered",
    )
    key: str = Field(default="mdsi/key.csv", description="the scoring key: ``item,factor,reverse``")
    min_answered: float = Field(
        default=0.75, gt=0, le=1, description="a factor with fewer than this fraction of its items answered is missing"
    )
    style_rule: Literal["threshold", "dominant"] = Field(
        default="threshold",
        description=(
            "``threshold``: the risky (cautious) group mean is at least ``style_threshold`` and above the "
            "other group's; ``dominant``: the style of the driver's single highest factor"
        ),
    )
    style_threshold: float = Field(
        default=4.0,
        ge=1,
        le=6,
        description="for ``threshold``: the least risky (cautious) score, on the 1-6 scale, for that style",
    )


class StyleSection(_Section):
    """The driving side of a label: which outlier test decides, and its parameters.

    All three tests are computed and reported; ``speed_test`` is the one the label uses. The
    default, the generalised ESD (Grubbs' test iterated), suits a cohort of a few dozen drivers
    with several outliers on both sides, where one extreme driver inflates the standard
    deviation enough to hide the next (masking) under a plain z-score."""

    speed_test: Literal["esd", "z", "iqr"] = Field(
        default="esd",
        description="the outlier test the label uses: ``esd`` (generalised ESD), ``z``, ``iqr``; all three are reported",
    )
    alpha: float = Field(default=0.05, gt=0, lt=1, description="significance level of the generalised ESD")
    max_outliers: int | None = Field(
        default=None,
        ge=1,
        description="upper bound on outliers for the generalised ESD; default: a quarter of the cohort",
    )
    z_threshold: float = Field(default=2.0, gt=0, description="for ``z``: standard deviations from the cohort mean")
    iqr_k: float = Field(default=1.5, gt=0, description="for ``iqr``: interquartile ranges beyond the quartiles")
    throttle_rule: Literal["above_mean", "outlier", "ignore"] = Field(
        default="above_mean",
        description=(
            "``above_mean``: a risky label also needs throttle above the cohort mean (cautious: below); "
            "``outlier``: throttle must be an outlier too; ``ignore``: speed alone decides"
        ),
    )
    require_questionnaire: bool = Field(
        default=True,
        description=(
            "``true``: a label needs the MDSI self-report to agree with the driving; ``false``: the outlier "
            "tests alone decide (for studies without MDSI answers)"
        ),
    )


class Config(_Section):
    study: StudySection = Field(default=StudySection(), description="the study's name and roster")
    can: CanSection | None = Field(
        default=None, description="absent: the study has no CAN logs (labels come from drivers.csv)"
    )
    resample: ResampleSection = Field(default=ResampleSection(), description="the tidy time base and its limits")
    driver_stats: DriverStatsSection = Field(
        default=DriverStatsSection(), description="how per-driver means treat a stopped car"
    )
    mdsi: MdsiSection = Field(
        default=MdsiSection(), description="MDSI answers, the scoring key, and how a self-reported style is read"
    )
    style: StyleSection = Field(
        default=StyleSection(), description="the driving side of a label: which outlier test decides"
    )
    evaluate: EvaluateSection = Field(default=EvaluateSection(), description="every choice the evaluator makes")
    interviews: InterviewOptions = Field(default=InterviewOptions(), description="how the interview folder is read")
    demos: DemosSection = Field(
        default=DemosSection(), description="how interview units become demonstrations and which are chosen"
    )
    report: ReportSection = Field(default=ReportSection(), description="how the report shows numbers and draws figures")
    humaneval: HumanEvalSection = Field(
        default=HumanEvalSection(), description="the human-evaluation questionnaires, validity filters and tests"
    )
    dataset: DatasetSection = Field(
        default=DatasetSection(), description="what the dataset card says that the data cannot"
    )

    def section_digest(self, *names: str) -> str:
        """sha256 of the named sections, so a stage reruns only when its own options change."""
        data = {name: _dump(getattr(self, name)) for name in names}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _dump(section: BaseModel | None) -> dict[str, Any] | None:
    return None if section is None else section.model_dump(mode="json")


def declared(section: BaseModel | None, field: str) -> bool:
    """Whether ``mad-data.toml`` set ``field`` of ``section`` itself (a path the user named must
    exist; a default path that is missing only means the study lacks that input)."""
    return section is not None and field in section.model_fields_set


def load_config(raw_dir: str | Path, overrides: dict[str, Any] | tuple[tuple[str, Any], ...] = ()) -> Config:
    """Read and validate ``<raw_dir>/mad-data.toml``; ``overrides`` maps dotted keys
    (``can.on_bad_frame``) to values that replace the file's (the command line's options)."""
    path = Path(raw_dir) / CONFIG_NAME
    if not os.path.lexists(path):  # anything else by that name is refused by load_toml_bounded
        raise ConfigError(path, f"no {CONFIG_NAME} here; `mad-data sample --out DIR` writes an example")
    return load_config_file(path, overrides)


def load_config_file(
    path: str | Path,
    overrides: dict[str, Any] | tuple[tuple[str, Any], ...] = (),
    *,
    read: Callable[[Path], tuple[dict[str, Any], str]] = load_toml_bounded,
) -> Config:
    """The one loader of a ``mad-data.toml``, wherever it is: the build's and validate's (the
    study's, :func:`load_config`), the evaluator's (``[evaluate]``) and the report's (``[report]``,
    ``[humaneval]``) read the same :class:`Config`, so a file one command accepts no other refuses.
    Paths in it are relative to its folder; ``read`` returns ``(document, text)`` (bounded: a
    regular file of at most MAX_TOML_BYTES, keys and nesting bounded)."""
    path = Path(path)
    data, text = read(path)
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
        resolve_in(path.parent, rel, path, field)
    return config


def _paths_of(config: Config) -> Iterator[tuple[str, Any]]:
    yield "study.drivers", config.study.drivers
    if config.can is not None:
        yield "can.database", config.can.database
    yield "mdsi.answers", config.mdsi.answers
    yield "mdsi.key", config.mdsi.key
    yield "interviews.folder", config.interviews.folder
    for name in ("curation", "driver_template", "coach_template"):  # optional files of [demos]
        rel = getattr(config.demos, name)
        if rel is not None:
            yield f"demos.{name}", rel
    if config.demos.llm.enabled:  # the answers' cache folder stays in the study
        yield "demos.llm.cache", config.demos.llm.cache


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
        raise ConfigError(
            source,
            f"{rel!r} leaves the raw folder; expected a path inside it (no '..' or link out of it)",
            field=field,
            line=line,
        )
    return full
