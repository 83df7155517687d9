"""The shared statistics: multiple-comparison adjustment, effect sizes, repeated-measures
correlation, bootstrap resampling and outlier tests.

One home for what the labelling rule (:mod:`mad_data.labels`), the agents' comparisons
(:mod:`mad_data.evaluate.compare`) and the human evaluation (:mod:`mad_data.survey.humaneval`)
compute, so that the three report the same figure for the same data.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as scipy_stats

from mad_data.permutation import (
    DEFAULT_SEED,
    PERMUTATION_MAX_N,
    PERMUTATIONS,
    kruskal_permutation,
    rank_sum_permutation,
)

# -- multiple comparisons ----------------------------------------------------------------------


def holm(p_values: list[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p-values; None stays None and does not count in m."""
    present = sorted((p, i) for i, p in enumerate(p_values) if p is not None)
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for rank, (p, i) in enumerate(present):
        running = max(running, min(1.0, (len(present) - rank) * p))
        adjusted[i] = running
    return adjusted


# -- effect sizes ------------------------------------------------------------------------------


def kendalls_w(chi2: float, n: int, k: int) -> float:
    """Kendall's coefficient of concordance from Friedman's statistic: W = χ² / (n (k − 1))."""
    return chi2 / (n * (k - 1))


def rank_biserial(differences: np.ndarray) -> float | None:
    """Matched-pairs rank-biserial correlation (Kerby 2014): (W+ − W−) / (W+ + W−) over the
    non-zero differences, ranked by absolute value (average ranks for ties)."""
    d = differences[differences != 0]
    if d.size == 0:
        return None
    ranks = scipy_stats.rankdata(np.abs(d))
    plus, minus = ranks[d > 0].sum(), ranks[d < 0].sum()
    return float((plus - minus) / (plus + minus))


def cliffs_delta(u: float, n_a: int, n_b: int) -> float:
    """From Mann–Whitney's U of sample a (pairs a > b, ties ½): P(a > b) − P(a < b); the
    rank-biserial correlation of two independent samples."""
    return 2.0 * u / (n_a * n_b) - 1.0


# -- repeated-measures correlation -------------------------------------------------------------


@dataclass(frozen=True)
class RmCorr:
    r: float | None
    df: int
    p_value: float | None
    ci_low: float | None
    ci_high: float | None
    n_observations: int
    n_participants: int


def rmcorr(subjects, x, y, confidence: float = 0.95) -> RmCorr:
    """Repeated-measures correlation (Bakdash & Marusich 2017): the ANCOVA with a common slope
    and one intercept per subject, i.e. the correlation of the within-subject deviations.
    df = N − k − 1; the p-value from t = r √(df / (1 − r²)); the interval by Fisher's z with
    standard error 1 / √(df − 1), as the rmcorr package reports it."""
    subjects = np.asarray(subjects)
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.zeros(subjects.shape, dtype=bool)
    xd, yd = np.zeros_like(x), np.zeros_like(y)
    for s in np.unique(subjects):
        member = subjects == s
        if member.sum() < 2:  # one observation carries no within-subject information
            continue
        keep |= member
        xd[member], yd[member] = x[member] - x[member].mean(), y[member] - y[member].mean()
    n, k = int(keep.sum()), len(np.unique(subjects[keep]))
    df = n - k - 1
    sxx, syy, sxy = float((xd**2).sum()), float((yd**2).sum()), float((xd * yd).sum())
    if df < 1 or sxx == 0 or syy == 0:
        return RmCorr(None, df, None, None, None, n, k)
    r = max(-1.0, min(1.0, sxy / math.sqrt(sxx * syy)))
    if abs(r) == 1.0:
        return RmCorr(r, df, 0.0, r, r, n, k)
    t = r * math.sqrt(df / (1 - r * r))
    p = float(2 * scipy_stats.t.sf(abs(t), df))
    low = high = None
    if df > 1:
        z, half = math.atanh(r), float(scipy_stats.norm.ppf(0.5 + confidence / 2)) / math.sqrt(df - 1)
        low, high = math.tanh(z - half), math.tanh(z + half)
    return RmCorr(r, df, p, low, high, n, k)


# -- bootstrap ---------------------------------------------------------------------------------


def bootstrap_means(values: np.ndarray, samples: int, rng: np.random.Generator) -> np.ndarray:
    """``samples`` means of ``values`` resampled with replacement (one draw of the generator)."""
    pick = rng.integers(0, len(values), size=(samples, len(values)))
    return values[pick].mean(axis=1)


