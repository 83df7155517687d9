"""The ``demonstrations`` stage of ``mad-data build``: interviews + driver labels → the
demonstrations the framework loads and its prompt files.

Reads ``drivers.parquet`` (an upstream output: ``driver_id``, ``label``) and every interview file
of ``interviews.folder``; writes, into the stage's temporary folder:

``demonstrations/cautious.jsonl``, ``demonstrations/risky.jsonl``
    the chosen demonstrations, one :class:`~mad_data.demos.Demonstration` per line, in prompt order
``demonstrations/units.parquet``
    every unit read, structured and scored, with why it was or was not chosen, its rank among its
    style's candidates, quality and flags
``demonstrations/review_{cautious,risky}.csv``
    per style, its drivers' units as ranked, with flags and the curation lines that would pin,
    rewrite or exclude each (:mod:`mad_data.demos.review`)
``prompts/demonstration_{cautious,risky,not-aligned}.txt``, ``prompts/feedback_{…}.txt``
    driver and coach prompts rendered from the templates with those demonstrations
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, cast

from mad_data.core.catalog import Processed
from mad_data.core.config import CONFIG_NAME, load_tables, resolve_in
from mad_data.core.errors import InputError
from mad_data.core.files import config_key_error
from mad_data.core.options.demos import DemosSection, demos_options
from mad_data.core.options.interviews import InterviewOptions
from mad_data.interviews import interview_files, interview_options, read_interviews

if TYPE_CHECKING:
    from mad_data.demos.selection import Selection

# The plan imports this module for OUTPUTS and demonstration_inputs in every build, a no-op one
# included: the modules that score, select and render (the lexicons, their regular expressions)
# load when the stage runs. Their imports below still count for the stage's code digest.

__all__ = ["DemosSection", "OUTPUTS", "READS", "demonstration_inputs", "stage_demonstrations", "write_outputs"]

PROMPT_STYLES = Processed.PROMPT_STYLES
#: bump when the stage's code changes what it writes (2: stated situations, conditions read honestly;
#: 3: candidates ranked instead of filtered, k per style or a stop, review files, coach answers of the
#: style, units' facts with their spans, one decisive act per unit, Chinese read as words)
REVISION = "3"

#: the other stages' outputs it reads (the build orders it after their writer)
READS: tuple[str, ...] = (Processed.DRIVERS_PARQUET,)
#: what it writes
OUTPUTS: tuple[str, ...] = (
    *(Processed.rel_demonstrations(s) for s in Processed.STYLES),
    Processed.UNITS_PARQUET,
    *(Processed.rel_review(s) for s in Processed.STYLES),
    *(Processed.rel_prompt(s, kind) for kind in Processed.PROMPT_KINDS for s in PROMPT_STYLES),
)
_INT_COLUMNS = (
    "line",
    "span_start",
    "span_end",
    "zh_line",
    "zh_span_start",
    "zh_span_end",
    "index",
    "candidate_rank",
)
_FLOAT_COLUMNS = ("action_confidence", "style_score", "risky_cues", "cautious_cues", "quality")


def _config_file(raw: Path) -> Path:
    return raw / CONFIG_NAME


def demonstration_inputs(raw_dir: str | Path, config) -> tuple[str, ...]:
    """The raw inputs the stage reads, relative to the raw folder (for the build plan): every
    interview file, the curation file and any template of one's own."""
    raw = Path(raw_dir)
    options = interview_options(config)
    demos = demos_options(config)
    folder = resolve_in(raw, options.folder, _config_file(raw), "interviews.folder")
    named = {f"demos.{name}": getattr(demos, name) for name in ("curation", "driver_template", "coach_template")}
    extra = [rel for rel in named.values() if rel]
    skip = [resolve_in(raw, rel, _config_file(raw)) for rel in extra]
    for field, rel in named.items():  # named in [demos] and missing: at its line (a FIFO is refused when read)
        if rel and not (raw / rel).exists() and not (raw / rel).is_symlink():
            raise config_key_error(_config_file(raw), field, f"{rel!r} not found")
    files, _ = interview_files(folder, skip, raw) if folder.is_dir() else ([], [])
    found = [str(Path(options.folder) / f.name).replace("\\", "/") for f in files]
    return tuple(sorted(found) + extra)


def stage_options(raw: Path, overrides: tuple = ()) -> tuple[InterviewOptions, DemosSection]:
    """The stage's own tables of ``mad-data.toml``, ``[interviews]`` and ``[demos]``, read in the
    worker through core's loader of tables: the plan has validated the file whole (it composes the
    study's config; this stage sits below it and sees only its tables)."""
    tables = load_tables(raw / CONFIG_NAME, {"interviews": InterviewOptions, "demos": DemosSection}, overrides)
    return cast(InterviewOptions, tables["interviews"]), cast(DemosSection, tables["demos"])


def _labels(work: Path) -> dict[str, str]:
    path = Processed(work).drivers_parquet
    if not path.is_file():
        raise InputError(path, "driver table not found (the drivers stage writes it)")
    import pandas as pd  # loaded when the stage runs: the plan imports this module for its OUTPUTS

    table = pd.read_parquet(path, columns=["driver_id", "label"])
    return {str(d): str(label) for d, label in zip(table["driver_id"], table["label"], strict=True)}


