"""The catalog (mad_data/core/catalog.py) names every path of processed/, results/ and report/:
the committed processed/ is laid out as it says, the driver table's columns are spelled once,
and no module of the package spells one of those paths itself (the test reads the source)."""

from __future__ import annotations

import ast
import csv
from pathlib import Path

import pytest

from conftest import REPO
from mad_data.core import catalog
from mad_data.core.catalog import Processed, Report, Results
from mad_data.core.records import MDSI_COLUMNS, DriverRow

PACKAGE = REPO / "mad_data"
PROCESSED = REPO / "processed"


def _names(layout: type) -> tuple[set[str], set[str]]:
    """The folder names (``*_DIR``) and file names of a layout class, relative, as spelled."""
    folders, files = set(), set()
    for attr, value in vars(layout).items():
        if not attr.isupper() or not isinstance(value, str) or attr.endswith("_GLOB"):
            continue
        (folders if attr.endswith("_DIR") else files).add(value)
    return folders, files


FOLDERS: set[str] = set()
FILES: set[str] = {catalog.OUTPUT_MARKER}
for _layout in (Processed, Results, Report):
    _folders, _files = _names(_layout)
    FOLDERS |= _folders
    FILES |= {Path(f).name for f in _files}

#: literals that name a path of another folder, not of an output the catalog owns
ALLOWED = {
    ("mad_data/core/options/study.py", "drivers.csv"): "the study's roster in the raw folder ([study] drivers)",
    ("mad_data/can/tools.py", "drivers.csv"): "mad-data init writes the raw folder's roster",
    ("mad_data/cli_docs.py", "README.md"): "the repository's README",
    ("mad_data/sample/study.py", "README.md"): "the sample raw folder's README",
    ("mad_data/sample/study.py", "drivers.csv"): "the sample raw folder's roster",
    ("mad_data/sample/humaneval.py", "README.md"): "the sample questionnaire folder's README",
    ("mad_data/sample/runs.py", "README.md"): "the sample runs folder's README",
    ("mad_data/study_plan/plan.py", "ingest/"): "the ingest stages' names (manifest keys, not paths)",
}


def path_literals(source: str) -> list[tuple[int, str]]:
    """(line, literal) of every string in ``source`` that spells an output path: a catalog file
    name, a string starting with a catalog folder and ``/`` (f-strings' text included) or ending
    with ``/<file name>``, and a catalog folder or file name joined with ``/`` onto a path.
    Docstrings are prose and not read."""
    tree = ast.parse(source)
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            right = node.right
            if isinstance(right, ast.Constant) and right.value in FOLDERS | FILES:
                found.append((node.lineno, right.value))
        if not isinstance(node, ast.Constant) or not isinstance(node.value, str) or id(node) in docstrings:
            continue
        text = node.value
        if (
            text in FILES
            or any(text.startswith(f"{folder}/") for folder in FOLDERS)
            or any(text.endswith(f"/{name}") for name in FILES)
        ):
            found.append((node.lineno, text))
    return sorted(set(found))


def test_no_module_spells_an_output_path_outside_the_catalog():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(REPO).as_posix()
        if rel == "mad_data/core/catalog.py":
            continue
        for line, literal in path_literals(path.read_text(encoding="utf-8")):
            if (rel, literal) not in ALLOWED:
                offenders.append(f"{rel}:{line}: {literal!r}")
    assert offenders == []


def test_the_grep_finds_each_kind_of_path_literal():
    source = '''
"""The module's docstring names drivers.csv and demonstrations/risky.jsonl: prose."""
a = root / "drivers.csv"
b = root / "demonstrations" / name
c = f"prompts/{kind}_{style}.txt"
d = "units.parquet" in files
e = root / "comparisons"
f = f"{root}/metrics.json"
g = "a sentence that names drivers.csv is not a path"
h = layout.drivers_csv
'''
    assert path_literals(source) == [
        (3, "drivers.csv"),
        (4, "demonstrations"),
        (5, "prompts/"),
        (6, "units.parquet"),
        (7, "comparisons"),
        (8, "/metrics.json"),
    ]


def test_the_grep_knows_the_outputs_named_in_the_issue():
    assert {"drivers.csv", "units.parquet", "cohort.json", "manifest.json", "SHA256SUMS", "metrics.json"} <= FILES
    assert {"demonstrations", "comparisons", "prompts", "telemetry", "ingest", "steps"} <= FOLDERS


def test_the_catalog_paths():
    root = Path("/data/processed")
    p = catalog.processed(root)
    assert p.drivers_csv == root / "drivers.csv"
    assert p.demonstrations_dir == root / "demonstrations"
    assert p.demonstrations("risky") == root / "demonstrations" / "risky.jsonl"
    assert p.prompt("not-aligned", "feedback") == root / "prompts" / "feedback_not-aligned.txt"
    assert p.telemetry("D07") == root / "telemetry" / "driver=D07" / "part-0.parquet"
    assert p.report.figure("cohort_scatter", "pdf") == root / "report" / "figures" / "cohort_scatter.pdf"
    assert Processed.rel_ingest_report("D07") == "ingest/D07.json"
    r = catalog.results("/data/results")
    assert r.comparison("contrast_claims") == Path("/data/results/comparisons/contrast_claims.csv")
    assert Results.rel_step_part("MR", "run%201") == "steps/condition=MR/run=run%201/part-0.parquet"
    assert catalog.matches("telemetry/driver=D01/part-0.parquet", Processed.TELEMETRY_GLOB)
    assert not catalog.matches("telemetry/notes.parquet", Processed.TELEMETRY_GLOB)
    assert catalog.members(["ingest/D02.json", "cohort.json", "ingest/D01.json"], Processed.INGEST_GLOB) == [
        "ingest/D02.json",
        "ingest/D01.json",
    ]


def test_the_driver_columns_are_the_driver_record_fields():
    """One order (the catalog), one type per column (DriverRow): the same set of names."""
    columns = catalog.driver_columns(MDSI_COLUMNS)
    assert len(columns) == len(set(columns))
    assert set(columns) == set(DriverRow.model_fields)
    assert set(catalog.DRIVER_REQUIRED) <= set(columns)
    assert columns[:3] == ["driver_id", "group", "samples"] and columns[-1] == "source"


@pytest.mark.skipif(not (PROCESSED / "drivers.csv").is_file(), reason="no committed processed/ folder")
def test_the_committed_build_is_laid_out_as_the_catalog_says():
    p = catalog.processed(PROCESSED)
    for path in (p.drivers_csv, p.drivers_parquet, p.cohort_json, p.units_parquet, p.demonstrations_parquet):
        assert path.is_file(), path
    for path in (p.card, p.croissant, p.sha256sums, p.manifest, p.report.index_md, p.report.report_json):
        assert path.is_file(), path
    for style in Processed.STYLES:
        assert p.demonstrations(style).is_file() and p.review(style).is_file()
    for style in Processed.PROMPT_STYLES:
        for kind in Processed.PROMPT_KINDS:
            assert p.prompt(style, kind).is_file()
    listed = [line.split(None, 1)[1] for line in p.sha256sums.read_text(encoding="utf-8").splitlines()]
    telemetry = catalog.members(listed, Processed.TELEMETRY_GLOB)
    assert len(telemetry) == 24 and Processed.rel_telemetry("D01") in telemetry
    with open(p.drivers_csv, encoding="utf-8", newline="") as handle:
        header = next(csv.reader(handle))
    factors = [factor for factor, column in MDSI_COLUMNS.items() if column in header]
    assert header == catalog.driver_columns(factors)
