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
from mad_data.evaluate.registry import (
    METRICS,
    POOLINGS,
    DenominatorOf,
    Metric,
    MetricField,
    MultiMetric,
    RatioOfSums,
    RunPass,
    RunSamples,
    Shown,
)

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
    assert "`evaluate/registry.py`" in recipe and "MULTI_METRICS" in recipe and "RatioOfSums(" in recipe
    for kind in (MultiMetric, MetricField, RatioOfSums):  # the second kind's entry, field by field
        assert all(field.name in recipe for field in dataclasses.fields(kind)), kind
    assert "test_the_recipe_for_a_multi_field_entry" in recipe
    assert "`evaluate/metrics.py`" not in recipe  # the old recipe named 3 files and not the caller


def test_the_compared_means_are_registered_metrics_with_a_per_minute_column():
    from mad_data.evaluate.score import MINUTE_COLUMNS
    from mad_data.evaluate.units import MEAN_METRICS

    names = {metric.name for metric in METRICS}
    assert set(MEAN_METRICS.values()) <= names and set(MEAN_METRICS.values()) <= set(MINUTE_COLUMNS)
    assert list(MEAN_METRICS) == ["speed", "throttle", "brake"]  # the style check's order of its *_dev_pct


# --- the multi-field entries (distances, collisions, their rates): the same checks per field ---

FIELDS = registry.fields()
BY_FIELD = pytest.mark.parametrize("field", FIELDS, ids=[f.name for f in FIELDS])
NAMES = {*(f.name for f in FIELDS), *(metric.name for metric in METRICS)}


def _toy_runs(field: MetricField) -> tuple[list[dict], float | None]:
    """Three runs for ``field``'s pooling and the value pooled by hand: a ratio of sums is
    Σ numerators / Σ denominators over the runs with a rate (2 + 1) / (400 + 100) m, the third
    run (no rate) left out; a total counts a missing value 0; a sum skips it."""
    pooling = field.pooling
    if isinstance(pooling, RatioOfSums | DenominatorOf):
        ratio = pooling if isinstance(pooling, RatioOfSums) else pooling.ratio
        rate = field.name if isinstance(pooling, RatioOfSums) else pooling.rate
        rows = [(2, 400.0, 1.0), (1, 100.0, 1.0), (5, 50.0, None)]
        runs = [
            {field.name: 0.0, ratio.numerator: n, ratio.denominator: d, ratio.fallback: 1e9, rate: r}
            for n, d, r in rows
        ]
        if isinstance(pooling, DenominatorOf):
            return runs, 500.0
        return runs, 3 / 500.0 * ratio.scale
    runs = [{field.name: 4.0}, {field.name: None}, {field.name: 6.0}]
    return runs, 10.0


@BY_FIELD
def test_a_field_has_a_unit_a_description_and_a_unique_name(field: MetricField):
    assert field.unit.strip() and field.description.strip() and field.kind in (int, float)
    assert field.name.isidentifier() and [f.name for f in FIELDS].count(field.name) == 1
    assert field.name not in {metric.name for metric in METRICS}
    if field.pooling is not None:
        assert field.condition_description.strip() and field.pooling.label.strip()
        assert field.pooling in POOLINGS or isinstance(field.pooling, RatioOfSums | DenominatorOf)
    if isinstance(field.pooling, RatioOfSums):  # a ratio divides two fields of the run record
        assert {field.pooling.numerator, field.pooling.denominator} <= NAMES
        assert field.pooling.fallback is None or field.pooling.fallback in NAMES


@BY_FIELD
def test_a_field_pools_as_declared(field: MetricField):
    if field.pooling is None:
        pytest.skip("the run record's only")
    runs, by_hand = _toy_runs(field)
    assert field.pooling.pool(runs, field.name) == by_hand
    empty = [{**run, field.name: None} for run in runs[:1]]
    assert field.pooling.pool(empty, field.name) == (0.0 if field.pooling.total else None)


