"""``build_report``: read the given inputs, build the sections, write the report folder atomically.

The folder is assembled in a sibling ``.<out>.report-<pid>`` and renamed into place only when
every file is written; a failed report leaves the previous one as it was. An existing folder that
is not a report (no ``report.json``) is never replaced.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from mad_data import __version__
from mad_data.core.catalog import Report
from mad_data.core.errors import ConfigError, InputError
from mad_data.core.options.report import Formats, ReportSection  # noqa: F401 (ReportSection re-exported)
from mad_data.core.options.survey import HumanEvalSection
from mad_data.core.writers import write_json
from mad_data.engine.commit import StagedOutput
from mad_data.engine.guard import check_out_folder, write_marker
from mad_data.report.document import (
    Section,
    render_html,
    render_markdown,
    table_latex,
)
from mad_data.report.inputs import Inputs

REPORT_FILE = Report.REPORT_JSON


@dataclass
class ReportResult:
    out_dir: Path
    sections: list[str]
    tables: list[str]
    figures: list[str]
    files: list[str] = field(default_factory=list)
    report: dict = field(default_factory=dict)


def report_options_file(config_path: str | Path | None) -> Path | None:
    """The report's config file, refused when it does not exist; None without one."""
    if config_path is None:
        return None
    path = Path(config_path)
    if not os.path.lexists(path):
        raise ConfigError(path, "no such config file")
    return path


def load_report_options(config_path: str | Path | None) -> tuple[ReportSection, HumanEvalSection]:
    """The ``[report]`` and ``[humaneval]`` tables of a ``mad-data.toml``, validated by core's
    loader of tables (:func:`mad_data.core.config.load_tables`, which also refuses a file that is
    no TOML and a table no ``mad-data.toml`` has); defaults without a file. ``mad-data report
    --config`` reads the file whole, through the study floor."""
    path = report_options_file(config_path)
    if path is None:
        return ReportSection(), HumanEvalSection()
    from mad_data.core.config import load_tables

    tables = load_tables(path, {"report": ReportSection, "humaneval": HumanEvalSection})
    return cast(ReportSection, tables["report"]), cast(HumanEvalSection, tables["humaneval"])


