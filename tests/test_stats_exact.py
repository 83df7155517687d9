"""Exact and permutation rank tests at the run counts real studies have (issue 23, point 2), each
checked against scipy.stats.permutation_test, which the project did not write; the floors against
every split of the observed values; p-values in CSV with significant digits (point 6)."""

from __future__ import annotations

import csv
import itertools
import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from mad_data.core.writers import write_csv
from mad_data.evaluate import EvaluateSection, run_evaluation
from mad_data.evaluate.compare import kruskal_wallis, pairwise
from mad_data.evaluate.units import units_of
from mad_data.permutation import PERMUTATIONS, SPLIT_LIMIT, kruskal_permutation, labelings, multinomial, splits
from mad_data.stats import kruskal_wallis_test, mann_whitney

# the issue's case: DR's collision rates against MC's, whose runs never collided
DR_RATES = [4.656, 3.905, 4.184, 4.402]
MC_ZEROS = [0.0, 0.0, 0.0]


def rank_sum(a, b, axis=-1):
    """The mid-rank sum of ``a`` in the pooled sample (vectorised the way permutation_test asks)."""
    pooled = np.concatenate([a, b], axis=axis)
    return np.moveaxis(stats.rankdata(pooled, axis=axis), axis, -1)[..., : np.shape(a)[axis]].sum(axis=-1)


def exact_two_sided(x, y) -> float:
    return stats.permutation_test(
        (x, y), rank_sum, permutation_type="independent", alternative="two-sided", n_resamples=np.inf
    ).pvalue


def exact_h(groups) -> float:
    return stats.permutation_test(
        groups,
        lambda *g, axis=-1: stats.kruskal(*g, axis=axis).statistic,
        permutation_type="independent",
        alternative="greater",
        n_resamples=np.inf,
    ).pvalue


def test_zero_collision_runs_give_the_exact_permutation_p_not_the_normal_one():
    test = mann_whitney(DR_RATES, MC_ZEROS)
    assert test.method == "exact-permutation" and test.permutations == math.comb(7, 3) == 35
    assert test.p_value == pytest.approx(2 / 35, abs=1e-15) == exact_two_sided(DR_RATES, MC_ZEROS)
    assert round(test.p_value, 4) == 0.0571
    # what the normal approximation said, below its own floor of 0.0518: not what is reported
    asymptotic = stats.mannwhitneyu(DR_RATES, MC_ZEROS, alternative="two-sided", method="asymptotic").pvalue
    assert round(asymptotic, 4) == 0.0436 and test.p_value != pytest.approx(asymptotic)
    assert test.p_min == pytest.approx(2 / 35, abs=1e-15) and test.p_value >= test.p_min
    assert test.u == 12.0


def tied_samples():
    """Two small samples drawn from few distinct values (so ties are common), 2–6 and 2–5 values (scipy needs two)."""
    values = st.sampled_from([0.0, 0.0, 1.0, 2.0, 2.5, 3.0])
    return st.tuples(st.lists(values, min_size=2, max_size=6), st.lists(values, min_size=2, max_size=5))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tied_samples())
def test_mann_whitney_with_ties_is_scipys_permutation_test_and_never_below_its_floor(samples):
    x, y = samples
    test = mann_whitney(x, y)
    assert test.p_value >= test.p_min - 1e-15
    assert test.p_value == pytest.approx(exact_two_sided(x, y), abs=1e-12)  # ties or none
    if len(set(x + y)) < len(x + y):
        assert test.method == "exact-permutation"
        # the floor: the smallest p over every split of these pooled values (brute force: every
        # split's rank sum is one value of the same null distribution)
        pooled = np.array(x + y)
        ranks = stats.rankdata(pooled)
        null = np.array([ranks[list(c)].sum() for c in itertools.combinations(range(pooled.size), len(x))])
        smallest = min(min(1.0, 2 * min(np.mean(null <= t + 1e-9), np.mean(null >= t - 1e-9))) for t in np.unique(null))
        assert test.p_min == pytest.approx(smallest, abs=1e-12)