def test_a_ratio_of_sums_is_not_the_mean_of_the_rates():
    """Two runs, 2 collisions in 400 m (5 /km) and 1 in 100 m (10 /km): 3 / 0.5 km = 6 /km, not
    7.5; a run without collision counts its whole distance (the fallback), 1 / (0.1 + 0.3) km."""
    study = registry.STUDY_RATE_POOLING
    runs = [
        {"collisions": 2, "study_rate_denominator_m": 400.0, "collisions_per_km_study": 5.0},
        {"collisions": 1, "study_rate_denominator_m": 100.0, "collisions_per_km_study": 10.0},
    ]
    assert study.pool(runs, "collisions_per_km_study") == 6.0
    by_speed = next(f.pooling for f in FIELDS if f.name == "collisions_per_km_study_by_speed")
    runs = [
        {"collisions": 1, "distance_to_last_collision_speed_m": 100.0, "distance_speed_m": 250.0, "r": 10.0},
        {"collisions": 0, "distance_to_last_collision_speed_m": None, "distance_speed_m": 300.0, "r": 0.0},
    ]
    assert by_speed.pool(runs, "r") == 1 / 400.0 * 1000.0 == 2.5
    assert by_speed.pool([{**runs[0], "r": None}], "r") is None


@BY_FIELD
def test_a_field_is_in_the_records_and_the_committed_schemas(field: MetricField):
    from mad_data.evaluate.models import ConditionMetrics, RunMetrics

    run = json.loads((REPO / "schemas" / "run_metrics.schema.json").read_text(encoding="utf-8"))
    condition = json.loads((REPO / "schemas" / "condition_metrics.schema.json").read_text(encoding="utf-8"))
    kind = {int: "integer", float: "number"}[field.kind]
    assert run["properties"][field.name]["description"] == field.description
    assert run["properties"][field.name]["anyOf"] == [{"type": kind}, {"type": "null"}]
    assert field.name in run["required"] and field.name in RunMetrics.model_fields
    if field.pooling is None:
        assert field.name not in condition["properties"] and field.name not in ConditionMetrics.model_fields
        return
    pooled = condition["properties"][field.name]
    assert pooled["description"] == field.condition_description and field.name in condition["required"]
    if field.pooling.total:
        assert (pooled["type"], pooled["minimum"]) == (kind, 0)
    else:
        assert pooled["anyOf"] == [{"type": kind}, {"type": "null"}]


def test_the_fields_keep_the_records_order():
    from mad_data.evaluate.models import ConditionMetrics, RunMetrics

    run, condition = list(RunMetrics.model_fields), list(ConditionMetrics.model_fields)
    names = [f.name for f in FIELDS]
    start = run.index("moving_time_s") + 1
    assert run[start : start + len(names)] == names and run[start + len(names)] == METRICS[0].name
    pooled = [f.name for f in registry.pooled_fields()]
    start = condition.index("moving_time_s") + 1
    assert condition[start : start + len(pooled)] == pooled
    assert registry.spread_columns()[3:] == ("collisions_per_km_study", "collisions_per_km_whole_run", "distance_m")


def _check_fields(fields, evaluation, monkeypatch):
    """Each field's run values are its entry's function's, its condition value its pooling of the
    scored runs, its columns in runs.csv / conditions.csv and the report's table."""
    from mad_data.evaluate.api import condition_table, run_table

    (condition,) = evaluation.metrics.conditions
    dumped = [r.model_dump() for r in evaluation.metrics.runs if r.status != "failed"]
    runs, conditions = run_table(evaluation.metrics).columns, condition_table(evaluation.metrics).columns
    tables = {}
    for field in fields:
        assert field.name in runs and all(field.name in r for r in dumped)
        if field.pooling is None:
            assert field.name not in conditions
            continue
        assert field.name in conditions
        expected = field.pooling.pool(dumped, field.name)
        assert getattr(condition, field.name) == (expected if expected is None else field.kind(expected))
        for column in field.reported:
            if column.table not in tables:
                tables[column.table] = _report_table(evaluation.metrics, column.table, monkeypatch)
            table = tables[column.table]
            index = [c.name for c in table.columns].index(column.key)
            assert table.columns[index].header() == (
                f"{column.header} ({column.unit})" if column.unit else column.header
            )
            assert table.rows[0][index] == column.cell(getattr(condition, field.name))
    return tables


