"""The study's per-run metrics, one entry each: what a run's value is, its unit, how runs pool
into a condition, and what it means.

Everything that names a metric is made from :data:`METRICS`: the run and condition records
(:mod:`mad_data.evaluate.models`, and so ``schemas/``), the scoring of a run
(:mod:`mad_data.evaluate.score`), the pooling of a condition (:mod:`mad_data.evaluate.aggregate`),
``runs.csv`` / ``conditions.csv`` and the report's means table. Adding a metric is one
:class:`Metric` here and the one function it names (``docs/architecture.md``);
``tests/test_metric_registry.py`` runs the same checks over every entry.

The metrics here are those computed from a run's samples alone. Distances, collision counts and
collision rates are not: one pass over the collisions and the distance curves gives several
fields at once (:mod:`mad_data.evaluate.score`), and their pooling divides sums of two fields.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mad_data.evaluate import metrics as m


@dataclass(frozen=True)
class RunSamples:
    """One run's valid samples, as the metric functions see them: speeds m/s, pedals 0–100 %,
    ``moving`` by ``stationary_speed_mps``; ``t`` the time base (None when the run has none)."""

    speed_mps: np.ndarray
    throttle_pct: np.ndarray
    brake_pct: np.ndarray
    moving: np.ndarray
    t: np.ndarray | None
    pedal_pressed_pct: float


@dataclass(frozen=True)
class Pooling:
    """How the scored runs' values of a metric make the condition's value.

    ``label`` heads the report's column (``docs/report.md``: no table says just "throttle");
    ``description`` is the condition record field's description."""

    name: str
    label: str
    description: str
    pool: Callable[[Sequence[Mapping], str], float | None]


def _weighted_by_moving_samples(runs: Sequence[Mapping], column: str) -> float | None:
    # Σ value × moving samples / Σ moving samples: the mean over every moving sample of the runs
    total = weight_sum = 0.0
    for run in runs:
        if run[column] is not None and run["moving_samples"]:
            total += run[column] * run["moving_samples"]
            weight_sum += run["moving_samples"]
    return total / weight_sum if weight_sum else None


def _mean_of_runs(runs: Sequence[Mapping], column: str) -> float | None:
    values = [run[column] for run in runs if run[column] is not None]
    return float(np.mean(values)) if values else None


def _sum_of_runs(runs: Sequence[Mapping], column: str) -> float | None:
    values = [run[column] for run in runs if run[column] is not None]
    return float(sum(values)) if values else None


POOLED_OVER_MOVING_SAMPLES = Pooling(
    "moving-samples",
    "pooled over moving samples",
    "pooled over the moving samples of all runs",
    _weighted_by_moving_samples,
)
MEAN_OF_RUN_MEANS = Pooling(
    "run-means", "mean of run means", "mean of the scored runs' values (each run weighs the same)", _mean_of_runs
)
SUM_OF_RUNS = Pooling("sum", "sum over runs", "sum over the scored runs with a value", _sum_of_runs)
POOLINGS = (POOLED_OVER_MOVING_SAMPLES, MEAN_OF_RUN_MEANS, SUM_OF_RUNS)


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


def registered() -> tuple[Metric, ...]:
    """The metrics as registered now (read at call time, so a test can register one)."""
    return METRICS


def score(samples: RunSamples) -> dict[str, float | None]:
    """Every registered metric of one run."""
    return {metric.name: metric.function(samples) for metric in registered()}


def pool(runs: Sequence[Mapping]) -> dict[str, float | None]:
    """Every registered metric of a condition, from its scored runs' records."""
    return {metric.name: metric.pooling.pool(runs, metric.name) for metric in registered()}


def spread_columns() -> tuple[str, ...]:
    """The metrics whose run values the condition's ``across_runs`` summarises."""
    return tuple(metric.name for metric in registered() if metric.spread)


def shown() -> list[Metric]:
    """The metrics of the report's means table, in its column order."""
    return sorted(
        (metric for metric in registered() if metric.shown),
        key=lambda metric: metric.shown.position if metric.shown else 0,
    )
