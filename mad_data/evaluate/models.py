"""The records of ``metrics.json``. ``schemas/`` holds their JSON Schema (``evaluation_metrics``
is the whole file); the definitions of every field are in ``docs/evaluate.md``.

The run and condition records take one field per registered metric
(:data:`mad_data.evaluate.registry.METRICS`: its description, and for the condition its pooling
rule's) and per field of a multi-field entry (``MULTI_METRICS``: distances, collisions and their
rates), made by :func:`records`; ``RunMetrics``, ``ConditionMetrics`` and ``EvaluationMetrics``
are the records of the registry as shipped. Code that builds or reads a ``metrics.json`` asks
:func:`records` for them, so a metric registered at run time is in the records it gets.
"""

from __future__ import annotations

import functools
from typing import Literal, NamedTuple

from pydantic import BaseModel, Field, create_model

from mad_data.evaluate import registry
from mad_data.evaluate.comparison_models import (  # noqa: F401  (re-exported: the records of metrics.json)
    CONDITION,
    TEST_METHOD_PATTERN,
    Comparisons,
    ContrastClaim,
    Contrasts,
    IntervalMethod,
    KruskalWallis,
    Method,
    MixedEffect,
    MixedModel,
    PairwiseTest,
    PlannedContrast,
    Record,
    Separation,
    Status,
    Style,
    StyleCheck,
    Unit,
)

_Record = Record


class MinuteMeans(_Record):
    """One bin of the time base (``minute_s`` wide) of one run."""

    minute: int = Field(ge=0, description="bin index: [minute × minute_s, (minute + 1) × minute_s) of the time base")
    t_start_s: float
    span_s: float = Field(ge=0, description="time of the run inside the bin")
    samples: int = Field(ge=0)
    moving_samples: int = Field(ge=0)
    mean_speed_mps: float | None = Field(description="mean over the bin's moving samples")
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    distance_m: float | None = Field(
        description="distance driven inside the bin (the run's distance source, speed integration for waypoints)"
    )
    collisions: int = Field(ge=0, description="counted collisions whose time falls in the bin")


class ConditionMinute(_Record):
    """One bin across a condition's runs: the mean of the runs' per-minute means."""

    minute: int = Field(ge=0)
    n_runs: int = Field(ge=0, description="runs with moving samples in this bin")
    mean_speed_mps: float | None
    mean_throttle_pct: float | None
    mean_brake_pct: float | None


class GptStats(_Record):
    """What the gpt logs of a run (or a condition) hold."""

    answers: int = Field(ge=0, description="rows read")
    driver_answers: int = Field(ge=0)
    coach_answers: int = Field(ge=0)
    unknown_role: int = Field(ge=0, description="parsed, but neither Action nor Evaluation")
    parsed_json: int = Field(ge=0, description="JSON as written")
    repaired: int = Field(
        ge=0, description="JSON after removing extra lines, code fences, curly quotes, trailing commas"
    )
    parse_failed: int = Field(ge=0, description="not JSON even after repair")
    actions: dict[str, int] = Field(description="driver actions: the seven atomic actions, and other")
    latency_n: int = Field(ge=0)
    latency_mean_s: float | None = Field(description="time_r − time_s, wall clock")
    latency_median_s: float | None
    latency_max_s: float | None
    coach_good: int = Field(ge=0)
    coach_bad: int = Field(ge=0)
    coach_good_bad_ratio: float | None = Field(description="good / bad; none without a bad evaluation")
    coach_good_pct: float | None = Field(description="good / (good + bad) × 100")
    guideline_chars_first: int | None = Field(description="length of the first coach answer's Integrated Guideline")
    guideline_chars_last: int | None
    guideline_growth_chars: int | None = Field(description="last − first")
    guideline_chars: list[int] = Field(description="per coach answer, in log order (runs only)")


class _RunHead(_Record):
    """The run record's fields before its metrics (:func:`records` adds those and the rest)."""

    run_id: str
    condition: str = Field(pattern=CONDITION)
    method: Method
    style: Style
    status: Status
    reasons: list[str] = Field(description="defects found, `<file>:<line>: <message>`; why partial or failed")
    notes: list[str] = Field(description="facts that qualify the figures without being defects")
    source: str = Field(description="the run folder or runs.toml entry, relative to RUNS")
    format: Literal["framework", "generic"] | None
    # choices that produced the figures
    time_base: Literal["sim", "wall"]
    distance_source: Literal["speed", "waypoints", "odometer", "xy"]
    integration: Literal["trapezoid", "hold"]
    collision_rate: Literal["study", "whole_run"]
    collision_dedup: Literal["logger", "none", "window"]
    stationary_speed_mps: float
    fixed_step_s: float | None = Field(description="seconds of simulator time per tick (framework runs)")
    sim_per_wall: float | None = Field(description="simulator seconds per wall-clock second (framework runs)")
    sim_clock: str | None = Field(description="how sim_per_wall was found: final_ticks, last_event, ticks_per_wall_s")
    ticks: int | None = Field(description="simulator ticks of the run (completed segments + the open one)")
    destinations: int | None = Field(description="route segments completed (times lines)")
    # samples and time
    samples: int = Field(ge=0, description="valid samples")
    moving_samples: int = Field(ge=0)
    wall_duration_s: float | None = Field(description="last − first timestamp of the canbus log")
    duration_s: float | None = Field(description="last − first sample on the time base")
    moving_time_s: float | None = Field(description="intervals that start at a moving sample, summed")


