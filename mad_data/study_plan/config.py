"""``mad-data.toml``, composed: where each input of a study is, how CAN signals map to channels,
and the options of every stage. Loaded once, validated whole, before any stage runs, and passed on
as data.

This is the study floor's half of the one loader (``core/config.py`` holds the other: reading the
file, its line map and errors, one table at a time). The tables' models are core's own
(``core/options/``); composing them is the study's: the build, ``validate``, ``evaluate --config``
and ``report --config`` load the file through :func:`load_config_file`, so a table the build
refuses every command refuses, naming the same line. The stages below read only their own tables.

Every path in the file is relative to the raw folder that holds it and may not leave it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field, ValidationError

from mad_data.core.channels import CHANNELS  # noqa: F401
from mad_data.core.config import (  # noqa: F401  (CONFIG_NAME, declared, resolve_in: the old names, here too)
    CONFIG_NAME,
    Overrides,
    Read,
    config_file,
    declared,
    read_document,
    resolve_in,
)
from mad_data.core.errors import ConfigError
from mad_data.core.files import load_toml_bounded, toml_validation_error
from mad_data.core.options import OptionsModel
from mad_data.core.options.can import CanSection, ChannelMap, DriverCan, ResampleSection  # noqa: F401
from mad_data.core.options.dataset import DatasetSection
from mad_data.core.options.demos import DemosSection
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.core.options.interviews import InterviewOptions
from mad_data.core.options.report import ReportSection
from mad_data.core.options.study import DriverStatsSection, MdsiSection, StudySection, StyleSection
from mad_data.core.options.survey import HumanEvalSection


class Config(OptionsModel):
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

    def digest(self) -> str:
        """sha256 of every section: the manifest's ``config_sha256`` (what the engine's runner
        needs of the config, :class:`mad_data.engine.runner.StudyConfig`)."""
        return self.section_digest(*type(self).model_fields)


def _dump(section: BaseModel | None) -> dict[str, Any] | None:
    return None if section is None else section.model_dump(mode="json")


def load_config(raw_dir: str | Path, overrides: Overrides = ()) -> Config:
    """Read and validate ``<raw_dir>/mad-data.toml``; ``overrides`` maps dotted keys
    (``can.on_bad_frame``) to values that replace the file's (the command line's options)."""
    return load_config_file(config_file(raw_dir), overrides)


def load_config_file(
    path: str | Path,
    overrides: Overrides = (),
    *,
    read: Read = load_toml_bounded,
) -> Config:
    """The one loader of a whole ``mad-data.toml``, wherever it is: the build's and validate's (the
    study's, :func:`load_config`), ``evaluate --config``'s (``[evaluate]``) and ``report
    --config``'s (``[report]``, ``[humaneval]``) read the same :class:`Config`, so a file one
    command accepts no other refuses.
    Paths in it are relative to its folder; ``read`` returns ``(document, text)`` (bounded: a
    regular file of at most MAX_TOML_BYTES, keys and nesting bounded)."""
    path = Path(path)
    data, text = read_document(path, overrides, read=read)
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


def evaluate_options(
    config_path: str | Path | None, runs_dir: str | Path | None = None
) -> tuple[EvaluateSection, Path | None]:
    """``mad-data evaluate --config``'s options: the ``[evaluate]`` table of the file
    :func:`mad_data.evaluate.api.options_file` finds, read whole as the build reads it (a bad
    ``[resample]`` is refused with the build's line); defaults without a file."""
    from mad_data.evaluate.api import options_file
    from mad_data.evaluate.readers import load_toml

    path = options_file(config_path, runs_dir)
    if path is None:
        return EvaluateSection(), None
    return load_config_file(path, read=lambda p: load_toml(p, ConfigError)).evaluate, path


def report_options(config_path: str | Path | None) -> tuple[ReportSection, HumanEvalSection]:
    """``mad-data report --config``'s options: the ``[report]`` and ``[humaneval]`` tables, the file
    read whole as the build reads it; defaults without a file."""
    from mad_data.report.build import report_options_file

    path = report_options_file(config_path)
    if path is None:
        return ReportSection(), HumanEvalSection()
    config = load_config_file(path)
    return config.report, config.humaneval
