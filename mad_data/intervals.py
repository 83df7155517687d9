"""Confidence intervals whose coverage is measured at the run counts studies have (2–30 runs a
condition): ``benchmarks/interval_coverage.py`` simulates each method and
``tests/test_intervals.py`` guards it.

- :func:`welch_interval`: a linear contrast Σ wᵢ·meanᵢ of independent groups' means with the
  Welch–Satterthwaite degrees of freedom and a t quantile. One group with weight 1 is the
  one-sample t interval; weights (−1, 1) are Welch's interval for a difference of two means.
- :func:`mean_interval_record`: the evaluation's rule — Welch, except for a difference where the
  smaller condition has 2 runs (:func:`two_run_df`, ``welch-t (2-run df)``).
- :mod:`mad_data.rate_intervals`: collision rates (Σ collisions / Σ distance) and their
  differences, with the rule per run count chosen from the measured coverage.

Every method has an array form (``*_arrays``: a leading axis of replicates) that the benchmark
simulates with, so the measured code is the code the evaluation runs.

A percentile bootstrap over 2–5 runs cannot do this: resampling 3 values sees at most 3 distinct
values and underestimates the spread (80.7 % coverage at 3 vs 3 for a nominal 95 %).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy import stats as scipy_stats

WELCH = "welch-t"
#: a difference of two conditions' means where the smaller has 2 runs: the df rule of :func:`two_run_df`
WELCH_2RUN = "welch-t (2-run df)"
#: measured in benchmarks/interval_coverage.py (normal run means, sd ratios 1/4–4): at 2 vs 2 the
#: Satterthwaite df over-covers (97.7 % at equal sds), moving it 40 % towards Welch's 1947 df gives
#: 93.8–96.6 %; at 2 vs 3 Satterthwaite covers 91.8–96.8 %, and weighting the 2-run condition's df
#: by 0.3 and raising the other's by 1.5 gives 94.3–96.4 % (Hsu's df = 1: 99.5–99.9 %)
TOWARDS_1947, TWO_RUN_WEIGHT, OTHER_RAISE = 0.4, 0.3, 1.5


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
    for values, weight in zip(groups, weights, strict=True):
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
    df = variance * variance / sum(term * term / d for term, d in zip(terms, dfs, strict=True))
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


def uses_two_run_df(dfs: Sequence[int]) -> bool:
    """The rule of :func:`two_run_df` applies: two conditions, the smaller with 2 runs (df 1)."""
    return len(dfs) == 2 and min(dfs) == 1


def two_run_df(terms: Sequence, dfs: Sequence[int]):
    """The degrees of freedom of a two-condition difference with variance terms vᵢ = sᵢ²/nᵢ and
    dfs fᵢ = nᵢ − 1 (floats or arrays). Satterthwaite (ΣV)² / Σ vᵢ²/fᵢ, except where the smaller
    condition has 2 runs (:func:`uses_two_run_df`): at 2 vs 2 the Satterthwaite df moved
    :data:`TOWARDS_1947` of the way to Welch's (1947) (ΣV)² / Σ vᵢ²/(fᵢ + 2) − 2, and at 2 vs m
    Satterthwaite with the 2-run condition's df × :data:`TWO_RUN_WEIGHT` and the other's
    + :data:`OTHER_RAISE`. Why: the measured coverage (constants above)."""
    variance = sum(terms)
    satterthwaite = variance * variance / sum(t * t / f for t, f in zip(terms, dfs, strict=True))
    if not uses_two_run_df(dfs):
        return satterthwaite
    if dfs[0] == dfs[1]:
        welch_1947 = variance * variance / sum(t * t / (f + 2) for t, f in zip(terms, dfs, strict=True)) - 2
        return satterthwaite + TOWARDS_1947 * (welch_1947 - satterthwaite)
    small = min(dfs)
    g = [f * TWO_RUN_WEIGHT if f == small else f + OTHER_RAISE for f in dfs]
    return variance * variance / sum(t * t / gi for t, gi in zip(terms, g, strict=True))


def welch_arrays(
    groups: Sequence[np.ndarray], weights: Sequence[float], confidence: float, two_run: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`welch_interval` over replicates: each group an array (replicates, nᵢ) with nᵢ ≥ 2;
    estimate, low, high and df per replicate (NaN where the standard error is 0). ``two_run``:
    the df of :func:`two_run_df` (the evaluation's rule) instead of Satterthwaite's."""
    estimate = sum(w * g.mean(axis=1) for g, w in zip(groups, weights, strict=True))
    terms = [w * w * g.var(axis=1, ddof=1) / g.shape[1] for g, w in zip(groups, weights, strict=True) if w != 0]
    dfs = [g.shape[1] - 1 for g, w in zip(groups, weights, strict=True) if w != 0]
    variance = sum(terms)
    with np.errstate(divide="ignore", invalid="ignore"):
        if two_run:
            df = two_run_df(terms, dfs)
        else:
            df = variance * variance / sum(t * t / d for t, d in zip(terms, dfs, strict=True))
        half = scipy_stats.t.ppf(0.5 + confidence / 2.0, df) * np.sqrt(variance)
    half = np.where(variance > 0, half, np.nan)
    return estimate, estimate - half, estimate + half, df


def mean_interval_record(groups: Sequence[Sequence[float]], weights: Sequence[float], confidence: float) -> dict:
    """:func:`welch_interval` as the record fields of the evaluation (``ci_low``, ``ci_high``,
    ``df``, ``interval_method``, ``interval_note``), the note saying why there is no interval."""
    out = {"ci_low": None, "ci_high": None, "df": None, "interval_method": None, "interval_note": None}
    sizes = [len(g) for g, w in zip(groups, weights, strict=True) if w != 0]
    if min(sizes) < 2:
        out["interval_note"] = (
            f"{min(sizes)} run{'s' if min(sizes) != 1 else ''} in a condition: no variance to estimate"
        )
        return out
    interval = welch_interval(groups, weights, confidence)
    if interval is None:
        out["interval_note"] = "every run has the same value: no t interval (standard error 0)"
        return out
    dfs = [s - 1 for s in sizes]
    if not uses_two_run_df(dfs):
        out.update(ci_low=interval.low, ci_high=interval.high, df=interval.df, interval_method=WELCH)
        return out
    # the smaller condition has 2 runs: Satterthwaite's df does not cover within 2 points there
    used = [(np.asarray(g, dtype=float), w) for g, w in zip(groups, weights, strict=True) if w != 0]
    terms = [w * w * float(x.var(ddof=1)) / x.size for x, w in used]
    df = float(two_run_df(terms, dfs))
    half = float(scipy_stats.t.ppf(0.5 + confidence / 2.0, df)) * float(np.sqrt(sum(terms)))
    out.update(ci_low=interval.estimate - half, ci_high=interval.estimate + half, df=df, interval_method=WELCH_2RUN)
    return out
