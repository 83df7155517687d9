"""Intervals for collision rates: Σ collisions / Σ distance over a condition's runs, and the
difference of two conditions' rates (risky − cautious).

Collisions are counts over an exposure (the run's distance), often zero for a cautious agent, and
runs differ by more than Poisson noise (overdispersion). The candidates, measured in
``benchmarks/interval_coverage.py`` under Poisson and negative-binomial counts:

- ``garwood``: the exact Poisson interval of Σ counts over Σ exposure (chi-square quantiles);
  assumes no overdispersion.
- ``ratio-t``: the ratio estimator's linearised standard error
  √(n/(n−1) Σ (yᵢ − R̂ eᵢ)²) / Σ e with a t(n − 1) quantile; for a difference, the Welch
  combination of the two. Degenerate when every run has no collision.
- ``quasi-score``: the Poisson score interval with its critical value scaled by the Pearson
  dispersion φ̂ = X² / df and taken from F(1, df) (df = runs − 1, or runs − 2 for a
  difference, pooled): handles zero counts (the score interval does) and overdispersion (φ̂).

The rule (measured): one rate, quasi-score from 2 runs; a difference, ratio-t from 2 runs a
side (:data:`RATE_MIN_RUNS`, :data:`RATE_DIFFERENCE_MIN_RUNS`) with the small-sample corrections
of :func:`rate_difference_rule`; below, no interval and the reason.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as scipy_stats

from mad_data.intervals import two_run_df, uses_two_run_df

WELCH, GARWOOD, RATIO_T, QUASI_SCORE = "welch-t", "garwood", "ratio-t", "quasi-score"
RATE_METHODS = (GARWOOD, RATIO_T, QUASI_SCORE)


def _alpha(confidence: float) -> float:
    return 1.0 - confidence


def garwood_arrays(y: np.ndarray, e: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact Poisson interval of Σy / Σe per replicate (rows of (replicates, n))."""
    total, exposure = y.sum(axis=1), e.sum(axis=1)
    a = _alpha(confidence)
    low = np.where(total > 0, scipy_stats.chi2.ppf(a / 2, 2 * total) / 2, 0.0) / exposure
    high = scipy_stats.chi2.ppf(1 - a / 2, 2 * total + 2) / 2 / exposure
    return low, high


def _ratio_variance(y: np.ndarray, e: np.ndarray, leverage_power: float | None = None) -> np.ndarray:
    """The ratio estimator's linearised variance n/(n−1) Σ dᵢ² / (Σe)², dᵢ = yᵢ − R̂eᵢ; with
    ``leverage_power`` p the leverage-corrected Σ dᵢ²/(1 − hᵢ)ᵖ / (Σe)², hᵢ = eᵢ/Σe (p = 2: HC3)."""
    n = y.shape[1]
    rate = y.sum(axis=1, keepdims=True) / e.sum(axis=1, keepdims=True)
    squares = (y - rate * e) ** 2
    if leverage_power is None:
        return n / (n - 1) * squares.sum(axis=1) / e.sum(axis=1) ** 2
    h = e / e.sum(axis=1, keepdims=True)
    return (squares / (1 - h) ** leverage_power).sum(axis=1) / e.sum(axis=1) ** 2


#: the rate difference's variance by the smaller condition's runs (measured, 20,000 replicates):
#: the linearised variance covers 92.7–93.5 % under negative binomial counts at 5 and 10 runs a
#: side; the leverage-corrected one (power 1.5 from 5 runs, 2 = HC3 from 10) 94–97 %. Below 5
#: the linearised variance with :func:`mad_data.intervals.two_run_df`.
LEVERAGE_RULE = ((10, 2.0, "ratio-t (HC3)"), (5, 1.5, "ratio-t (HC1.5)"))
RATIO_T_2RUN = "ratio-t (2-run df)"


def rate_difference_rule(n1: int, n0: int) -> tuple[float | None, str]:
    """The leverage power and the method's name for a difference of rates over n₁ and n₀ runs."""
    for least, power, name in LEVERAGE_RULE:
        if min(n1, n0) >= least:
            return power, name
    return None, RATIO_T_2RUN if uses_two_run_df([n1 - 1, n0 - 1]) else RATIO_T