def bootstrap_ratio(
    numerator: np.ndarray, denominator: np.ndarray, samples: int, rng: np.random.Generator, scale: float = 1.0
) -> np.ndarray:
    """``samples`` ratios Σ numerator / Σ denominator × ``scale`` over rows resampled together;
    NaN where a resample's denominator is not positive."""
    pick = rng.integers(0, len(numerator), size=(samples, len(numerator)))
    total = denominator[pick].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0, numerator[pick].sum(axis=1) / total * scale, np.nan)


def percentile_interval(draws: np.ndarray, confidence: float) -> tuple[float, float] | None:
    """The percentile bootstrap interval of the non-NaN ``draws``; None when there are none."""
    draws = draws[~np.isnan(draws)]
    if not draws.size:
        return None
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(draws, [tail, 100 - tail])
    return float(low), float(high)


# -- outlier tests -----------------------------------------------------------------------------

OUTLIER_TESTS = ("esd", "z", "iqr")
OUTLIER_TEST_NAMES = {"esd": "generalised ESD", "z": "z-score", "iqr": "IQR fences"}


@dataclass(frozen=True)
class OutlierResult:
    """Per value (aligned with the input values): statistic, critical value, p-value, flag."""

    statistic: np.ndarray
    critical: np.ndarray
    p_value: np.ndarray
    outlier: np.ndarray
    detail: dict  # sample-level figures of the test (fences, critical values, ...)


def z_test(values: np.ndarray, threshold: float) -> OutlierResult:
    mean, sd = float(np.mean(values)), float(np.std(values, ddof=1))
    z = (values - mean) / sd if sd > 0 else np.zeros_like(values)
    p = 2 * scipy_stats.norm.sf(np.abs(z))
    return OutlierResult(
        z, np.full(values.shape, threshold), p, np.abs(z) > threshold, {"mean": mean, "sd": sd, "threshold": threshold}
    )


def iqr_test(values: np.ndarray, k: float) -> OutlierResult:
    q1, q3 = (float(q) for q in np.percentile(values, [25, 75]))
    low, high = q1 - k * (q3 - q1), q3 + k * (q3 - q1)
    # statistic: distance beyond the nearer fence in IQRs (negative inside the fences)
    iqr = q3 - q1
    beyond = np.where(values > q3, values - high, low - values)
    statistic = beyond / iqr if iqr > 0 else np.zeros_like(values)
    return OutlierResult(
        statistic,
        np.zeros(values.shape),
        np.full(values.shape, np.nan),
        (values < low) | (values > high),
        {"q1": q1, "q3": q3, "iqr": iqr, "k": k, "lower_fence": low, "upper_fence": high},
    )


def grubbs_critical(n: int, alpha: float) -> float:
    """Two-sided Grubbs critical value for a sample of ``n``."""
    t = scipy_stats.t.ppf(1 - alpha / (2 * n), n - 2)
    return (n - 1) / math.sqrt(n) * math.sqrt(t * t / (n - 2 + t * t))


def grubbs_p(g: float, n: int) -> float:
    """Two-sided p-value of the Grubbs statistic ``g`` for a sample of ``n`` (Bonferroni bound)."""
    denominator = (n - 1) ** 2 - n * g * g
    if denominator <= 0:
        return 0.0
    t = math.sqrt(n * (n - 2) * g * g / denominator)
    return min(1.0, 2 * n * float(scipy_stats.t.sf(t, n - 2)))


def esd_test(values: np.ndarray, alpha: float, max_outliers: int) -> OutlierResult:
    """Generalised ESD (Rosner 1983): Grubbs' test iterated up to ``max_outliers`` times; the
    number of outliers is the largest step whose statistic exceeds its critical value.

    Per value: the statistic, critical value and p-value of the step that removed it (NaN for
    values never removed)."""
    n = values.size
    statistic, critical, p_value = (np.full(n, np.nan) for _ in range(3))
    remaining = list(range(n))
    steps = []
    for step in range(1, min(max_outliers, n - 2) + 1):
        sample = values[remaining]
        mean, sd = sample.mean(), sample.std(ddof=1)
        if sd == 0:
            break
        position = int(np.argmax(np.abs(sample - mean)))
        index = remaining.pop(position)
        size = sample.size
        r = float(abs(values[index] - mean) / sd)
        lam = grubbs_critical(size, alpha)
        statistic[index], critical[index], p_value[index] = r, lam, grubbs_p(r, size)
        steps.append(
            {"step": step, "index": index, "n": size, "statistic": r, "critical": lam, "p_value": p_value[index]}
        )
    count = max((s["step"] for s in steps if s["statistic"] > s["critical"]), default=0)
    outlier = np.zeros(n, dtype=bool)
    for s in steps[:count]:
        outlier[s["index"]] = True
    return OutlierResult(
        statistic,
        critical,
        p_value,
        outlier,
        {
            "alpha": alpha,
            "max_outliers": max_outliers,
            "outliers": count,
            "steps": [{k: v for k, v in s.items() if k != "index"} for s in steps],
        },
    )


