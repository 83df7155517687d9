"""The study's per-run metrics, one entry each: what a run's value is, its unit, how runs pool
into a condition, and what it means.

Everything that names a metric is made from :data:`METRICS` and :data:`MULTI_METRICS`: the run and condition records
(:mod:`mad_data.evaluate.models`, and so ``schemas/``), the scoring of a run
(:mod:`mad_data.evaluate.score`), the pooling of a condition (:mod:`mad_data.evaluate.aggregate`),
``runs.csv`` / ``conditions.csv`` and the report's means and collisions tables. Adding a metric
is one entry here and the one function it names (``docs/architecture.md``);
``tests/test_metric_registry.py`` runs the same checks over every entry.

Two kinds of entry. A :class:`Metric` is one value of a run's samples (:class:`RunSamples`). A
:class:`MultiMetric` is several named fields (:class:`MetricField`, each with its unit and
description) from one pass over the run as read (:class:`RunPass`): the distances, collision
counts and collision rates (the entry of :data:`MULTI_METRICS`, its function in
:mod:`mad_data.evaluate.distances`), whose rates pool as a ratio of sums
(:class:`~mad_data.evaluate.pooling.RatioOfSums`: Σ collisions / Σ km, not the mean of the
runs' rates).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from mad_data.evaluate import metrics as m
from mad_data.evaluate.distances import collisions_and_distances
from mad_data.evaluate.pooling import (  # noqa: F401  (re-exported: an entry's pooling is one of these)
    MEAN_OF_RUN_MEANS,
    POOLED_OVER_MOVING_SAMPLES,
    POOLINGS,
    SUM_OF_RUNS,
    TOTAL_OF_RUNS,
    AnyPooling,
    DenominatorOf,
    Pooling,
    RatioOfSums,
)
from mad_data.evaluate.runpass import RunPass, RunSamples  # noqa: F401  (re-exported: what a function sees)


@dataclass(frozen=True)
class Shown:
    """The metric's columns in the report's means table: its pooled value (headed
    ``<channel>, <pooling label>``), the sd of its run values when it has ``spread``, and
    ``kmh`` a km/h copy (speed: the paper's unit). ``position`` orders the table (the paper's
    order: throttle, brake, speed)."""

    channel: str
    position: int
    kmh: bool = False


@dataclass(frozen=True)
class Metric:
    """One per-run metric: ``name`` is its field in the run and condition records (and its
    column in ``runs.csv`` / ``conditions.csv``); ``function`` its value on one run's samples
    (None when the run has nothing to average); ``spread``: the condition's ``across_runs``
    holds the mean and sd of its run values; ``shown``: its columns in the report (None: not
    reported)."""

    name: str
    function: Callable[[RunSamples], float | None]
    unit: str
    pooling: Pooling
    description: str
    spread: bool = False
    shown: Shown | None = None


@dataclass(frozen=True)
class Reported:
    """A column of a field in a report table: ``key`` and ``header`` name it, the cell is the
    condition's value / ``divisor`` (``1000``: metres as km, a rate per km per metre)."""

    table: str
    key: str
    header: str
    unit: str | None = None
    kind: Literal["int", "float"] = "float"
    decimals: int | None = None
    divisor: float = 1.0

    def cell(self, value):
        if value is None or self.divisor == 1.0:
            return value
        return value / self.divisor


@dataclass(frozen=True)
class MetricField:
    """One field of a :class:`MultiMetric`: ``name`` is its field in the run record (and, with a
    ``pooling``, in the condition record; None: the run's only), ``kind`` its type (``float``
    or ``int``); ``pooled_description`` the condition field's description when it says more
    than the pooling's; ``spread``: its place in the condition's ``across_runs`` after the
    per-sample metrics' (None: not there); ``reported``: its columns in the report's tables."""

    name: str
    unit: str
    description: str
    pooling: AnyPooling | None = None
    kind: type = float
    pooled_description: str | None = None
    spread: int | None = None
    reported: tuple[Reported, ...] = ()

    @property
    def condition_description(self) -> str:
        return self.pooled_description or (self.pooling.description if self.pooling else "")


@dataclass(frozen=True)
class MultiMetric:
    """Several fields of one run from one pass: ``function`` returns a value (or None) for each
    of ``fields``, under its name; ``fields`` are in the records' order."""

    name: str
    function: Callable[[RunPass], Mapping[str, float | int | None]]
    fields: tuple[MetricField, ...]


def mean_speed(s: RunSamples) -> float | None:
    return m.mean_or_none(s.speed_mps[s.moving])