class SpreadStat(_Record):
    mean: float | None
    sd: float | None = Field(description="sample sd (n − 1) across runs")
    n: int = Field(ge=0)


class ConditionInterval(_Record):
    """A condition's estimate with an interval whose coverage is measured at 2–30 runs
    (benchmarks/interval_coverage.py); none, with the reason, where no method covers."""

    estimand: Literal["mean of the runs' means", "pooled rate"] = Field(
        description="means: the mean of the scored runs' means (not the pooled mean_*); rate: Σ collisions / "
        "Σ study denominators per km"
    )
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    confidence: float
    interval_method: Literal["welch-t", "quasi-score"] | None = Field(
        description="welch-t: the one-sample t interval, df n − 1; quasi-score: the Poisson score interval "
        "scaled by the Pearson dispersion, F(1, n − 1)"
    )
    df: float | None
    interval_note: str | None = Field(description="why there is no interval")
    n: int = Field(ge=0, description="runs used")


class _ConditionHead(_Record):
    """The condition record's fields before its metrics (:func:`records` adds those and the rest)."""

    condition: str = Field(pattern=CONDITION)
    method: Method
    style: Style
    n_runs: int = Field(ge=0, description="every run found, failed ones included")
    n_scored: int = Field(ge=0, description="ok + partial")
    n_ok: int = Field(ge=0)
    n_partial: int = Field(ge=0)
    n_failed: int = Field(ge=0)
    run_ids: list[str]
    time_base: Literal["sim", "wall"]
    distance_source: Literal["speed", "waypoints", "odometer", "xy"]
    collision_rate: Literal["study", "whole_run"]
    samples: int = Field(ge=0)
    moving_samples: int = Field(ge=0)
    duration_s: float = Field(ge=0, description="sum over scored runs, on the time base (simulator time)")
    wall_duration_s: float = Field(ge=0, description="sum over scored runs of the canbus log's wall-clock span")
    moving_time_s: float = Field(ge=0)


class EvaluationProvenance(_Record):
    version: str = Field(description="mad-data version")
    tool_versions: dict[str, str]
    config: dict = Field(description="the [evaluate] options used")
    config_sha256: str = Field(description="sha256 of the options (JSON, sorted keys)")
    config_file: str | None = Field(description="name of the file the options came from; none: defaults")
    config_file_sha256: str | None
    inputs: dict[str, str] = Field(description="every input read, relative to RUNS → sha256")


class Records(NamedTuple):
    """The records of ``metrics.json`` that hold metrics, for one registry."""

    run: type[BaseModel]
    condition: type[BaseModel]
    evaluation: type[BaseModel]


def records() -> Records:
    """The records for the metrics registered now (one set of classes per registry)."""
    return _records(registry.registered(), registry.registered_multi())


def _condition_field(f: registry.MetricField, pooling: registry.AnyPooling):
    if pooling.total:  # a total is a number for every condition, 0 without values
        return (f.kind, Field(ge=0, description=f.condition_description))
    return (f.kind | None, Field(description=f.condition_description))


@functools.cache
def _records(metrics: tuple[registry.Metric, ...], multi: tuple[registry.MultiMetric, ...]) -> Records:
    # the fields of the multi-field entries (distances, collisions) and then the metrics' sit
    # after the head's fields and before the nested tables, as the hand-written records had
    # them: the JSON's keys and the CSVs' columns keep their order
    fields = [f for entry in multi for f in entry.fields]
    run = create_model(
        "RunMetrics",
        __base__=_RunHead,
        __doc__="One run, scored. Failed runs keep their place here, with every metric none.",
        __module__=__name__,
        **{f.name: (f.kind | None, Field(description=f.description)) for f in fields},
        **{m.name: (float | None, Field(description=m.description)) for m in metrics},
        per_minute=(list[MinuteMeans], ...),
        gpt=(GptStats | None, ...),
    )
    condition = create_model(
        "ConditionMetrics",
        __base__=_ConditionHead,
        __doc__="A condition: its runs pooled, and mean ± sd across runs.",
        __module__=__name__,
        **{f.name: _condition_field(f, f.pooling) for f in fields if f.pooling is not None},
        **{m.name: (float | None, Field(description=m.pooling.description)) for m in metrics},
        across_runs=(dict[str, SpreadStat], Field(description="per-run values: mean, sd, n")),
        intervals=(
            dict[str, ConditionInterval],
            Field(
                description="speed, throttle, brake (means of the runs' means) and collisions_per_km_study "
                "(pooled rate)"
            ),
        ),
        per_minute=(list[ConditionMinute], ...),
        gpt=(GptStats | None, ...),
    )
    evaluation = create_model(
        "EvaluationMetrics",
        __base__=_Record,
        __doc__="``metrics.json``.",
        __module__=__name__,
        format=(Literal[1], 1),
        runs=(list[run], ...),
        conditions=(list[condition], ...),
        missing_conditions=(list[str], Field(description="of the study's eight, those with no run")),
        status_counts=(dict[str, int], ...),
        comparisons=(Comparisons, ...),
        provenance=(EvaluationProvenance, ...),
    )
    return Records(run, condition, evaluation)


RunMetrics, ConditionMetrics, EvaluationMetrics = records()

#: records to publish in ``schemas/`` (mad_data.core.records.PUBLIC_RECORDS)
PUBLIC_RECORDS = {
    "evaluation_metrics": EvaluationMetrics,
    "run_metrics": RunMetrics,
    "condition_metrics": ConditionMetrics,
}
