"""The interval methods of :mod:`mad_data.intervals`: exact values against scipy, and a reduced
coverage simulation (the full one is ``benchmarks/interval_coverage.py``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from mad_data.intervals import mean_interval_record, two_run_df, welch_contrast, welch_interval
from mad_data.rate_intervals import rate_difference_interval, rate_difference_rule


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
    terms = [w * w * np.var(g, ddof=1) / len(g) for g, w in zip(groups, weights, strict=True)]
    df = sum(terms) ** 2 / sum(t * t / (len(g) - 1) for t, g in zip(terms, groups, strict=True))
    estimate = sum(w * np.mean(g) for g, w in zip(groups, weights, strict=True))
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


def test_the_record_names_the_df_rule_and_stays_scipy_welch_from_3_runs():
    rng = np.random.default_rng(11)
    x, y = rng.normal(0.0, 1.0, 3), rng.normal(1.0, 2.0, 4)
    oracle = stats.ttest_ind(y, x, equal_var=False)
    record = mean_interval_record([x, y], [-1.0, 1.0], 0.95)
    assert record["interval_method"] == "welch-t"
    assert (record["ci_low"], record["ci_high"], record["df"]) == pytest.approx(
        (*oracle.confidence_interval(0.95), oracle.df), abs=1e-10
    )


def test_two_run_df_by_hand():
    """2 vs 2: Satterthwaite moved 40 % towards Welch (1947); 2 vs 3: the 2-run df × 0.3, the other + 1.5."""
    x, y = np.array([1.0, 2.0]), np.array([0.0, 3.0])
    v = [np.var(x, ddof=1) / 2, np.var(y, ddof=1) / 2]
    sat = sum(v) ** 2 / (v[0] ** 2 + v[1] ** 2)
    w47 = sum(v) ** 2 / (v[0] ** 2 / 3 + v[1] ** 2 / 3) - 2
    record = mean_interval_record([x, y], [-1.0, 1.0], 0.95)
    assert record["interval_method"] == "welch-t (2-run df)"
    assert record["df"] == pytest.approx(sat + 0.4 * (w47 - sat), abs=1e-12)
    half = stats.t.ppf(0.975, record["df"]) * np.sqrt(sum(v))
    assert (record["ci_low"], record["ci_high"]) == pytest.approx((0.0 - half, 0.0 + half), abs=1e-12)
    z = np.array([0.0, 3.0, 1.0])
    w = [np.var(x, ddof=1) / 2, np.var(z, ddof=1) / 3]
    assert two_run_df(w, [1, 2]) == pytest.approx(sum(w) ** 2 / (w[0] ** 2 / 0.3 + w[1] ** 2 / 3.5), abs=1e-12)
    assert mean_interval_record([z, x], [-1.0, 1.0], 0.95)["df"] == pytest.approx(two_run_df(w[::-1], [2, 1]))


def test_rate_difference_rule_names_and_leverage_variance():
    assert [rate_difference_rule(a, b) for a, b in ((2, 2), (2, 3), (3, 3), (5, 7), (10, 30))] == [
        (None, "ratio-t (2-run df)"),
        (None, "ratio-t (2-run df)"),
        (None, "ratio-t"),
        (1.5, "ratio-t (HC1.5)"),
        (2.0, "ratio-t (HC3)"),
    ]
    y1, e1 = np.array([0.0, 2.0, 1.0, 3.0, 1.0]), np.array([0.5, 1.0, 0.8, 1.2, 0.6])
    y0, e0 = np.array([0.0, 0.0, 1.0, 0.0, 1.0]), np.array([0.9, 0.7, 1.1, 0.5, 0.8])
    record = rate_difference_interval(y1, e1, y0, e0, 0.95)
    v = []
    for y, e in ((y1, e1), (y0, e0)):
        d, h = y - y.sum() / e.sum() * e, e / e.sum()
        v.append(float((d * d / (1 - h) ** 1.5).sum() / e.sum() ** 2))
    df = sum(v) ** 2 / (v[0] ** 2 / 4 + v[1] ** 2 / 4)
    estimate = y1.sum() / e1.sum() - y0.sum() / e0.sum()
    half = stats.t.ppf(0.975, df) * np.sqrt(sum(v))
    assert record["interval_method"] == "ratio-t (HC1.5)"
    assert (record["ci_low"], record["ci_high"], record["df"]) == pytest.approx(
        (estimate - half, estimate + half, df), abs=1e-12
    )


# -- coverage, a reduced run of benchmarks/interval_coverage.py --------------------------------

REPS = 2000
# the Monte Carlo sd of a 95 % coverage over 2,000 replicates is 0.49 points: 3 of them beyond
# the benchmark's criterion (no scenario more than 2 points below 95 %)
FLOOR = 93.0 - 1.5


def _coverage():
    from interval_coverage import mean_coverage, rate_coverage

    sizes = ((2, 2), (2, 3), (3, 3), (5, 5), (10, 10))
    return mean_coverage(REPS, 0, 0, seed=7, sizes=sizes), rate_coverage(REPS, 0, 0, seed=7, sizes=sizes)


@pytest.fixture(scope="module")
def coverage():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    return _coverage()


# the rule's cells are 93.8–96.6 % in the full benchmark; Satterthwaite's df at 2 vs 2 (97.7 %)
# and 2 vs 3 (92.6 %) falls outside these bounds
CEILING = 97.0 + 0.5


def test_the_mean_rule_covers_at_2_to_10_runs(coverage):
    means, _ = coverage
    assert len(means) == 5 * 5 + 5 * 4
    for row in means:
        if row["quantity"] == "mean difference":
            assert 93.0 - 0.5 <= row["rule"] <= CEILING, row
        else:  # one mean, t with df n − 1: 93.2–95.3 % in the full benchmark
            assert FLOOR <= row["welch-t"] <= CEILING, row
    # what the rule fixes: Satterthwaite's df over-covers at 2 vs 2 and under-covers at 2 vs 3
    differences = {(r["scenario"], r["n"]): r["welch-t"] for r in means if r["quantity"] == "mean difference"}
    assert differences[("normal, equal sd", (2, 2))] > CEILING
    assert differences[("normal, sd C = 3 sd R", (2, 3))] < 93.0


def test_the_rate_rule_covers_at_2_to_10_runs(coverage):
    """One rate: quasi-score (up to 97.9 % at 0.5 per km, 2–5 runs: its ceiling is 98.5 here); a
    difference: ratio-t by rate_difference_rule (the plain ratio-t: 92.7 % at 5 vs 5)."""
    from mad_data.rate_intervals import RATE_DIFFERENCE_MIN_RUNS, RATE_MIN_RUNS

    assert RATE_MIN_RUNS == RATE_DIFFERENCE_MIN_RUNS == 2
    _, rates = coverage
    assert len(rates) == 6 * 5 + 5 * 2 * 4
    for row in rates:
        if row["quantity"] == "rate":
            assert FLOOR <= row["quasi-score"] <= 98.5, row
        else:
            assert 93.0 - 0.5 <= row["rule"] <= CEILING, row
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