def mean_throttle(s: RunSamples) -> float | None:
    return m.mean_or_none(s.throttle_pct[s.moving])


def mean_brake(s: RunSamples) -> float | None:
    return m.mean_or_none(s.brake_pct[s.moving])


def throttle_on_share(s: RunSamples) -> float | None:
    return m.share_pct(s.throttle_pct[s.moving], s.pedal_pressed_pct)


def brake_on_share(s: RunSamples) -> float | None:
    return m.share_pct(s.brake_pct[s.moving], s.pedal_pressed_pct)


#: the registry, in the records' field order (which is the JSON's and the CSVs' column order)
METRICS: tuple[Metric, ...] = (
    Metric(
        "mean_speed_mps",
        mean_speed,
        "m/s",
        POOLED_OVER_MOVING_SAMPLES,
        "mean speed over the run's moving samples",
        spread=True,
        shown=Shown("speed", 3, kmh=True),
    ),
    Metric(
        "mean_throttle_pct",
        mean_throttle,
        "%",
        POOLED_OVER_MOVING_SAMPLES,
        "mean throttle over the run's moving samples",
        spread=True,
        shown=Shown("throttle", 1),
    ),
    Metric(
        "mean_brake_pct",
        mean_brake,
        "%",
        POOLED_OVER_MOVING_SAMPLES,
        "mean brake over the run's moving samples",
        spread=True,
        shown=Shown("brake", 2),
    ),
    Metric(
        "throttle_on_share_pct",
        throttle_on_share,
        "%",
        POOLED_OVER_MOVING_SAMPLES,
        "moving samples with throttle above pedal_pressed_pct, %",
    ),
    Metric(
        "brake_on_share_pct",
        brake_on_share,
        "%",
        POOLED_OVER_MOVING_SAMPLES,
        "moving samples with brake above pedal_pressed_pct, %",
    ),
)


#: how the collision rates pool: Σ collisions / Σ the distances they are counted over, per km
STUDY_RATE_POOLING = RatioOfSums(
    "collisions",
    "study_rate_denominator_m",
    "pooled: Σ collisions / Σ study denominators of the runs with a study rate, × 1000",
    scale=1000.0,
)
_COLLISIONS = "evaluation_collisions"  # the report's collisions table
STUDY_RATE = MetricField(
    "collisions_per_km_study",
    "1/km",
    "collisions_per_m_study × 1000",
    STUDY_RATE_POOLING,
    spread=1,
    reported=(
        Reported(_COLLISIONS, "collisions_per_km_study", "study rate", "1/km", decimals=3),
        Reported(_COLLISIONS, "collisions_per_m_study", "study rate, paper's unit", "1/m", decimals=6, divisor=1000.0),
    ),
)


def _by_source(source: str, description: str) -> RatioOfSums:
    # a run without collision counts its whole distance by that source (rate_when_no_collisions = "zero")
    return RatioOfSums(
        "collisions", f"distance_to_last_collision_{source}_m", description, f"distance_{source}_m", 1000.0
    )


