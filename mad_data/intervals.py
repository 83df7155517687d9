"""Confidence intervals whose coverage is measured at the run counts studies have (2–30 runs a
condition): ``benchmarks/interval_coverage.py`` simulates each method and
``tests/test_intervals.py`` guards it.

- :func:`welch_interval`: a linear contrast Σ wᵢ·meanᵢ of independent groups' means with the
  Welch–Satterthwaite degrees of freedom and a t quantile. One group with weight 1 is the
  one-sample t interval; weights (−1, 1) are Welch's interval for a difference of two means.

A percentile bootstrap over 2–5 runs cannot do this: resampling 3 values sees at most 3 distinct
values and underestimates the spread (80.7 % coverage at 3 vs 3 for a nominal 95 %).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import stats as scipy_stats

WELCH = "welch-t"


class WelchInterval(NamedTuple):
    """A contrast's estimate, its interval and the Welch–Satterthwaite degrees of freedom."""

    estimate: float
    low: float
    high: float
    df: float


class WelchContrast(NamedTuple):
    estimate: float
    se: float
    df: float


def welch_contrast(groups: Sequence[Sequence[float]], weights: Sequence[float]) -> WelchContrast | None:
    """Σ wᵢ·meanᵢ, its standard error √Σ wᵢ² sᵢ²/nᵢ and the Satterthwaite df
    (Σ wᵢ² sᵢ²/nᵢ)² / Σ (wᵢ² sᵢ²/nᵢ)² / (nᵢ − 1).

    None when a group with a non-zero weight has fewer than 2 values (no variance to estimate)
    or when every weighted group is constant (standard error 0: no t interval exists). Groups
    with weight 0 are ignored."""
    if len(groups) != len(weights):
        raise ValueError(f"{len(groups)} groups but {len(weights)} weights")
    estimate, terms, dfs = 0.0, [], []
    for values, weight in zip(groups, weights):
        if weight == 0:
            continue
        x = np.asarray(values, dtype=float)
        if x.size < 2:
            return None
        estimate += weight * float(x.mean())
        terms.append(weight * weight * float(x.var(ddof=1)) / x.size)
        dfs.append(x.size - 1)
    if not terms:
        raise ValueError("every weight is 0")
    variance = sum(terms)
    if variance <= 0:
        return None
    df = variance * variance / sum(term * term / d for term, d in zip(terms, dfs))
    return WelchContrast(estimate, float(np.sqrt(variance)), float(df))


def welch_interval(
    groups: Sequence[Sequence[float]], weights: Sequence[float], confidence: float
) -> WelchInterval | None:
    """The ``confidence`` t interval of Σ wᵢ·meanᵢ with Welch–Satterthwaite df; None as
    :func:`welch_contrast`. ``welch_interval([x], [1], c)`` equals ``scipy.stats.t.interval``
    of x's mean; ``welch_interval([y, x], [-1, 1], c)`` equals
    ``ttest_ind(x, y, equal_var=False).confidence_interval(c)``."""
    contrast = welch_contrast(groups, weights)
    if contrast is None:
        return None
    half = float(scipy_stats.t.ppf(0.5 + confidence / 2.0, contrast.df)) * contrast.se
    return WelchInterval(contrast.estimate, contrast.estimate - half, contrast.estimate + half, contrast.df)
