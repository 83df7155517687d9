"""Reading ``mad-data.toml``, table by table: the generic half of the one loader.

The file is the study's; the study floor composes its tables into one model
(:class:`mad_data.study_plan.config.Config`, loaded by ``load_config``) and validates it whole
before any stage runs. What every floor needs to read it lives here, under all of them: the
bounded TOML read with its line map, errors as ``file:line: dotted.key: message``, the command
line's overrides, paths that may not leave the raw folder, and :func:`load_tables`, which
validates the tables a stage below the study plan reads (the evaluator's ``[evaluate]``, the
report's ``[report]`` and ``[humaneval]``, the demonstrations worker's ``[interviews]`` and
``[demos]``) against their models in ``core/options/`` and refuses a table no study file has.

Every path in the file is relative to the raw folder that holds it and may not leave it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Collection, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, cast

from mad_data.core.errors import ConfigError
from mad_data.core.files import (  # noqa: F401
    MAX_TOML_DEPTH,
    load_toml_bounded,
    parse_toml,
    toml_line_of,
    toml_validation_error,
)
from mad_data.core.lazy import lazy_exports

if TYPE_CHECKING:  # pydantic loads with the first table validated, not with this module
    from pydantic import BaseModel

CONFIG_NAME = "mad-data.toml"

#: the top-level tables of a ``mad-data.toml``, in the order of the composed config's fields
#: (``tests/test_config_one_loader.py`` checks that they are its fields)
TABLES = (
    "study",
    "can",
    "resample",
    "driver_stats",
    "mdsi",
    "style",
    "evaluate",
    "interviews",
    "demos",
    "report",
    "humaneval",
    "dataset",
)

Overrides = Mapping[str, Any] | tuple[tuple[str, Any], ...]
Read = Callable[[Path], tuple[dict[str, Any], str]]
M = TypeVar("M", bound="BaseModel")

#: the section models, offered here under their old names (importing one loads its module only)
_EXPORTS = {
    **dict.fromkeys(
        ("CHANNELS", "CanSection", "ChannelMap", "DriverCan", "ResampleSection"), "mad_data.core.options.can"
    ),
    **dict.fromkeys(
        ("StudySection", "DriverStatsSection", "MdsiSection", "StyleSection"), "mad_data.core.options.study"
    ),
    "DatasetSection": "mad_data.core.options.dataset",
    "DemosSection": "mad_data.core.options.demos",
    "EvaluateSection": "mad_data.core.options.evaluate",
    "InterviewOptions": "mad_data.core.options.interviews",
    "ReportSection": "mad_data.core.options.report",
    "HumanEvalSection": "mad_data.core.options.survey",
}
__getattr__, _lazy_dir = lazy_exports(__name__, _EXPORTS)


def __dir__() -> list[str]:
    return sorted({*globals(), *_lazy_dir()})


def read_document(
    path: str | Path, overrides: Overrides = (), *, read: Read = load_toml_bounded
) -> tuple[dict[str, Any], str]:
    """``(document, text)`` of the TOML file at ``path`` (bounded: a regular file of at most
    MAX_TOML_BYTES, keys and nesting bounded), with ``overrides`` (dotted keys such as
    ``can.on_bad_frame``, the command line's options) replacing the file's values."""
    data, text = read(Path(path))
    for dotted, value in dict(overrides).items():
        table = data
        *parents, leaf = dotted.split(".")
        for key in parents:
            table = table.setdefault(key, {})
        table[leaf] = value
    return data, text


def validate_table(path: str | Path, text: str, name: str, model: type[M], value: Any) -> M:
    """The table ``name`` of the file as ``model``; a bad value is a ConfigError naming its line
    and dotted key (``resample.rate_hz``), as the composed config names it."""
    from pydantic import ValidationError

    try:
        return model.model_validate(value)
    except ValidationError as exc:
        raise toml_validation_error(path, text, exc, prefix=(name,)) from None


def load_tables(
    path: str | Path,
    models: Mapping[str, type[BaseModel]],
    overrides: Overrides = (),
    *,
    known: Collection[str] = TABLES,
    read: Read = load_toml_bounded,
) -> dict[str, BaseModel]:
    """The tables ``models`` names (name → model) of the file at ``path``, each validated (an
    absent table is its model's defaults); a top-level key that is none of ``known`` (a
    ``[evalute]``) is refused as the composed config refuses it. Tables that are known but not
    asked for are not read: the study floor validates the file whole."""
    data, text = read_document(path, overrides, read=read)
    for key in data:
        if key not in known:
            raise ConfigError(path, "Extra inputs are not permitted", line=toml_line_of(text, (key,)), field=key)
    return {name: validate_table(path, text, name, model, data.get(name, {})) for name, model in models.items()}


def load_section(
    path: str | Path,
    name: str,
    model: type[M],
    overrides: Overrides = (),
    *,
    known: Collection[str] = TABLES,
    read: Read = load_toml_bounded,
) -> M:
    """One table of the file (:func:`load_tables`)."""
    return cast(M, load_tables(path, {name: model}, overrides, known=known, read=read)[name])


def config_file(raw_dir: str | Path) -> Path:
    """``<raw_dir>/mad-data.toml``, or a ConfigError saying how to get one."""
    path = Path(raw_dir) / CONFIG_NAME
    if not os.path.lexists(path):  # anything else by that name is refused by load_toml_bounded
        raise ConfigError(path, f"no {CONFIG_NAME} here; `mad-data sample --out DIR` writes an example")
    return path


def declared(section: BaseModel | None, field: str) -> bool:
    """Whether ``mad-data.toml`` set ``field`` of ``section`` itself (a path the user named must
    exist; a default path that is missing only means the study lacks that input)."""
    return section is not None and field in section.model_fields_set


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