#: the multi-field entries, in the records' field order (after the head's, before the metrics')
MULTI_METRICS: tuple[MultiMetric, ...] = (
    MultiMetric(
        "collisions_and_distances",
        collisions_and_distances,
        (
            MetricField(
                "distance_m",
                "m",
                "whole run, by distance_source",
                TOTAL_OF_RUNS,
                pooled_description="sum over runs with a distance, by distance_source",
                spread=3,
                reported=(Reported(_COLLISIONS, "distance_km", "distance", "km", divisor=1000.0),),
            ),
            MetricField(
                "distance_speed_m",
                "m",
                "speed integrated over the time base (integration)",
                TOTAL_OF_RUNS,
                pooled_description="sum of the speed-based distances",
            ),
            MetricField(
                "distance_waypoints_m",
                "m",
                "waypoints × waypoint_spacing_m (framework runs)",
                SUM_OF_RUNS,
                pooled_description="sum of the waypoint-based distances (framework runs)",
            ),
            MetricField("distance_odometer_m", "m", "odometer_m, last − first sample (runs with an odometer)"),
            MetricField("distance_xy_m", "m", "path length of x_m, y_m (runs with positions)"),
            MetricField("distance_to_last_collision_m", "m", "by distance_source"),
            MetricField("distance_to_last_collision_speed_m", "m", "speed integrated up to the last collision"),
            MetricField(
                "distance_to_last_collision_waypoints_m",
                "m",
                "waypoints × waypoint_spacing_m up to the last collision (framework runs)",
            ),
            MetricField("collisions_logged", "collisions", "collision lines or events read", kind=int),
            MetricField(
                "collisions",
                "collisions",
                "after collision_dedup",
                TOTAL_OF_RUNS,
                kind=int,
                reported=(Reported(_COLLISIONS, "collisions", "collisions", kind="int"),),
            ),
            MetricField("collisions_per_m_study", "1/m", "collisions / distance up to the last collision"),
            STUDY_RATE,
            MetricField(
                "study_rate_denominator_m",
                "m",
                "what the study rate divides by: distance to the last collision (whole run without one)",
                DenominatorOf(STUDY_RATE_POOLING, STUDY_RATE.name, "Σ study denominators"),
                reported=(
                    Reported(_COLLISIONS, "study_rate_denominator_km", "to last collision", "km", divisor=1000.0),
                ),
            ),
            MetricField(
                "collisions_per_km_study_by_speed",
                "1/km",
                "the study rate with the speed-based distance, whatever distance_source is",
                _by_source("speed", "pooled study rate, speed-based distances"),
            ),
            MetricField(
                "collisions_per_km_study_by_waypoints",
                "1/km",
                "the study rate with the waypoint-based distance (framework runs)",
                _by_source("waypoints", "pooled study rate, waypoint-based distances"),
            ),
            MetricField("collisions_per_m_whole_run", "1/m", "collisions / the whole run's distance"),
            MetricField(
                "collisions_per_km_whole_run",
                "1/km",
                "collisions_per_m_whole_run × 1000",
                RatioOfSums("collisions", "distance_m", "pooled: Σ collisions / Σ whole-run distances", scale=1000.0),
                spread=2,
                reported=(Reported(_COLLISIONS, "collisions_per_km_whole_run", "whole-run rate", "1/km", decimals=3),),
            ),
        ),
    ),
)


def registered() -> tuple[Metric, ...]:
    """The metrics as registered now (read at call time, so a test can register one)."""
    return METRICS


def registered_multi() -> tuple[MultiMetric, ...]:
    """The multi-field entries as registered now (read at call time, as :func:`registered`)."""
    return MULTI_METRICS


def fields() -> tuple[MetricField, ...]:
    """Every field of the multi-field entries, in the records' order."""
    return tuple(f for metric in registered_multi() for f in metric.fields)


def pooled_fields() -> tuple[MetricField, ...]:
    """The fields of the multi-field entries that the condition record has."""
    return tuple(f for f in fields() if f.pooling is not None)


def score(samples: RunSamples) -> dict[str, float | None]:
    """Every registered metric of one run."""
    return {metric.name: metric.function(samples) for metric in registered()}


def score_pass(run: RunPass) -> dict[str, float | int | None]:
    """Every multi-field entry's fields of one run, each entry's function run once."""
    out: dict[str, float | int | None] = {}
    for metric in registered_multi():
        values = metric.function(run)
        names = [f.name for f in metric.fields]
        if sorted(values) != sorted(names):  # a function and its entry disagree: the registry's bug
            raise ValueError(f"{metric.name} gave {sorted(values)}, its entry declares {sorted(names)}")
        out.update(values)
    return out


def pool(runs: Sequence[Mapping]) -> dict[str, float | int | None]:
    """Every registered metric and pooled field of a condition, from its scored runs' records."""
    out: dict[str, float | int | None] = {}
    for f in fields():
        if f.pooling is None:
            continue
        value = f.pooling.pool(runs, f.name)
        out[f.name] = value if value is None else f.kind(value)
    out.update({metric.name: metric.pooling.pool(runs, metric.name) for metric in registered()})
    return out


def spread_columns() -> tuple[str, ...]:
    """The fields whose run values the condition's ``across_runs`` summarises: the metrics with
    ``spread``, then the multi-field entries' fields by their ``spread`` place."""
    ranked = sorted((f for f in fields() if f.spread is not None), key=lambda f: f.spread or 0)
    return (*(metric.name for metric in registered() if metric.spread), *(f.name for f in ranked))


def reported(table: str) -> list[tuple[MetricField, Reported]]:
    """The columns of the report table ``table`` that fields of the registry make, in field order."""
    return [(f, column) for f in fields() for column in f.reported if column.table == table]


def shown() -> list[Metric]:
    """The metrics of the report's means table, in its column order."""
    return sorted(
        (metric for metric in registered() if metric.shown),
        key=lambda metric: metric.shown.position if metric.shown else 0,
    )