def ratio_t_arrays(y: np.ndarray, e: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    rate = y.sum(axis=1) / e.sum(axis=1)
    half = scipy_stats.t.ppf(0.5 + confidence / 2, y.shape[1] - 1) * np.sqrt(_ratio_variance(y, e))
    return rate - half, rate + half


def _pearson(y: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Pearson's X² of the runs' counts around the pooled rate (0 where there is no count)."""
    rate = y.sum(axis=1, keepdims=True) / e.sum(axis=1, keepdims=True)
    expected = rate * e
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(expected > 0, (y - expected) ** 2 / expected, 0.0)
    return terms.sum(axis=1)


def _critical(confidence: float, df: int, dispersion: np.ndarray) -> np.ndarray:
    """F(1, df; confidence) · φ̂, the quasi-Poisson critical value; φ̂ = 1 where X² is 0 (no
    collision at all, or counts exactly proportional to distance: no spread to estimate).
    Clipping φ̂ at 1 was measured too: it over-covers (100 % at 2 runs, 98–100 % at 3)."""
    return scipy_stats.f.ppf(confidence, 1, df) * np.where(dispersion > 0, dispersion, 1.0)


def quasi_score_arrays(y: np.ndarray, e: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    """{λ : (Y − λE)² ≤ c·λE}, c = F(1, n − 1; confidence) · X²/(n − 1): the roots of
    a quadratic in λ, [0, c/E] when Y = 0."""
    total, exposure = y.sum(axis=1), e.sum(axis=1)
    df = y.shape[1] - 1
    c = _critical(confidence, df, _pearson(y, e) / df)
    root = np.sqrt(c * c + 4 * total * c)
    return (2 * total + c - root) / (2 * exposure), (2 * total + c + root) / (2 * exposure)


def ratio_t_difference_arrays(
    y1: np.ndarray, e1: np.ndarray, y0: np.ndarray, e0: np.ndarray, confidence: float, rule: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Rate₁ − rate₀ with the Welch–Satterthwaite combination of the linearised variances;
    ``rule``: the evaluation's rule (:func:`rate_difference_rule`: leverage-corrected variances
    from 5 runs a side, :func:`mad_data.intervals.two_run_df` at 2 runs)."""
    low, high, _ = _ratio_t_difference(y1, e1, y0, e0, confidence, rule)
    return low, high


def _ratio_t_difference(y1, e1, y0, e0, confidence: float, rule: bool):
    power = rate_difference_rule(y1.shape[1], y0.shape[1])[0] if rule else None
    v1, v0 = _ratio_variance(y1, e1, power), _ratio_variance(y0, e0, power)
    dfs = [y1.shape[1] - 1, y0.shape[1] - 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        df = two_run_df([v1, v0], dfs) if rule else (v1 + v0) ** 2 / (v1 * v1 / dfs[0] + v0 * v0 / dfs[1])
        half = scipy_stats.t.ppf(0.5 + confidence / 2, df) * np.sqrt(v1 + v0)
    estimate = y1.sum(axis=1) / e1.sum(axis=1) - y0.sum(axis=1) / e0.sum(axis=1)
    return estimate - half, estimate + half, df


def _restricted(d: np.ndarray, y1, e1, y0, e0) -> tuple[np.ndarray, np.ndarray]:
    """The Poisson MLE of (λ₁, λ₀) under λ₁ − λ₀ = d: λ₀ solves
    (E₁+E₀)λ₀² + ((E₁+E₀)d − Y₁ − Y₀)λ₀ − Y₀d = 0, λ₀ ≥ max(0, −d)."""
    a = e1 + e0
    b = a * d - y1 - y0
    lam0 = (-b + np.sqrt(np.maximum(b * b + 4 * a * y0 * d, 0.0))) / (2 * a)
    lam0 = np.maximum(lam0, np.maximum(0.0, -d))
    return lam0 + d, lam0


def _score_statistic(d, y1, e1, y0, e0) -> np.ndarray:
    lam1, lam0 = _restricted(d, y1, e1, y0, e0)
    variance = lam1 / e1 + lam0 / e0
    gap = y1 / e1 - y0 / e0 - d
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(variance > 0, gap * gap / variance, np.where(gap == 0, 0.0, np.inf))


def quasi_score_difference_arrays(
    y1: np.ndarray, e1: np.ndarray, y0: np.ndarray, e0: np.ndarray, confidence: float
) -> tuple[np.ndarray, np.ndarray]:
    """Rate₁ − rate₀: the d whose Poisson score statistic (R̂₁ − R̂₀ − d)² / (λ̃₁/E₁ + λ̃₀/E₀)
    (λ̃ restricted to λ₁ − λ₀ = d) is at most c = F(1, n₁ + n₀ − 2) · pooled X²/df;
    the two ends found by bisection (the statistic grows monotonically away from the estimate)."""
    df = y1.shape[1] + y0.shape[1] - 2
    c = _critical(confidence, df, (_pearson(y1, e1) + _pearson(y0, e0)) / df)
    Y1, E1, Y0, E0 = y1.sum(axis=1), e1.sum(axis=1), y0.sum(axis=1), e0.sum(axis=1)
    estimate = Y1 / E1 - Y0 / E0
    # beyond this distance the statistic exceeds any c: (c + √(c·(Y+1)))·(1/E₁ + 1/E₀) bounds it
    reach = 4 * (c + np.sqrt(c * (Y1 + Y0 + 1))) * (1 / E1 + 1 / E0) + 1.0
    ends = []
    for sign in (-1.0, 1.0):
        inside, outside = estimate.copy(), estimate + sign * reach
        for _ in range(60):
            middle = (inside + outside) / 2
            over = _score_statistic(middle, Y1, E1, Y0, E0) > c
            outside = np.where(over, middle, outside)
            inside = np.where(over, inside, middle)
        ends.append((inside + outside) / 2)
    return ends[0], ends[1]


# -- the rule: the method per number of runs, from benchmarks/interval_coverage.py ---------------

#: measured (20,000 replicates, Poisson and negative-binomial counts): the quasi-score interval of
#: one rate stays at 94–98 % from 2 runs (up to 97.9 % at 2–5 runs at 0.5 collisions per km: the
#: counts' discreteness); for a difference ratio-t by :func:`rate_difference_rule` (quasi-score:
#: 90.5 % at 2 vs 2)
RATE_MIN_RUNS = 2
RATE_DIFFERENCE_MIN_RUNS = 2
BENCHMARK = "benchmarks/interval_coverage.py"


def _empty() -> dict:
    return {"ci_low": None, "ci_high": None, "df": None, "interval_method": None, "interval_note": None}


def _few(n: int, need: int) -> str:
    return f"{n} run{'s' if n != 1 else ''} in a condition: {need} are needed for an interval ({BENCHMARK})"


def rate_interval(collisions, exposure_km, confidence: float) -> dict:
    """The pooled rate Σ collisions / Σ exposure with its interval, method, df and, where the
    rule gives none, the reason: keys ``estimate``, ``ci_low``, ``ci_high``, ``df``,
    ``interval_method``, ``interval_note``."""
    y = np.asarray(collisions, dtype=np.float64)[None, :]
    e = np.asarray(exposure_km, dtype=np.float64)[None, :]
    n = y.shape[1]
    out = {"estimate": float(y.sum() / e.sum()) if e.sum() > 0 else None, **_empty()}
    if n < RATE_MIN_RUNS or out["estimate"] is None:
        out["interval_note"] = _few(n, RATE_MIN_RUNS) if n < RATE_MIN_RUNS else "no distance"
        return out
    low, high = quasi_score_arrays(y, e, confidence)
    out.update(ci_low=float(low[0]), ci_high=float(high[0]), df=float(n - 1), interval_method=QUASI_SCORE)
    return out


def rate_difference_interval(collisions_1, exposure_1_km, collisions_0, exposure_0_km, confidence: float) -> dict:
    """Rate₁ − rate₀ with its interval (ratio-t by :func:`rate_difference_rule`), as :func:`rate_interval`."""
    y1, e1 = (np.asarray(a, dtype=np.float64)[None, :] for a in (collisions_1, exposure_1_km))
    y0, e0 = (np.asarray(a, dtype=np.float64)[None, :] for a in (collisions_0, exposure_0_km))
    n = min(y1.shape[1], y0.shape[1])
    ok = e1.sum() > 0 and e0.sum() > 0
    out = {"estimate": float(y1.sum() / e1.sum() - y0.sum() / e0.sum()) if ok else None, **_empty()}
    if n < RATE_DIFFERENCE_MIN_RUNS or not ok:
        out["interval_note"] = _few(n, RATE_DIFFERENCE_MIN_RUNS) if ok else "no distance"
        return out
    v1, v0 = _ratio_variance(y1, e1)[0], _ratio_variance(y0, e0)[0]
    if v1 + v0 <= 0:
        out["interval_note"] = "every run's collisions are proportional to its distance (or none): standard error 0"
        return out
    low, high, df = _ratio_t_difference(y1, e1, y0, e0, confidence, rule=True)
    method = rate_difference_rule(y1.shape[1], y0.shape[1])[1]
    out.update(ci_low=float(low[0]), ci_high=float(high[0]), df=float(df[0]), interval_method=method)
    return out
