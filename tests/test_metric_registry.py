"""One battery over every registered metric (mad_data.evaluate.registry.METRICS), as
scikit-learn's test_common.py runs one over every estimator, and the recipe of
docs/architecture.md followed: a metric registered at run time is in the run record, the
condition record, the CSVs, the schema and the report's means table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_evaluate_support import generic_run, hand_run

from mad_data.evaluate import metrics as m
from mad_data.evaluate import registry
from mad_data.evaluate.registry import METRICS, POOLINGS, Metric, RunSamples, Shown

REPO = Path(__file__).resolve().parents[1]
BY_NAME = pytest.mark.parametrize("metric", METRICS, ids=[metric.name for metric in METRICS])
#: the pooling rules on RUNS, by hand: Σ v·w / Σ w over runs with a value and moving samples
#: (1·2 + 3·6) / 8; the mean of the values present (1 + 3 + 5) / 3; their sum
RUNS = [
    {"moving_samples": 2, "value": 1.0},
    {"moving_samples": 6, "value": 3.0},
    {"moving_samples": 0, "value": 5.0},
    {"moving_samples": 4, "value": None},
]
HAND_POOLED = {"moving-samples": 2.5, "run-means": 3.0, "sum": 9.0}


def samples(speed, throttle=None, brake=None, pedal_pressed_pct=0.0, stationary=0.0) -> RunSamples:
    speed = np.asarray(speed, dtype=np.float64)
    throttle = np.full(speed.size, 30.0) if throttle is None else np.asarray(throttle, dtype=np.float64)
    brake = np.full(speed.size, 20.0) if brake is None else np.asarray(brake, dtype=np.float64)
    t = np.arange(speed.size, dtype=np.float64) * 0.5
    return RunSamples(speed, throttle, brake, m.moving(speed, stationary), t, pedal_pressed_pct)


def finite_or_none(value) -> bool:
    return value is None or (isinstance(value, float) and math.isfinite(value))


@BY_NAME
def test_a_constant_run_gives_its_one_sample_value(metric: Metric):
    many, one = metric.function(samples([10.0] * 7)), metric.function(samples([10.0]))
    assert isinstance(many, float) and math.isfinite(many)
    assert many == pytest.approx(one, abs=1e-12)


@BY_NAME
def test_an_empty_run_has_none(metric: Metric):
    assert metric.function(samples([])) is None


@BY_NAME
def test_a_run_without_moving_samples_has_none(metric: Metric):
    assert metric.function(samples([0.0, 0.0, 0.0])) is None


@BY_NAME
def test_nan_never_comes_out(metric: Metric):
    nan = math.nan
    assert metric.function(samples([nan, nan], [nan, nan], [nan, nan])) is None
    mixed = metric.function(samples([nan, 5.0, 7.0, 9.0], [10.0, nan, 30.0, 50.0], [nan, 0.0, nan, 20.0]))
    assert finite_or_none(mixed) and mixed is not None


@BY_NAME
def test_a_run_of_one_moving_sample(metric: Metric):
    value = metric.function(samples([4.0], [25.0], [5.0]))
    assert isinstance(value, float) and math.isfinite(value)


@BY_NAME
def test_unit_description_and_a_known_pooling_rule(metric: Metric):
    assert metric.unit.strip() and metric.description.strip() and metric.pooling in POOLINGS
    assert metric.pooling.label.strip() and metric.pooling.description.strip()
    assert metric.name.isidentifier() and [x.name for x in METRICS].count(metric.name) == 1


@BY_NAME
def test_pooling_equals_the_hand_computation(metric: Metric):
    runs = [{"moving_samples": r["moving_samples"], metric.name: r["value"]} for r in RUNS]
    assert metric.pooling.pool(runs, metric.name) == pytest.approx(HAND_POOLED[metric.pooling.name], abs=1e-12)
    assert metric.pooling.pool([{"moving_samples": 3, metric.name: None}], metric.name) is None


@BY_NAME
def test_the_record_fields_are_in_the_committed_schemas(metric: Metric):
    run = json.loads((REPO / "schemas" / "run_metrics.schema.json").read_text(encoding="utf-8"))
    condition = json.loads((REPO / "schemas" / "condition_metrics.schema.json").read_text(encoding="utf-8"))
    assert run["properties"][metric.name]["description"] == metric.description
    assert condition["properties"][metric.name]["description"] == metric.pooling.description
    assert metric.name in run["required"] and metric.name in condition["required"]
    assert run["properties"][metric.name]["anyOf"] == [{"type": "number"}, {"type": "null"}]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A framework run and a generic one of DC (tests/test_evaluate_support.py)."""
    root = tmp_path_factory.mktemp("registry")
    hand_run(root)
    generic_run(root)
    return root


def _evaluate(root):
    from mad_data.evaluate import evaluate

    return evaluate(root, jobs=1)  # in this process: a metric registered by the test is seen


def _means_table(metrics, monkeypatch):
    from mad_data.report import evaluation as ev
    from mad_data.report.document import Formats, Table

    monkeypatch.setattr(ev, "read_metrics", lambda results, inputs: metrics)
    section = ev.evaluation_section(Path("."), None, Formats(), None, 100)
    return next(b for b in section.blocks if isinstance(b, Table) and b.name == "evaluation_means")


def _run_samples(steps, run_id: str) -> RunSamples:
    rows = steps[steps["run_id"] == run_id]

    def column(name):
        return rows[name].to_numpy(dtype=np.float64)

    return RunSamples(
        column("speed_mps"), column("throttle_pct"), column("brake_pct"), rows["moving"].to_numpy(), column("t_s"), 0.0
    )


