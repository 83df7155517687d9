"""The interval methods of :mod:`mad_data.intervals`: exact values against scipy, and a reduced
coverage simulation (the full one is ``benchmarks/interval_coverage.py``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from mad_data.intervals import welch_contrast, welch_interval


@pytest.mark.parametrize(("n_x", "n_y", "seed"), [(2, 2, 0), (2, 3, 1), (3, 3, 2), (5, 10, 3), (30, 7, 4)])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_welch_difference_equals_scipy(n_x, n_y, seed, confidence):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(3.0, 1.0, n_x), rng.gamma(2.0, 1.5, n_y)
    result = stats.ttest_ind(x, y, equal_var=False)
    oracle = result.confidence_interval(confidence)
    interval = welch_interval([y, x], [-1.0, 1.0], confidence)
    assert interval.estimate == pytest.approx(x.mean() - y.mean(), abs=1e-10)
    assert interval.low == pytest.approx(oracle.low, abs=1e-10)
    assert interval.high == pytest.approx(oracle.high, abs=1e-10)
    assert interval.df == pytest.approx(result.df, abs=1e-10)


@pytest.mark.parametrize("n", [2, 3, 5, 30])
def test_welch_single_mean_equals_t_interval(n):
    x = np.random.default_rng(n).lognormal(1.0, 0.8, n)
    low, high = stats.t.interval(0.95, n - 1, loc=x.mean(), scale=stats.sem(x))
    interval = welch_interval([x], [1.0], 0.95)
    assert (interval.low, interval.high, interval.df) == pytest.approx((low, high, n - 1), abs=1e-10)


def test_welch_contrast_of_four_means_by_hand():
    groups = [[1.0, 2.0, 4.0], [3.0, 3.5], [0.0, 1.0, 1.0, 6.0], [2.0, 2.2, 2.1]]
    weights = [1.0, -1.0, -1.0, 1.0]
    terms = [w * w * np.var(g, ddof=1) / len(g) for g, w in zip(groups, weights)]
    df = sum(terms) ** 2 / sum(t * t / (len(g) - 1) for t, g in zip(terms, groups))
    estimate = sum(w * np.mean(g) for g, w in zip(groups, weights))
    contrast = welch_contrast(groups, weights)
    assert contrast == pytest.approx((estimate, np.sqrt(sum(terms)), df), abs=1e-12)
    half = stats.t.ppf(0.975, df) * np.sqrt(sum(terms))
    assert welch_interval(groups, weights, 0.95)[1:3] == pytest.approx((estimate - half, estimate + half), abs=1e-12)


def test_welch_undefined_cases():
    assert welch_interval([[1.0], [2.0, 3.0]], [-1, 1], 0.95) is None  # one run: no variance
    assert welch_interval([[1.0, 1.0], [2.0, 2.0]], [-1, 1], 0.95) is None  # standard error 0
    assert welch_interval([[1.0], [2.0, 3.0]], [0, 1], 0.95).df == 1  # weight 0 ignored
    with pytest.raises(ValueError, match="2 groups but 1 weights"):
        welch_interval([[1.0, 2.0], [2.0, 3.0]], [1], 0.95)


# -- coverage, a reduced run of benchmarks/interval_coverage.py --------------------------------

REPS = 2000
# the Monte Carlo sd of a 95 % coverage over 2,000 replicates is 0.49 points: 3 of them beyond
# the benchmark's criterion (no scenario more than 2 points below 95 %)
FLOOR = 93.0 - 1.5


def _coverage():
    from interval_coverage import mean_coverage, rate_coverage

    sizes = ((2, 2), (2, 3), (3, 3), (5, 5))
    return mean_coverage(REPS, 0, 0, seed=7, sizes=sizes), rate_coverage(REPS, 0, 0, seed=7, sizes=sizes)


@pytest.fixture(scope="module")
def coverage():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    return _coverage()


def test_welch_covers_means_and_differences_at_2_3_and_5_runs(coverage):
    means, _ = coverage
    assert len(means) == 4 * 4 + 4 * 3
    for row in means:
        assert FLOOR <= row["welch-t"] <= 99.0, row


def test_the_rate_rule_covers_at_2_3_and_5_runs(coverage):
    """One rate: quasi-score; a difference: ratio-t (92.7 % at 5 vs 5 in the full benchmark)."""
    from mad_data.rate_intervals import RATE_DIFFERENCE_MIN_RUNS, RATE_MIN_RUNS

    assert RATE_MIN_RUNS == RATE_DIFFERENCE_MIN_RUNS == 2
    _, rates = coverage
    assert len(rates) == 5 * 4 + 4 * 2 * 3
    for row in rates:
        method = "quasi-score" if row["quantity"] == "rate" else "ratio-t"
        assert row[method] >= FLOOR - (1.0 if row["n"] == (5, 5) else 0.0), row
    # the Poisson-only interval does not survive overdispersion: why it is not the rule
    assert min(r["garwood"] for r in rates if r["quantity"] == "rate" and r["scenario"].startswith("NB")) < 85.0


def test_the_old_percentile_bootstrap_does_not_cover_at_3_runs():
    """What the Welch interval replaced: the toolkit's cluster bootstrap, 80.7 % at 3 vs 3 in the issue."""
    from mad_data.stats import cluster_bootstrap_means, percentile_interval

    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(400):
        c, r = rng.normal(0.0, 1.0, 3), rng.normal(1.0, 1.0, 3)
        low, high = percentile_interval(
            cluster_bootstrap_means(r, 500, rng) - cluster_bootstrap_means(c, 500, rng), 0.95
        )
        hits += low <= 1.0 <= high
    assert hits / 400 < 0.87
