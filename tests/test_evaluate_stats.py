"""Comparisons at minute level (the option that treats minutes as independent): Holm, Cliff's
delta, Kruskal–Wallis and Mann–Whitney on per-minute means, the separation's Welch interval, and the
style check against the not-aligned baseline. Run level (the default): test_evaluate_runlevel.py."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mad_data.evaluate import EvaluateSection
from mad_data.evaluate.compare import kruskal_wallis, pairwise, separation, style_check
from mad_data.evaluate.units import units_of
from mad_data.stats import cliffs_delta, holm


def minutes(values: dict[str, list[float]], throttle: dict[str, list[float]] | None = None) -> pd.DataFrame:
    rows = []
    for code, speeds in values.items():
        for k, v in enumerate(speeds):
            rows.append(
                {
                    "run_id": f"{code}/r",
                    "condition": code,
                    "minute": k,
                    "moving_samples": 10,
                    "mean_speed_mps": v,
                    "mean_throttle_pct": (throttle or {}).get(code, speeds)[k] * 4,
                    "mean_brake_pct": 10 - v,
                    "distance_m": 100.0,
                    "collisions": k % 2,
                }
            )
    return units_of("minute", [], pd.DataFrame(rows))


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 → ×4, ×3, ×2, ×1 = 0.02, 0.03, 0.06, 0.04 → running max
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], abs=1e-12)
    assert holm([0.5, None, 0.9]) == pytest.approx([1.0, None, 1.0])  # capped at 1; None does not count


def test_cliffs_delta_from_u():
    u = stats.mannwhitneyu([1, 2, 3], [4, 5]).statistic
    assert cliffs_delta(u, 3, 2) == -1.0
    u = stats.mannwhitneyu([1, 3], [2]).statistic
    assert cliffs_delta(u, 2, 1) == 0.0
    u = stats.mannwhitneyu([2, 2], [2]).statistic  # ties count half
    assert cliffs_delta(u, 2, 1) == 0.0


def test_kruskal_and_pairwise_match_scipy_with_holm():
    data = {"DC": [4.0, 4.2, 4.1, 3.9], "DN": [5.0, 5.3, 4.8, 5.1, 5.2], "DR": [6.1, 5.9, 6.4]}
    frame = minutes(data)
    kw = {r["metric"]: r for r in kruskal_wallis(frame, list(data))}
    expected = stats.kruskal(*data.values())
    assert kw["speed"]["statistic"] == pytest.approx(expected.statistic, abs=1e-12)
    # 12 values: the chi-square p stays beside the exact permutation p of H (issue 23: at this n
    # the chi-square approximation is not the p; was p_value 0.00786, now 6 / 27,720)
    assert kw["speed"]["p_chi2"] == pytest.approx(expected.pvalue, abs=1e-12)
    exact = stats.permutation_test(
        list(data.values()),
        lambda *g: stats.kruskal(*g).statistic,
        permutation_type="independent",
        alternative="greater",
        n_resamples=np.inf,
    )
    assert kw["speed"]["test_method"] == "exact-permutation" and kw["speed"]["permutations"] == 27720
    assert kw["speed"]["p_value"] == pytest.approx(exact.pvalue, abs=1e-12) == 6 / 27720
    assert kw["speed"]["n"] == {"DC": 4, "DN": 5, "DR": 3}
    rows = [r for r in pairwise(frame, list(data), 0.05) if r["metric"] == "speed"]
    assert [(r["a"], r["b"]) for r in rows] == [("DC", "DN"), ("DC", "DR"), ("DN", "DR")]
    raw = [
        stats.mannwhitneyu(data[a], data[b], alternative="two-sided").pvalue
        for a, b in [("DC", "DN"), ("DC", "DR"), ("DN", "DR")]
    ]
    assert [r["p_value"] for r in rows] == pytest.approx(raw, abs=1e-12)
    assert [r["p_holm"] for r in rows] == pytest.approx(holm(raw), abs=1e-12)
    assert [r["cliffs_delta"] for r in rows] == [-1.0, -1.0, -1.0]
    assert rows[0]["median_a"] == pytest.approx(4.05) and rows[0]["median_b"] == pytest.approx(5.1)
    assert all(r["significant"] == (r["p_holm"] < 0.05) for r in rows)


def test_kruskal_with_identical_values_says_so():
    kw = kruskal_wallis(minutes({"DC": [1.0, 1.0], "DN": [1.0, 1.0]}), ["DC", "DN"])[0]
    assert kw["statistic"] is None and kw["p_value"] is None and kw["note"]


def test_separation_difference_welch_interval_and_rank():
    data = {
        "DC": [5.0, 5.2, 4.8, 5.1],
        "DR": [5.6, 5.4, 5.8, 5.5],
        "MC": [4.0, 4.1, 3.9, 4.2],
        "MR": [7.0, 7.3, 6.9, 7.1],
    }
    frame = minutes(data)
    rows = {(r["method"], r["metric"]): r for r in separation(frame, list(data), EvaluateSection())}
    d, m = rows[("demonstrations", "speed")], rows[("multi-alignment", "speed")]
    assert d["difference"] == pytest.approx(np.mean(data["DR"]) - np.mean(data["DC"]), abs=1e-12)
    assert m["difference"] == pytest.approx(np.mean(data["MR"]) - np.mean(data["MC"]), abs=1e-12)
    assert (m["rank"], d["rank"]) == (1, 2)
    assert ("feedback", "speed") not in rows  # no FC/FR runs
    oracle = stats.ttest_ind(data["DR"], data["DC"], equal_var=False)
    ci = oracle.confidence_interval(0.95)
    assert (d["ci_low"], d["ci_high"], d["df"]) == pytest.approx((ci.low, ci.high, oracle.df), abs=1e-10)
    assert d["interval_method"] == "welch-t" and d["interval_note"] is None
    # the binned minutes' rate is Σ collisions / Σ distance per km: 2 of 4 minutes × 100 m each
    binned = rows[("demonstrations", "collisions_per_km_binned_minutes")]
    assert binned["cautious"] == pytest.approx(2 / 400 * 1000) and binned["difference"] == pytest.approx(0.0)
    assert binned["unit"] == "minute"
    assert binned["interval_method"] == "ratio-t" and binned["ci_low"] < 0.0 < binned["ci_high"]


def conditions(speed: dict[str, float], throttle: dict[str, float]) -> list[dict]:
    return [
        {"condition": c, "mean_speed_mps": speed[c], "mean_throttle_pct": throttle[c], "mean_brake_pct": 5.0}
        for c in speed
    ]


def exact_rank_sum_p(x, y) -> float:
    """scipy's exact two-sided permutation p of the mid-rank sum of x (the Mann–Whitney oracle with ties)."""
    return stats.permutation_test(
        (x, y),
        lambda a, b: stats.rankdata(np.concatenate([a, b]))[: len(a)].sum(),
        permutation_type="independent",
        n_resamples=np.inf,
    ).pvalue