def _report_table(metrics, name: str, monkeypatch):
    from mad_data.report import evaluation as ev
    from mad_data.report.document import Formats, Table

    monkeypatch.setattr(ev, "read_metrics", lambda results, inputs: metrics)
    section = ev.evaluation_section(Path("."), None, Formats(), None, 100)
    return next(b for b in section.blocks if isinstance(b, Table) and b.name == name)


def test_every_field_scored_pooled_and_reported_from_the_registry(two_runs, monkeypatch):
    evaluation = _evaluate(two_runs)
    tables = _check_fields(FIELDS, evaluation, monkeypatch)
    # the collisions table: the hand run's 2 counted collisions (logger dedup) and the generic run's 1
    (condition,) = evaluation.metrics.conditions
    assert condition.collisions == 3 and [c.name for c in tables["evaluation_collisions"].columns][2:] == [
        "distance_km",
        "collisions",
        "collisions_per_km_study",
        "collisions_per_m_study",
        "study_rate_denominator_km",
        "collisions_per_km_whole_run",
    ]


def hard_brakes(run: RunPass) -> dict:
    """The toy multi-field entry of the recipe: moving samples braking at 15 % or more, the
    moving samples looked at, and their share."""
    brake = run.samples.brake_pct[run.samples.moving]
    hits, looked = int((brake >= 15.0).sum()), int(brake.size)
    return {
        "hard_brakes": hits,
        "hard_brake_window": looked,
        "hard_brake_pct": 100.0 * hits / looked if looked else None,
    }


TOY_MULTI = MultiMetric(
    "hard_brakes",
    hard_brakes,
    (
        MetricField("hard_brakes", "samples", "moving samples with brake ≥ 15 %", registry.TOTAL_OF_RUNS, int),
        MetricField("hard_brake_window", "samples", "moving samples looked at", registry.TOTAL_OF_RUNS, int),
        MetricField(
            "hard_brake_pct",
            "%",
            "hard_brakes / hard_brake_window × 100",
            RatioOfSums(
                "hard_brakes", "hard_brake_window", "pooled: Σ hard brakes / Σ samples looked at, %", scale=100.0
            ),
            reported=(registry.Reported("evaluation_collisions", "hard_brake_pct", "hard brakes", "%", decimals=1),),
        ),
    ),
)


def test_the_recipe_for_a_multi_field_entry(two_runs, monkeypatch):
    """docs/architecture.md, "A metric", second kind: one MultiMetric in MULTI_METRICS and its
    function; nothing else edited."""
    from mad_data.evaluate.models import RunMetrics, records

    monkeypatch.setattr(registry, "MULTI_METRICS", (*registry.MULTI_METRICS, TOY_MULTI))
    recs = records()
    fields = list(recs.run.model_fields)
    assert "hard_brake_pct" not in RunMetrics.model_fields
    assert fields.index("hard_brakes") == fields.index("collisions_per_km_whole_run") + 1
    assert (
        recs.run.model_json_schema()["properties"]["hard_brakes"]["description"] == "moving samples with brake ≥ 15 %"
    )
    pooled = recs.condition.model_json_schema()["properties"]["hard_brake_pct"]
    assert pooled["description"] == "pooled: Σ hard brakes / Σ samples looked at, %"
    assert recs.condition.model_json_schema()["properties"]["hard_brakes"]["type"] == "integer"

    evaluation = _evaluate(two_runs)
    by_id = {r.run_id: r for r in evaluation.metrics.runs}
    # the hand run's moving brakes 0, 10, 0, 40 %: 1 of 4; the generic run's 0, 20 %: 1 of 2
    assert (by_id["DC/hand"].hard_brakes, by_id["DC/hand"].hard_brake_window, by_id["DC/hand"].hard_brake_pct) == (
        1,
        4,
        25.0,
    )
    assert by_id["DC/generic"].hard_brake_pct == 50.0
    (condition,) = evaluation.metrics.conditions
    assert (condition.hard_brakes, condition.hard_brake_window) == (2, 6)
    assert condition.hard_brake_pct == 2 / 6 * 100.0  # the ratio of the sums, not (25 + 50) / 2
    tables = _check_fields(TOY_MULTI.fields, evaluation, monkeypatch)
    assert tables["evaluation_collisions"].columns[-1].header() == "hard brakes (%)"
    assert evaluation.metrics.model_dump()["conditions"][0]["hard_brake_pct"] == 2 / 6 * 100.0
