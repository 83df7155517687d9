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