def outlier_test(
    name: str, values: np.ndarray, alpha: float, max_outliers: int, z_threshold: float, iqr_k: float
) -> OutlierResult:
    """The outlier test named ``name`` (one of :data:`OUTLIER_TESTS`) with its parameters."""
    if name == "esd":
        return esd_test(values, alpha, max_outliers)
    if name == "z":
        return z_test(values, z_threshold)
    if name == "iqr":
        return iqr_test(values, iqr_k)
    raise ValueError(f"unknown outlier test {name!r}; expected one of {OUTLIER_TESTS}")


# -- rank tests and the smallest p a design can reach ------------------------------------------


@dataclass(frozen=True)
class MannWhitney:
    """A two-sided Mann–Whitney U test: U of the first sample, p, the method used and the
    smallest p this test (sample sizes, method and, with ties, the pooled values) can reach."""

    u: float | None
    p_value: float | None
    method: str | None  # "exact", "exact-permutation", "permutation (N, seed S)" or "asymptotic"
    p_min: float | None
    permutations: int | None = None  # assignments counted: all C(n_a + n_b, n_a), or N random ones


def mann_whitney_min_p(n_a: int, n_b: int, method: str, pooled=None) -> float | None:
    """The smallest two-sided p of a Mann–Whitney test of ``n_a`` against ``n_b`` values: exact
    (no ties), 2 / C(n_a + n_b, n_a) (the two complete separations); asymptotic, the normal
    approximation's p at the more extreme complete separation of ``pooled`` (its ties in the
    variance; without ``pooled``, of distinct values). The permutation tests' floors come with
    their p (:mod:`mad_data.permutation`)."""
    if n_a == 0 or n_b == 0:
        return None
    if method == "exact":
        return min(1.0, 2.0 / math.comb(n_a + n_b, n_a))
    values = np.sort(np.asarray(pooled, dtype=np.float64)) if pooled is not None else np.arange(n_a + n_b, dtype=float)
    if values[0] == values[-1]:
        return 1.0
    low = scipy_stats.mannwhitneyu(values[:n_a], values[n_a:], alternative="two-sided", method="asymptotic").pvalue
    high = scipy_stats.mannwhitneyu(values[n_b:], values[:n_b], alternative="two-sided", method="asymptotic").pvalue
    return float(min(low, high))


