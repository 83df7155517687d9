"""How the scored runs' values of a registered field make the condition's value
(:mod:`mad_data.evaluate.registry`): the rules of one field (pooled over moving samples, mean of
run means, sum, total) and the ratio of sums of two fields (a collision rate: Σ collisions /
Σ km, not the mean of the runs' rates) with the Σ denominators it divides by."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pooling:
    """How the scored runs' values of a metric make the condition's value.

    ``label`` heads the report's column (``docs/report.md``: no table says just "throttle");
    ``description`` is the condition record field's description."""

    name: str
    label: str
    description: str
    rule: Callable[[Sequence[Mapping], str], float | None]
    #: always a number (a condition without values pools to 0): the condition field is not nullable
    total: bool = False

    def pool(self, runs: Sequence[Mapping], column: str) -> float | None:
        return self.rule(runs, column)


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


def _total_of_runs(runs: Sequence[Mapping], column: str) -> float:
    return float(sum(run[column] or 0.0 for run in runs))


SUM_OF_RUNS = Pooling("sum", "sum over runs", "sum over the scored runs with a value", _sum_of_runs)
TOTAL_OF_RUNS = Pooling(
    "total", "total over runs", "sum over the scored runs, a run without a value counting 0", _total_of_runs, True
)
POOLINGS = (POOLED_OVER_MOVING_SAMPLES, MEAN_OF_RUN_MEANS, SUM_OF_RUNS, TOTAL_OF_RUNS)


@dataclass(frozen=True)
class RatioOfSums:
    """A rate of a condition as Σ ``numerator`` / Σ denominators over the runs that have the
    rate (their own value of the field is not None) and a denominator, × ``scale``; None
    without such a run or when the denominators sum to 0 or less. A run's denominator is its
    ``denominator`` field, or its ``fallback`` field when its numerator is 0 (a run without
    collision has no distance to its last one)."""

    numerator: str
    denominator: str
    description: str
    fallback: str | None = None
    scale: float = 1.0
    name = "ratio-of-sums"
    total = False

    @property
    def label(self) -> str:
        return f"Σ {self.numerator} / Σ {self.denominator}"

    def denominator_of(self, run: Mapping) -> float | None:
        if self.fallback is not None and not run[self.numerator]:
            return run[self.fallback]
        return run[self.denominator]

    def sums(self, runs: Sequence[Mapping], column: str) -> tuple[float, float] | None:
        """(Σ numerator, Σ denominator) over the runs with a value of ``column``; None as above."""
        n = d = 0.0
        have = False
        for run in runs:
            denominator = self.denominator_of(run)
            if run[column] is None or denominator is None:
                continue
            have = True
            n += run[self.numerator]
            d += denominator
        return (n, d) if have and d > 0 else None

    def pool(self, runs: Sequence[Mapping], column: str) -> float | None:
        sums = self.sums(runs, column)
        return None if sums is None else sums[0] / sums[1] * self.scale  # ×1000 after the division, as per_km


@dataclass(frozen=True)
class DenominatorOf:
    """The Σ denominators a :class:`RatioOfSums` divides by when it pools the field ``rate``."""

    ratio: RatioOfSums
    rate: str
    description: str
    name = "denominator"
    total = False

    @property
    def label(self) -> str:
        return f"Σ {self.ratio.denominator}"

    def pool(self, runs: Sequence[Mapping], column: str) -> float | None:
        sums = self.ratio.sums(runs, self.rate)
        return None if sums is None else sums[1]


AnyPooling = Pooling | RatioOfSums | DenominatorOf