def _tool_versions() -> dict[str, str]:
    from importlib import metadata

    versions = {"mad-data": __version__}
    for package in ("matplotlib", "numpy", "scipy"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "absent"
    return versions


def _check_folder(path: Path | None, role: str) -> Path | None:
    if path is None:
        return None
    path = Path(path)
    if not path.is_dir():
        raise InputError(path, f"--{role}: not a folder")
    return path


@dataclass(frozen=True)
class SectionInputs:
    """What every section builder is handed: the input folders given (None when not given),
    the ledger of files read (:class:`Inputs`), and the rendering options."""

    processed: Path | None
    results: Path | None
    humaneval: Path | None
    inputs: Inputs
    formats: Formats
    figures_dir: Path | None
    dpi: int
    humaneval_options: HumanEvalSection


@dataclass(frozen=True)
class SectionBuilder:
    """One section of the report: ``has_inputs`` says whether the inputs given hold what it
    reports on; ``build`` reads them (recording each file in ``inputs``) and returns the section."""

    name: str
    has_inputs: Callable[[SectionInputs], bool]
    build: Callable[[SectionInputs], Section]


def _given(folder: Path | None) -> Path:
    """The folder a builder needs (its ``has_inputs`` checked it was given)."""
    if folder is None:
        raise ValueError("a report section was built without its input folder")
    return folder


# The builders import their modules when called, so importing this module stays light.
def _cohort(s: SectionInputs) -> Section:
    from mad_data.report.cohort import cohort_section

    return cohort_section(_given(s.processed), s.inputs, s.formats, s.figures_dir, s.dpi)


def _has_demonstrations(s: SectionInputs) -> bool:
    from mad_data.report.demonstrations import has_demonstrations

    return s.processed is not None and has_demonstrations(s.processed)


def _demonstrations(s: SectionInputs) -> Section:
    from mad_data.report.demonstrations import demonstrations_section

    return demonstrations_section(_given(s.processed), s.inputs, s.formats, s.figures_dir, s.dpi)


def _evaluation(s: SectionInputs) -> Section:
    from mad_data.report.evaluation import evaluation_section

    return evaluation_section(_given(s.results), s.inputs, s.formats, s.figures_dir, s.dpi)


def _humaneval(s: SectionInputs) -> Section:
    from mad_data.report.humaneval import humaneval_section

    return humaneval_section(_given(s.humaneval), s.inputs, s.formats, s.figures_dir, s.dpi, s.humaneval_options)


#: The document's sections, in the order they appear; adding a section is one entry here.
SECTIONS: list[SectionBuilder] = [
    SectionBuilder("cohort", lambda s: s.processed is not None, _cohort),
    SectionBuilder("demonstrations", _has_demonstrations, _demonstrations),
    SectionBuilder("evaluation", lambda s: s.results is not None, _evaluation),
    SectionBuilder("humaneval", lambda s: s.humaneval is not None, _humaneval),
]


def assemble(
    processed: Path | None,
    results: Path | None,
    humaneval: Path | None,
    staging: Path,
    options: ReportSection,
    humaneval_options: HumanEvalSection,
) -> tuple[list[Section], dict]:
    """Build every section of :data:`SECTIONS` whose inputs were given, in order, into
    ``staging`` (figures) and return the sections and report.json."""
    inputs = Inputs()
    given = SectionInputs(
        processed,
        results,
        humaneval,
        inputs,
        options.formats(),
        Report(staging).figures_dir if options.figures else None,
        options.dpi,
        humaneval_options,
    )
    sections = [builder.build(given) for builder in SECTIONS if builder.has_inputs(given)]
    report = {
        "format": 1,
        "tool_versions": _tool_versions(),
        "options": {
            "report": options.model_dump(mode="json"),
            **({"humaneval": humaneval_options.model_dump(mode="json")} if humaneval is not None else {}),
        },
        "inputs": dict(sorted(inputs.files.items())),
        "sections": {
            s.key: {
                "title": s.title,
                "numbers": s.numbers,
                "tables": {t.name: t.json() for t in s.tables()},
                "figures": {
                    f.name: {
                        "caption": f.caption,
                        "files": [Report.rel_figure(f.name, "png"), Report.rel_figure(f.name, "pdf")],
                    }
                    for f in s.figures()
                },
            }
            for s in sections
        },
    }
    return sections, report


def write_report(sections: list[Section], report: dict, staging: Path, options: ReportSection) -> list[str]:
    formats = options.formats()
    layout = Report(staging)
    layout.tables_dir.mkdir(parents=True, exist_ok=True)
    for section in sections:
        for table in section.tables():
            layout.table(table.name).write_text(table_latex(table, formats, options.latex_float), encoding="utf-8")
    roles = ", ".join(sorted({name.split("/", 1)[0] for name in report["inputs"]}))
    preamble = [
        f"Generated by mad-data {__version__} from: {roles}. Every number shown here is in "
        f"`{Report.REPORT_JSON}`, unrounded; tables are also in `{Report.TABLES_DIR}/*.tex` (booktabs).",
        f"Numbers: {options.decimals} decimals for measured values, {options.stat_decimals} for statistics; "
        f"p-values with {options.p_decimals} decimals, smaller ones as `< {10.0**-options.p_decimals:.{options.p_decimals}f}`.",
    ]
    layout.index_md.write_text(render_markdown(options.title, preamble, sections, formats), encoding="utf-8")
    images = {}
    for section in sections:
        for figure in section.figures():
            png = layout.figure(figure.name, "png")
            if png.is_file():
                images[figure.name] = base64.b64encode(png.read_bytes()).decode("ascii")
    layout.index_html.write_text(render_html(options.title, preamble, sections, formats, images), encoding="utf-8")
    write_json(report, layout.report_json)
    return sorted(p.relative_to(staging).as_posix() for p in staging.rglob("*") if p.is_file())


def build_report(
    processed: Path | None,
    results: Path | None,
    humaneval: Path | None,
    out: Path,
    options: ReportSection | None = None,
    humaneval_options: HumanEvalSection | None = None,
    *,
    force: bool = False,
    guard: bool = True,
) -> ReportResult:
    """Write the report of the inputs given into ``out`` (replacing it whole, atomically).

    ``out`` is refused (:func:`mad_data.engine.guard.check_out_folder`) when it is, holds or lies
    inside an input, lies inside another command's output (``processed/report`` is the build's),
    or holds files no earlier report wrote (those unless ``force``). ``guard=False`` is for the
    build's own report stage, which writes into its staging tree and lists the files itself."""
    options = options or ReportSection()
    humaneval_options = humaneval_options or HumanEvalSection()
    processed, results, humaneval = (
        _check_folder(processed, "processed"),
        _check_folder(results, "results"),
        _check_folder(humaneval, "humaneval"),
    )
    if processed is None and results is None and humaneval is None:
        raise InputError(None, "nothing to report: give --processed, --results or --humaneval")
    out = Path(out)
    if guard:
        inputs = {"processed folder": processed, "results folder": results, "humaneval folder": humaneval}
        check_out_folder(out, "report", inputs, force)
    with StagedOutput(out, "report", "report", lock="report.lock", backup="report.previous") as commit:
        sections, report = assemble(processed, results, humaneval, commit.staging, options, humaneval_options)
        files = write_report(sections, report, commit.staging, options)
        if guard:
            write_marker(commit.staging, "report")  # last: it lists every file of the report
    return ReportResult(
        out,
        [s.key for s in sections],
        [t.name for s in sections for t in s.tables()],
        [f.name for s in sections for f in s.figures()],
        files,
        report,
    )
