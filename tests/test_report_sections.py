"""The report's sections are a list (``report.build.SECTIONS``): adding one is one entry.

This follows docs/architecture.md's "A report section" recipe with a toy section."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from conftest import PROCESSED
from mad_data.report import ReportSection, build_report
from mad_data.report import build as report_build
from mad_data.report.build import SECTIONS, SectionBuilder, SectionInputs
from mad_data.report.document import Column, Paragraph, Section, Table


@pytest.fixture()
def processed(tmp_path) -> Path:
    folder = tmp_path / "processed"
    folder.mkdir()
    for name in ("drivers.csv", "cohort.json"):
        shutil.copy(PROCESSED / name, folder / name)
    return folder


def _toy(given: SectionInputs) -> Section:
    """A section that counts the drivers of drivers.csv (recording the file it read)."""
    assert given.processed is not None
    path = given.processed / "drivers.csv"
    given.inputs.note("processed", given.processed, path)
    drivers = len(path.read_text(encoding="utf-8").splitlines()) - 1
    section = Section("toy", "Toy: a section added by one entry")
    section.add(Paragraph(f"The toy section counted {drivers} drivers."))
    section.add(
        Table("toy_count", "Drivers counted by the toy section.", [Column("drivers", "drivers", "int")], [[drivers]])
    )
    section.numbers["drivers"] = drivers
    return section


def test_the_sections_in_document_order():
    assert [builder.name for builder in SECTIONS] == ["cohort", "demonstrations", "evaluation", "humaneval"]


def test_a_section_is_one_entry(processed, tmp_path, monkeypatch):
    toy = SectionBuilder("toy", lambda given: given.processed is not None, _toy)
    monkeypatch.setattr(report_build, "SECTIONS", [*SECTIONS, toy])
    result = build_report(processed, None, None, tmp_path / "report", ReportSection(figures=False))
    assert result.sections == ["cohort", "toy"]
    assert "toy_count" in result.tables
    index = (tmp_path / "report" / "index.md").read_text(encoding="utf-8")
    assert "## Toy: a section added by one entry" in index
    assert "The toy section counted 24 drivers." in index
    assert index.index("## Toy:") > index.index("## Cohort")
    report = json.loads((tmp_path / "report" / "report.json").read_text(encoding="utf-8"))
    assert report["sections"]["toy"]["numbers"] == {"drivers": 24}
    assert "processed/drivers.csv" in report["inputs"]
    assert (tmp_path / "report" / "tables" / "toy_count.tex").is_file()


def test_a_section_without_its_inputs_is_left_out(processed, tmp_path, monkeypatch):
    toy = SectionBuilder("toy", lambda given: given.results is not None, _toy)
    monkeypatch.setattr(report_build, "SECTIONS", [toy, *SECTIONS])
    result = build_report(processed, None, None, tmp_path / "report", ReportSection(figures=False))
    assert result.sections == ["cohort"]
    assert "Toy" not in (tmp_path / "report" / "index.md").read_text(encoding="utf-8")
