"""The build's DAG is derived from the stages' declared reads and writes (issue 24, point 1): no
stage lists the order, a bad declaration is refused naming the stages, and a new stage that
reads an existing output runs after its writer without any order list being edited."""

import json
import shutil
from pathlib import Path

import pytest

from conftest import RAW
from mad_data.core.catalog import Processed
from mad_data.engine.runner import Stage, run_build
from mad_data.study_plan.config import load_config
from mad_data.study_plan.dag import PlanError, derive
from mad_data.study_plan.plan import plan, stages

DRIVERS = [f"D{n:02d}" for n in range(1, 25)]


def toy(name, reads=(), writes=(), folders=()):
    return Stage(name=name, function=print, upstream=tuple(reads), outputs=tuple(writes), output_dirs=tuple(folders))


def test_the_samples_graph_is_derived_from_what_each_stage_reads_and_writes():
    dag = derive(stages(RAW, load_config(RAW)))
    assert dag.edges == {
        *((f"ingest/{d}", "drivers") for d in DRIVERS),
        ("drivers", "demonstrations"),
        ("drivers", "report"),
        ("demonstrations", "report"),
    }
    assert [[s.name for s in level] for level in dag.levels] == [
        [f"ingest/{d}" for d in DRIVERS],
        ["drivers"],
        ["demonstrations"],
        ["report"],
    ]
    assert dag.levels == plan(RAW, load_config(RAW))  # the plan the build runs is the derived one


def test_the_order_does_not_come_from_the_order_the_stages_are_listed():
    declared = stages(RAW, load_config(RAW))
    forward = [{s.name for s in level} for level in derive(declared).levels]
    backward = [{s.name for s in level} for level in derive(declared[::-1]).levels]
    assert backward == forward and backward[-1] == {"report"}


def test_a_cycle_is_refused_naming_its_stages():
    with pytest.raises(PlanError) as caught:
        derive([toy("a", reads=["y"], writes=["x"]), toy("b", reads=["x"], writes=["y"]), toy("c", reads=["x"])])
    assert str(caught.value) in (
        "the stages' declared reads and writes make a cycle (each writes what the next reads): a → b → a",
        "the stages' declared reads and writes make a cycle (each writes what the next reads): b → a → b",
    )


def test_a_path_two_stages_write_is_refused_naming_both():
    with pytest.raises(PlanError) as caught:
        derive([toy("cohort", writes=[Processed.COHORT_JSON]), toy("again", writes=["x", Processed.COHORT_JSON])])
    assert str(caught.value) == "cohort.json is written by two stages: cohort and again"
    with pytest.raises(PlanError) as caught:
        derive([toy("report", folders=["report"]), toy("figure", writes=["report/extra.png"])])
    assert str(caught.value) == "report/extra.png is written by two stages: report (all of report/) and figure"


def test_a_read_no_stage_writes_is_refused_naming_the_reader():
    with pytest.raises(PlanError) as caught:
        derive([toy("drivers", writes=[Processed.DRIVERS_CSV]), toy("late", reads=["telemetry/summary.json"])])
    assert str(caught.value) == (
        "stage late reads telemetry/summary.json, which no stage writes "
        "(a raw file is declared among its inputs, not its upstream)"
    )


def test_a_file_inside_a_stages_output_folder_is_read_after_that_stage():
    dag = derive([toy("index", reads=["report/index.md"]), toy("report", folders=["report"])])
    assert dag.edges == {("report", "index")} and dag.order == ["report", "index"]


def stage_summary(raw_dir, work_dir, tmp_dir):
    """A toy stage: the cohort's labels, counted (it reads the drivers stage's cohort.json)."""
    cohort = json.loads(Processed(Path(work_dir)).cohort_json.read_text(encoding="utf-8"))
    target = Path(tmp_dir, "extra", "labels.json")
    target.parent.mkdir(parents=True)
    target.write_text(json.dumps({k: len(v) for k, v in cohort["labels"].items()}, sort_keys=True), encoding="utf-8")


def test_a_new_stage_reading_an_existing_output_runs_after_its_writer(built, tmp_path):
    summary = Stage(
        name="summary", function=stage_summary, upstream=(Processed.COHORT_JSON,), outputs=("extra/labels.json",)
    )

    def with_summary(raw, config):
        return derive([summary, *stages(raw, config)]).levels  # listed first, and no order list edited

    with_summary.finalize = plan.finalize

    with_summary.load_config = plan.load_config  # the plan brings its config's loader
    levels = with_summary(RAW, load_config(RAW))
    order = [s.name for level in levels for s in level]
    assert order.index("summary") > order.index("drivers")
    assert [s.name for s in levels[2]] == ["summary", "demonstrations"]  # beside the other reader of drivers'
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    result = run_build(RAW, out, with_summary, jobs=1)
    assert result.ran == ["summary"]  # the 27 others are current
    cohort = json.loads((out / Processed.COHORT_JSON).read_text(encoding="utf-8"))
    written = json.loads((out / "extra" / "labels.json").read_text(encoding="utf-8"))
    assert written == {label: len(ids) for label, ids in cohort["labels"].items()}