def test_the_floor_with_ties_is_above_the_untied_one_and_reached():
    x, y = [1.0, 2.0, 2.0], [2.0, 5.0, 6.0]  # the split {1, 2, 2} is one of 3 that equal it
    test = mann_whitney(x, y)
    assert (test.p_value, test.p_min) == (pytest.approx(0.3), pytest.approx(0.3))
    assert mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.5]).p_min == pytest.approx(0.1)  # no ties: 2 / 20


def test_beyond_the_split_limit_ties_are_monte_carlo_with_the_count_and_seed_named():
    rng = np.random.default_rng(5)
    x, y = np.round(rng.normal(0, 1, 14), 1), np.round(rng.normal(0.8, 1, 14), 1)  # C(28, 14) ≈ 4e7 splits
    assert math.comb(28, 14) > SPLIT_LIMIT and len(set(np.r_[x, y])) < 28
    test = mann_whitney(x, y, seed=7)
    assert test.method == f"permutation ({PERMUTATIONS}, seed 7)" and test.permutations == PERMUTATIONS
    assert test.p_min == pytest.approx(2 / (PERMUTATIONS + 1)) and test.p_value >= test.p_min
    assert mann_whitney(x, y, seed=7) == test  # seeded: the same p every time
    oracle = stats.permutation_test(
        (x, y), rank_sum, permutation_type="independent", n_resamples=PERMUTATIONS, rng=np.random.default_rng(1)
    ).pvalue
    se = math.sqrt(oracle * (1 - oracle) / PERMUTATIONS) * 2
    assert abs(test.p_value - oracle) < 4 * se + 1e-4
    # without ties scipy's exact distribution stays; past 100 values the normal approximation
    assert mann_whitney(np.arange(14.0), np.arange(14.0) + 0.5).method == "exact"
    assert mann_whitney(np.round(rng.normal(0, 1, 60), 1), np.round(rng.normal(0, 1, 60), 1)).method == "asymptotic"


def test_split_and_labelling_tables_are_complete_and_cached():
    table = splits(7, 3)
    assert table.shape == (35, 3) and len({tuple(r) for r in table}) == 35 and splits(7, 3) is table
    labels = labelings((2, 3, 1))
    assert labels.shape == (multinomial((2, 3, 1)), 6) == (60, 6)
    assert len({tuple(r) for r in labels}) == 60
    assert all(sorted(r.tolist()) == [0, 0, 1, 1, 1, 2] for r in labels)