def _template(raw: Path, rel: str | None, field: str) -> str | None:
    if rel is None:
        return None
    resolve_in(raw, rel, _config_file(raw), field)
    path = raw / rel
    if not path.is_file():
        raise InputError(_config_file(raw), f"template {rel!r} not found", field=field)
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None


def units_frame(selection: Selection):
    """The units table (``units.parquet``) of a selection, one row per interview unit read."""
    import pandas as pd

    from mad_data.demos.selection import UNIT_COLUMNS, units_rows

    frame = pd.DataFrame(units_rows(selection), columns=list(UNIT_COLUMNS))
    for column in _INT_COLUMNS:
        frame[column] = frame[column].astype("Int64")
    for column in _FLOAT_COLUMNS:
        frame[column] = frame[column].astype("float64")
    for column in frame.columns:
        if column not in _INT_COLUMNS and column not in _FLOAT_COLUMNS:
            frame[column] = frame[column].astype("string")
    return frame


def write_outputs(
    selection: Selection,
    out_dir: str | Path,
    driver_template: str | None = None,
    coach_template: str | None = None,
    template_names: tuple[str, str] = ("<driver>", "<coach>"),
) -> list[Path]:
    """Write the stage's outputs for a selection into ``out_dir``; return the paths."""
    from mad_data.core.writers import write_parquet
    from mad_data.demos.prompts import render
    from mad_data.demos.review import review_csv, review_rows

    out = Processed(Path(out_dir))
    written = []
    for style in Processed.STYLES:
        path = out.demonstrations(style)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(
            "".join(d.to_jsonl() + "\n" for d in selection.demonstrations[style]), encoding="utf-8", newline="\n"
        )
        written.append(path)
    path = out.units_parquet
    write_parquet(units_frame(selection), path)
    written.append(path)
    for style in Processed.STYLES:
        path = out.review(style)
        rows = review_rows(selection.ranked.get(style, []), selection.demonstrations[style])
        path.write_text(review_csv(rows), encoding="utf-8", newline="")
        written.append(path)
    out.prompts_dir.mkdir(parents=True, exist_ok=True)
    for style in PROMPT_STYLES:
        units = selection.demonstrations.get(style, [])
        for kind, stem, template, name in (
            ("driver", "demonstration", driver_template, template_names[0]),
            ("coach", "feedback", coach_template, template_names[1]),
        ):
            path = out.prompt(style, stem)
            path.write_text(render(kind, style, units, template, name), encoding="utf-8", newline="")
            written.append(path)
    return written


def stage_demonstrations(raw_dir: str, work_dir: str, tmp_dir: str, overrides: tuple = ()) -> list[str]:
    """Build stage: see the module docstring. Returns the warnings."""
    from mad_data.demos.curation import read_curation
    from mad_data.demos.selection import select_demonstrations

    raw, work, tmp = Path(raw_dir), Path(work_dir), Path(tmp_dir)
    options, demos = stage_options(raw, overrides)
    labels = _labels(work)
    resolve_in(raw, options.folder, _config_file(raw), "interviews.folder")
    folder = raw / options.folder  # as the user would open it: errors name this path
    named = {f"demos.{name}": getattr(demos, name) for name in ("curation", "driver_template", "coach_template")}
    extra = [rel for rel in named.values() if rel]
    skip = [resolve_in(raw, rel, _config_file(raw)) for rel in extra]
    for field, rel in named.items():  # named in [demos] and missing: at its line (a FIFO is refused when read)
        if rel and not (raw / rel).exists() and not (raw / rel).is_symlink():
            raise config_key_error(_config_file(raw), field, f"{rel!r} not found")
    units, warnings = read_interviews(folder, options, prefix=options.folder.rstrip("/"), skip=skip, root=raw)
    unknown = sorted({u.driver_id for u in units} - set(labels))
    if unknown:
        warnings.append(f"interviews of driver(s) not in the driver table, never chosen: {', '.join(unknown)}")
    curation = None
    if demos.curation:
        resolve_in(raw, demos.curation, _config_file(raw), "demos.curation")
        curation = read_curation(raw / demos.curation, {u.unit_id for u in units}, source=demos.curation)
    selection = select_demonstrations(units, labels, demos, curation)
    if selection.shortfall and not demos.allow_fewer:  # no prompt file written short
        lines = [line.removeprefix("demonstrations: ") for line in selection.shortfall.values()]
        config_file = _config_file(raw)
        raise InputError(config_file if config_file.is_file() else None, "; and ".join(lines))
    if demos.llm.enabled:  # issue 22.6: a model may render the chosen demonstrations (demos/llm.py)
        from mad_data.demos.llm import llm_selection

        selection = llm_selection(selection, demos, raw)
    write_outputs(
        selection,
        tmp,
        _template(raw, demos.driver_template, "demos.driver_template"),
        _template(raw, demos.coach_template, "demos.coach_template"),
        (demos.driver_template or "<driver>", demos.coach_template or "<coach>"),
    )
    return warnings + selection.warnings