def test_style_check_mirrors_the_human_rule():
    frame = minutes(
        {
            "DN": [5.0, 5.1, 4.9, 5.0, 5.2, 4.8],
            "DR": [6.0, 6.1, 5.9, 6.2, 6.0, 5.8],
            "DC": [4.95, 5.05, 5.0, 4.9, 5.1, 5.0],
            "MR": [6.5, 6.6, 6.4, 6.7, 6.5, 6.6],
        },
        throttle={"DN": [5.0] * 6, "DR": [6.0] * 6, "DC": [5.0] * 6, "MR": [4.0] * 6},
    )
    pooled = conditions({"DN": 5.0, "DR": 6.0, "DC": 5.0, "MR": 6.55}, {"DN": 20.0, "DR": 24.0, "DC": 20.0, "MR": 16.0})
    checks = {r["condition"]: r for r in style_check(frame, pooled, EvaluateSection(style_test="mannwhitney"))}
    assert checks["DN"]["measured"] == "baseline" and checks["DN"]["agrees"] is None
    dr = checks["DR"]
    # tied values: the exact permutation p (issue 23; was scipy's asymptotic 0.00492, now 2 / 924)
    p = exact_rank_sum_p([6.0, 6.1, 5.9, 6.2, 6.0, 5.8], [5.0, 5.1, 4.9, 5.0, 5.2, 4.8])
    assert (dr["measured"], dr["agrees"], dr["baseline"]) == ("risky", True, "DN")
    assert dr["speed_dev_pct"] == pytest.approx(20.0) and dr["throttle_dev_pct"] == pytest.approx(20.0)
    assert dr["speed_p"] == pytest.approx(p, abs=1e-12)
    assert dr["reason"].startswith(f"speed +20.00 % vs DN (Mann–Whitney p = {p:.3g} < 0.05); throttle +20.00 % vs DN")
    dc = checks["DC"]
    assert (dc["measured"], dc["agrees"]) == ("not-distinguishable", False)
    # not significant, and the Welch interval of DC − DN lies within ± 5 % of DN's mean: equivalent
    assert dc["reason"].endswith(": not significant, and the interval lies within ± 5 % of DN")
    mr = checks["MR"]  # multi-alignment has no MN: DN is its baseline; faster but with less throttle
    assert (mr["baseline"], mr["measured"], mr["agrees"]) == ("DN", "not-distinguishable", False)
    tp = exact_rank_sum_p([16.0] * 6, [20.0] * 6)  # was the asymptotic 0.00126; now 2 / 924
    assert mr["throttle_p"] == pytest.approx(tp, abs=1e-12)
    assert mr["reason"].endswith(f"throttle -20.00 % vs DN (Mann–Whitney p = {tp:.3g} < 0.05), not above the baseline")
    ignore = {r["condition"]: r for r in style_check(frame, pooled, EvaluateSection(throttle_rule="ignore"))}
    assert ignore["MR"]["measured"] == "risky"
    z = {r["condition"]: r for r in style_check(frame, pooled, EvaluateSection(style_test="z"))}
    sd = np.std([5.0, 5.1, 4.9, 5.0, 5.2, 4.8], ddof=1)
    assert z["DR"]["speed_z"] == pytest.approx((6.0 - 5.0) / sd, abs=1e-12) and z["DR"]["measured"] == "risky"
    assert z["DC"]["speed_z"] == pytest.approx(0.0, abs=1e-12) and z["DC"]["measured"] == "not-distinguishable"