def mann_whitney(
    x, y, exact_max_n: int = PERMUTATION_MAX_N, seed: int = DEFAULT_SEED, permutations: int = PERMUTATIONS
) -> MannWhitney:
    """Two-sided Mann–Whitney U of ``x`` against ``y``. Up to ``exact_max_n`` pooled values:
    without ties scipy's exact distribution (``"exact"``); with ties the permutation distribution
    of the mid-rank sum, enumerated when C(n_a + n_b, n_a) ≤
    :data:`mad_data.permutation.SPLIT_LIMIT`
    (``"exact-permutation"``), else ``permutations`` seeded random assignments
    (``"permutation (N, seed S)"``). Beyond ``exact_max_n``: the tie-corrected normal
    approximation (``"asymptotic"``)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.size == 0 or y.size == 0:
        return MannWhitney(None, None, None, None)
    pooled = np.concatenate([x, y])
    u = float(scipy_stats.rankdata(pooled)[: x.size].sum() - x.size * (x.size + 1) / 2)
    ties = np.unique(pooled).size < pooled.size
    if pooled.size <= exact_max_n and ties:
        test = rank_sum_permutation(x, y, seed=seed, permutations=permutations)
        return MannWhitney(u, test.p_value, test.method, test.p_min, test.permutations)
    method = "exact" if pooled.size <= exact_max_n else "asymptotic"
    p_min = mann_whitney_min_p(x.size, y.size, method, pooled)
    if np.unique(pooled).size == 1:
        return MannWhitney(u, 1.0, method, p_min)
    result = scipy_stats.mannwhitneyu(x, y, alternative="two-sided", method=method)
    count = math.comb(pooled.size, x.size) if method == "exact" else None
    return MannWhitney(float(result.statistic), float(result.pvalue), method, p_min, count)


def kruskal_min_p(sizes: list[int], pooled=None) -> float | None:
    """The smallest p of Kruskal–Wallis (χ² approximation, as scipy computes it) for groups of
    these sizes: the largest H over the complete separations (every order of the groups) of the
    sorted ``pooled`` values (mid-ranks and scipy's tie correction; default: distinct values)."""
    sizes = [n for n in sizes if n > 0]
    if len(sizes) < 2:
        return None
    total = sum(sizes)
    values = np.sort(np.asarray(pooled, dtype=np.float64)) if pooled is not None else np.arange(total, dtype=float)
    if values[0] == values[-1]:
        return 1.0
    ranks = scipy_stats.rankdata(values)
    cumulative = np.concatenate([[0.0], np.cumsum(ranks)])
    _, ties = np.unique(values, return_counts=True)
    correction = 1.0 - float((ties**3 - ties).sum()) / (total**3 - total)
    best = 0.0
    orders = set(itertools.permutations(sizes)) if len(sizes) <= 8 else {tuple(sorted(sizes))}
    for order in orders:
        start, sum_sq = 0, 0.0
        for n in order:  # the sorted values start … start + n − 1
            rank_sum = cumulative[start + n] - cumulative[start]
            sum_sq += rank_sum * rank_sum / n
            start += n
        best = max(best, (12.0 / (total * (total + 1)) * sum_sq - 3 * (total + 1)) / correction)
    return float(scipy_stats.chi2.sf(best, len(sizes) - 1))


@dataclass(frozen=True)
class KruskalWallis:
    """Kruskal–Wallis H across groups: p by the method used (see :func:`kruskal_wallis_test`),
    the χ² approximation's p beside it for reference, and the smallest p of the method used."""

    statistic: float
    p_value: float
    method: str  # "exact-permutation", "permutation (N, seed S)" or "asymptotic" (χ²)
    p_min: float | None
    p_chi2: float
    permutations: int | None = None


def kruskal_wallis_test(
    groups, max_n: int = PERMUTATION_MAX_N, seed: int = DEFAULT_SEED, permutations: int = PERMUTATIONS
) -> KruskalWallis:
    """Kruskal–Wallis over ``groups`` (at least two, values not all equal). Up to ``max_n`` pooled
    values the permutation p of H (:func:`mad_data.permutation.kruskal_permutation`: enumerated
    when the assignments are at most :data:`mad_data.permutation.SPLIT_LIMIT`, else ``permutations`` seeded random
    ones); beyond, the χ² approximation with its smallest p (:func:`kruskal_min_p`)."""
    groups = [np.asarray(g, dtype=np.float64) for g in groups]
    result = scipy_stats.kruskal(*groups)
    statistic, p_chi2 = float(result.statistic), float(result.pvalue)
    pooled = np.concatenate(groups)
    if pooled.size <= max_n:
        test = kruskal_permutation(groups, seed=seed, permutations=permutations)
        return KruskalWallis(statistic, test.p_value, test.method, test.p_min, p_chi2, test.permutations)
    return KruskalWallis(statistic, p_chi2, "asymptotic", kruskal_min_p([g.size for g in groups], pooled), p_chi2)


def holm_min_p(p_min: float | None, m: int) -> float | None:
    """The smallest Holm-adjusted p among ``m`` tests whose smallest raw p is ``p_min``."""
    return None if p_min is None or m == 0 else min(1.0, m * p_min)


# -- cluster bootstrap -------------------------------------------------------------------------


def cluster_bootstrap_means(cluster_values: np.ndarray, samples: int, rng: np.random.Generator) -> np.ndarray:
    """``samples`` means of one value per cluster (e.g. a run's mean), clusters resampled with
    replacement: the cluster bootstrap of a mean of cluster means."""
    return bootstrap_means(np.asarray(cluster_values, dtype=np.float64), samples, rng)


def cluster_bootstrap_ratio(
    numerators: np.ndarray, denominators: np.ndarray, samples: int, rng: np.random.Generator, scale: float = 1.0
) -> np.ndarray:
    """``samples`` pooled ratios Σ numerator / Σ denominator × ``scale`` with whole clusters (one
    numerator and denominator each, e.g. a run's collisions and distance) resampled together."""
    return bootstrap_ratio(
        np.asarray(numerators, dtype=np.float64), np.asarray(denominators, dtype=np.float64), samples, rng, scale
    )