def _check_evaluation(metric: Metric, evaluation, monkeypatch):
    """The metric's value in the run records is its function on the run's samples, in the
    condition record its pooling of those, and it has its columns in the CSVs and the report."""
    from mad_data.evaluate.api import condition_table, run_table

    steps = evaluation.steps
    runs = evaluation.metrics.runs
    for run in runs:
        assert getattr(run, metric.name) == metric.function(_run_samples(steps, run.run_id))
    (condition,) = evaluation.metrics.conditions
    dumped = [r.model_dump() for r in runs if r.status != "failed"]
    assert getattr(condition, metric.name) == metric.pooling.pool(dumped, metric.name)
    assert metric.name in run_table(evaluation.metrics).columns
    assert metric.name in condition_table(evaluation.metrics).columns
    table = _means_table(evaluation.metrics, monkeypatch)
    keys = [c.name for c in table.columns]
    if metric.shown is None:
        assert metric.name not in keys  # in runs.csv / conditions.csv, not in the report
        return table
    index = keys.index(metric.name)
    header = table.columns[index].header()
    assert header == f"{metric.shown.channel}, {metric.pooling.label} ({metric.unit})"
    assert table.rows[0][index] == getattr(condition, metric.name)
    if metric.spread:
        spread = condition.across_runs[metric.name]
        assert keys[index + 1] == f"{metric.shown.channel}_sd" and table.rows[0][index + 1] == spread.sd
    return table


@BY_NAME
def test_scored_pooled_and_shown_from_the_registry(metric: Metric, two_runs, monkeypatch):
    _check_evaluation(metric, _evaluate(two_runs), monkeypatch)


def test_the_report_keeps_the_papers_column_order():
    assert [x.shown.channel for x in registry.shown()] == ["throttle", "brake", "speed"]
    assert [x.name for x in METRICS if x.spread] == ["mean_speed_mps", "mean_throttle_pct", "mean_brake_pct"]


def peak_speed(s: RunSamples) -> float | None:
    """The toy metric of the recipe: the fastest moving sample."""
    speeds = s.speed_mps[s.moving]
    speeds = speeds[~np.isnan(speeds)]
    return float(speeds.max()) if speeds.size else None


TOY = Metric(
    "peak_speed_mps",
    peak_speed,
    "m/s",
    registry.MEAN_OF_RUN_MEANS,
    "the fastest moving sample of the run",
    spread=True,
    shown=Shown("peak speed", 4),
)


def test_the_recipe_one_entry_and_one_function(two_runs, monkeypatch):
    """docs/architecture.md, "A metric": one Metric in METRICS and its function; nothing else."""
    from mad_data.evaluate.models import RunMetrics, records

    monkeypatch.setattr(registry, "METRICS", (*METRICS, TOY))
    recs = records()
    assert recs.run is not RunMetrics and "peak_speed_mps" not in RunMetrics.model_fields
    fields = list(recs.run.model_fields)
    assert fields.index("peak_speed_mps") == fields.index("brake_on_share_pct") + 1  # before the nested tables
    schema = recs.run.model_json_schema()["properties"]["peak_speed_mps"]
    assert schema["description"] == "the fastest moving sample of the run"
    assert recs.condition.model_json_schema()["properties"]["peak_speed_mps"]["description"] == (
        "mean of the scored runs' values (each run weighs the same)"
    )

    evaluation = _evaluate(two_runs)
    by_id = {r.run_id: r for r in evaluation.metrics.runs}
    # the hand run's moving speeds 10, 20, 5 and 15 m/s (HAND_CANBUS, km/h); the generic run's 10 and 10
    assert by_id["DC/hand"].peak_speed_mps == 20.0 and by_id["DC/generic"].peak_speed_mps == 10.0
    (condition,) = evaluation.metrics.conditions
    assert condition.peak_speed_mps == 15.0  # (20 + 10) / 2: each run weighs the same
    assert condition.across_runs["peak_speed_mps"].n == 2
    table = _check_evaluation(TOY, evaluation, monkeypatch)
    headers = [c.header() for c in table.columns]
    assert headers[-2:] == ["peak speed, mean of run means (m/s)", "sd of run means (m/s)"]
    assert headers[:3] == ["condition", "moving samples", "throttle, pooled over moving samples (%)"]


def test_without_the_toy_the_records_are_the_shipped_ones():
    from mad_data.evaluate.models import ConditionMetrics, EvaluationMetrics, RunMetrics, records

    assert tuple(records()) == (RunMetrics, ConditionMetrics, EvaluationMetrics)
    assert "peak_speed_mps" not in RunMetrics.model_fields


def test_the_recipe_in_docs_names_the_registry_and_every_field_of_an_entry():
    import dataclasses

    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    recipe = text.split("- **A metric**", 1)[1].split("\n- **", 1)[0]
    assert "`evaluate/registry.py`" in recipe and "one entry and one function" in recipe
    assert all(field.name in recipe for field in dataclasses.fields(Metric))
    assert "`evaluate/metrics.py`" not in recipe  # the old recipe named 3 files and not the caller


def test_the_compared_means_are_registered_metrics_with_a_per_minute_column():
    from mad_data.evaluate.score import MINUTE_COLUMNS
    from mad_data.evaluate.units import MEAN_METRICS

    names = {metric.name for metric in METRICS}
    assert set(MEAN_METRICS.values()) <= names and set(MEAN_METRICS.values()) <= set(MINUTE_COLUMNS)
    assert list(MEAN_METRICS) == ["speed", "throttle", "brake"]  # the style check's order of its *_dev_pct
