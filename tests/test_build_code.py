"""A stage's fingerprint includes its code and the packaged data it reads: an edit to the toolkit
within one version reruns the stages it changes (and those whose inputs then change), and no other."""

from __future__ import annotations

import hashlib
import json
import shutil
import types
from functools import cache
from pathlib import Path

import pytest

from conftest import RAW
from mad_data.engine import code
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import DRIVERS_CODE, INGEST_CODE, plan

LEXICON = code.ROOT / "demos" / "lexicon.toml"
#: a cue weight changed: the confidence of every unit whose action is a plain "stop" changes
CUE = """'(?<!bus )(?<!can )(?<!could )(?<!able to )\\bstop(?:s|ped|ping)?\\b(?! line| sign| \\w+ing\\b)', 1.0, 2]"""


def relative(files) -> set[str]:
    return {p.relative_to(code.ROOT).as_posix() for p in files}


def test_the_closure_follows_imports_inside_functions_and_the_packages_on_the_way():
    ingest = relative(code.code_files(INGEST_CODE, "mad_data.study_plan.plan"))
    # can/ingest.py imports its readers inside functions; every package's __init__ runs
    assert {"can/readers/blf.py", "can/readers/__init__.py", "can/__init__.py", "__init__.py"} <= ingest
    assert "study_plan/plan.py" in ingest  # the stage function's own module
    assert not any(
        p.startswith(("demos/", "report/")) and not p.endswith(("__init__.py", "options.py")) for p in ingest
    )


def test_packaged_data_counts_for_the_stage_whose_modules_name_it():
    demos = relative(code.code_files(("mad_data.demos.stage",)))
    assert {"demos/lexicon.toml", "demos/templates/driver.txt", "demos/templates/coach.txt"} <= demos
    drivers = relative(code.code_files(DRIVERS_CODE, "mad_data.study_plan.plan"))
    # the roster's [study] table, not every stage's options: the composed config is the study
    # floor's, and the stages below it import the tables they read
    assert "core/options/study.py" in drivers and "core/options/demos.py" not in drivers
    assert not any(p.endswith((".toml", ".txt")) for p in drivers)  # ... but not the demos' data


def test_every_packaged_data_file_is_named_by_a_module_of_its_package():
    """Else an edit to it would change what a stage writes without rerunning the stage."""
    unnamed = []
    for init in sorted(code.ROOT.rglob("__init__.py")):
        folder = init.parent
        sources = [p.read_text(encoding="utf-8") for p in folder.glob("*.py")]
        for name, path in code.package_data(folder):
            if path.name == "py.typed":  # a marker for type checkers, read by no stage
                continue
            if not any(code._named(name, text) for text in sources):
                unnamed.append(path.relative_to(code.ROOT).as_posix())
    assert unnamed == []


@pytest.fixture()
def clean_code_cache():
    code.clear_cache()
    yield
    code.clear_cache()


def test_an_edit_to_the_lexicon_reruns_the_demonstrations_and_what_reads_them(
    tmp_path, built, monkeypatch, clean_code_cache
):
    from mad_data.demos import lexicon as lexicon_module

    out = tmp_path / "processed"
    shutil.copytree(built, out)
    untouched = run_build(RAW, out, plan, jobs=1)
    assert untouched.ran == [] and len(untouched.skipped) == 27
    before = json.loads((out / "manifest.json").read_text(encoding="utf-8"))["stages"]

    text = LEXICON.read_text(encoding="utf-8")
    assert text.count(CUE) == 1
    edited = tmp_path / "package"
    edited.mkdir()
    (edited / "lexicon.toml").write_text(text.replace(CUE, CUE.replace(", 1.0, 2]", ", 0.9, 2]")), encoding="utf-8")
    # the fingerprint reads the edited bytes at the lexicon's path; the stage reads the edited lexicon
    real = code.file_sha256

    @cache
    def seen(path: Path) -> str:
        return hashlib.sha256((edited / "lexicon.toml").read_bytes()).hexdigest() if path == LEXICON else real(path)

    monkeypatch.setattr(code, "file_sha256", seen)
    code.clear_cache()  # the digests of the first build are cached
    monkeypatch.setattr(lexicon_module, "resources", types.SimpleNamespace(files=lambda package: Path(edited)))
    lexicon_module.lexicon.cache_clear()
    try:
        result = run_build(RAW, out, plan, jobs=1)
    finally:
        lexicon_module.lexicon.cache_clear()
    assert result.ran == ["demonstrations", "report"]  # the report reads the demonstrations' units
    assert sorted(result.skipped) == ["drivers"] + [f"ingest/D{n:02d}" for n in range(1, 25)]
    after = json.loads((out / "manifest.json").read_text(encoding="utf-8"))["stages"]
    assert after["demonstrations"]["fingerprint"] != before["demonstrations"]["fingerprint"]
    assert (
        after["demonstrations"]["outputs"]["demonstrations/units.parquet"]
        != (before["demonstrations"]["outputs"]["demonstrations/units.parquet"])
    )
    assert {name: after[name] for name in after if name.startswith("ingest/") or name == "drivers"} == {
        name: before[name] for name in before if name.startswith("ingest/") or name == "drivers"
    }