@pytest.mark.parametrize(
    "groups",
    [
        [[1.0, 2.0, 2.0], [2.0, 5.0, 6.0], [7.0, 7.0, 3.0]],
        [[0.0, 0.0, 0.0], [1.1, 0.0], [2.0, 3.0, 2.0]],
        [[4.0, 4.2, 4.1, 3.9], [5.0, 5.3, 4.8, 5.1, 5.2], [6.1, 5.9, 6.4]],
        [[0.0, 0.0], [0.0, 1.0], [2.0, 2.0], [1.0, 3.0]],
    ],
)
def test_kruskal_exact_permutation_is_scipys_and_its_floor_holds(groups):
    test = kruskal_wallis_test(groups)
    assert test.method == "exact-permutation" and test.permutations == multinomial([len(g) for g in groups])
    assert test.p_value == pytest.approx(exact_h(groups), abs=1e-12)
    assert test.p_chi2 == pytest.approx(stats.kruskal(*groups).pvalue, abs=1e-12)
    assert test.statistic == pytest.approx(stats.kruskal(*groups).statistic, abs=1e-12)
    # the floor: the smallest p of this test over every assignment of these pooled values
    pooled = np.concatenate(groups)
    sizes = [len(g) for g in groups]
    order = np.argsort(pooled, kind="stable")
    separated = np.repeat(np.arange(len(sizes)), sizes)[np.argsort(order)]  # the sorted values in turn
    rows = [*labelings(tuple(sizes))[:: max(1, test.permutations // 40)], separated]
    floor = min(kruskal_permutation([pooled[row == g] for g in range(len(sizes))]).p_value for row in rows)
    assert test.p_min <= floor + 1e-15 and test.p_value >= test.p_min


def test_kruskal_at_the_sample_sizes_is_monte_carlo_with_its_floor():
    # 8 conditions of 3 runs (one of 2): 4.6e16 assignments; completely separated groups
    groups = [np.arange(3.0) + 3 * i for i in range(7)] + [np.array([21.0, 22.0])]
    test = kruskal_wallis_test(groups, seed=11)
    assert test.method == f"permutation ({PERMUTATIONS}, seed 11)" and test.permutations == PERMUTATIONS
    assert test.p_value == pytest.approx(1 / (PERMUTATIONS + 1)) == test.p_min  # none as extreme in 99,999
    assert test.p_chi2 == pytest.approx(stats.kruskal(*groups).pvalue) and test.p_chi2 > 100 * test.p_value


def minute_frame(values: dict[str, list[float]]) -> pd.DataFrame:
    rows = [
        {
            "run_id": f"{c}/r",
            "condition": c,
            "minute": k,
            "moving_samples": 10,
            "mean_speed_mps": v,
            "mean_throttle_pct": v,
            "mean_brake_pct": v,
            "distance_m": 100.0,
            "collisions": 0,
        }
        for c, vs in values.items()
        for k, v in enumerate(vs)
    ]
    return pd.DataFrame(rows)


def test_holm_and_the_reach_note_use_the_tied_floor():
    units = units_of("minute", [], minute_frame({"DR": DR_RATES, "MC": MC_ZEROS}))
    row = next(r for r in pairwise(units, ["DR", "MC"], 0.05) if r["metric"] == "speed")
    assert (row["test_method"], row["p_min"], row["p_holm_min"]) == ("exact-permutation", 2 / 35, 2 / 35)
    assert row["note"] == (
        "with 4 and 3 minutes and these tied values (exact permutation test) no p below 0.0571 is possible: "
        "cannot reach alpha = 0.05"
    )
    kw = next(k for k in kruskal_wallis(units, ["DR", "MC"]) if k["metric"] == "speed")
    # two groups: H is a two-sided rank-sum statistic, the same 2 / 35
    assert kw["test_method"] == "exact-permutation" and kw["p_value"] == pytest.approx(2 / 35, abs=1e-15)


def test_p_values_in_csv_keep_significant_digits(tmp_path):
    frame = pd.DataFrame({"p_value": [4.7e-08, 0.05714285714285714, None], "speed_p": [1e-12, 1.0, 0.5], "x": 1e-8})
    write_csv(frame, tmp_path / "t.csv")
    rows = list(csv.DictReader((tmp_path / "t.csv").open()))
    assert [r["p_value"] for r in rows] == ["4.7e-08", "0.0571429", ""]
    assert [r["speed_p"] for r in rows] == ["1e-12", "1", "0.5"]
    assert rows[0]["x"] == "0.000000"  # not a p-value: six decimals as before


def hand_runs(root, collisions: dict[str, list[int]]):
    """Framework runs: one per entry, its collisions (0: none) along a 6-sample drive."""
    from test_evaluate_support import hand_run

    speeds = [0.0, 36.0, 72.0, 0.0, 18.0, 54.0]
    for code, counts in collisions.items():
        for k, count in enumerate(counts):
            canbus = "timestamp,speed,throttle,brake\n" + "".join(
                f"{1000 + i}.0,{v * (1 + 0.03 * k):.3f},0.2,0.1\n" for i, v in enumerate(speeds)
            )
            lines = "".join(
                f"collision time ticks: {300 + 200 * j + 17 * k} run_time_number: 0 waypoints: {2 + j} "
                "last_action: speed_up\n"
                for j in range(count)
            )
            hand_run(root, f"{code}/run-{k}", canbus=canbus, collisions=lines)


def test_the_issues_case_through_evaluate_and_its_csv(tmp_path):
    """DR with 4 runs that collide, MC with 3 that never do: 2 / 35 in metrics.json and the CSV;
    the Kruskal–Wallis p of the two groups the exact one too."""
    hand_runs(tmp_path / "runs", {"DR": [1, 2, 1, 2], "MC": [0, 0, 0]})
    result = run_evaluation(tmp_path / "runs", tmp_path / "out", EvaluateSection(figures=False))
    metrics = json.loads((result.out_dir / "metrics.json").read_text())
    runs = {r["run_id"]: r["collisions_per_km_study"] for r in metrics["runs"]}
    assert [runs[f"MC/run-{k}"] for k in range(3)] == [0.0, 0.0, 0.0] and all(runs[f"DR/run-{k}"] > 0 for k in range(4))
    row = next(r for r in metrics["comparisons"]["pairwise"] if r["metric"] == "collisions_per_km_study")
    assert (row["a"], row["b"], row["n_a"], row["n_b"], row["test_method"]) == ("DR", "MC", 4, 3, "exact-permutation")
    assert row["p_value"] == pytest.approx(2 / 35, abs=1e-15) and row["p_min"] == pytest.approx(2 / 35, abs=1e-15)
    assert "these tied values" in row["note"]
    with (result.out_dir / "comparisons" / "pairwise.csv").open() as handle:
        line = next(r for r in csv.DictReader(handle) if r["metric"] == "collisions_per_km_study")
    assert (line["p_value"], line["test_method"], line["permutations"]) == ("0.0571429", "exact-permutation", "35")
    kw = next(k for k in metrics["comparisons"]["kruskal_wallis"] if k["metric"] == "collisions_per_km_study")
    assert kw["test_method"] == "exact-permutation" and kw["p_value"] == pytest.approx(2 / 35, abs=1e-15)


def test_the_bundled_sample_kruskal_is_permutation_and_its_csv_has_no_zero_p(tmp_path):
    """The sample (8 conditions, 23 scored runs): H's permutation p at the Monte Carlo floor where
    the chi-square said 0.0035; every p in the comparison CSVs written with significant digits.
    Its MC runs collided 1, 0 and 1 times, so the issue's all-zero case is not in it (built above)."""
    from conftest import RAW
    from mad_data.evaluate import load_options

    if not (RAW / "runs").is_dir():
        pytest.skip("raw/runs (the bundled sample runs) is absent")
    options, config = load_options(None, RAW / "runs")
    options = options.model_copy(update={"figures": False, "bootstrap_samples": 200})
    result = run_evaluation(RAW / "runs", tmp_path / "out", options, config_file=config)
    kw = {k.metric: k for k in result.metrics.comparisons.kruskal_wallis}
    floor = 1 / (PERMUTATIONS + 1)
    assert kw["speed"].test_method == f"permutation ({PERMUTATIONS}, seed {options.bootstrap_seed})"
    assert kw["speed"].p_value == pytest.approx(floor) and kw["speed"].p_min == pytest.approx(floor)
    assert round(kw["speed"].p_chi2, 4) == 0.0035 and kw["speed"].statistic == pytest.approx(21.221014, abs=1e-6)
    mc_dr = next(
        p
        for p in result.metrics.comparisons.pairwise
        if p.metric == "collisions_per_km_study" and (p.a, p.b) == ("DR", "MC")
    )
    assert (mc_dr.test_method, mc_dr.p_value, mc_dr.p_min) == ("exact", pytest.approx(0.1), pytest.approx(0.1))
    text = (result.out_dir / "comparisons" / "kruskal_wallis.csv").read_text()
    assert "speed,run,21.221014,1e-05," in text and ",0.00345644," in text
    for name in ("kruskal_wallis", "pairwise", "style_check", "mixed_model"):
        with (result.out_dir / "comparisons" / f"{name}.csv").open() as handle:
            for row in csv.DictReader(handle):
                for column, cell in row.items():
                    if column == "p" or column.startswith("p_") or column.endswith("_p"):
                        assert cell != "0.000000" and not (cell and float(cell) > 0 and cell.startswith("0.000000"))
