"""The paper's claims as planned contrasts, and the style check that says "undetermined" where the
data cannot decide. Oracles: scipy's Welch t test, statsmodels' power solver, a hand-written
Satterthwaite computation and a Monte Carlo of the interval's coverage."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from statsmodels.stats.power import TTestIndPower

from mad_data.evaluate import EvaluateSection
from mad_data.evaluate.compare import style_check
from mad_data.evaluate.contrasts import effect_versus, linear_contrast, mde, planned_contrasts, welch_arrays
from mad_data.evaluate.units import units_of


@pytest.mark.parametrize("sizes", [(2, 2), (2, 3), (3, 3), (3, 5), (5, 5)])
def test_two_groups_are_scipys_welch_t_to_1e10(sizes):
    rng = np.random.default_rng(sum(sizes))
    for _ in range(5):
        x = rng.normal(6.0, rng.uniform(0.1, 2.0), sizes[0])
        y = rng.normal(5.0, rng.uniform(0.1, 2.0), sizes[1])
        fit = linear_contrast([x, y], [1.0, -1.0], 0.95)
        oracle = stats.ttest_ind(x, y, equal_var=False)
        interval = oracle.confidence_interval(0.95)
        assert fit.p_value == pytest.approx(oracle.pvalue, abs=1e-10)
        assert fit.t == pytest.approx(oracle.statistic, abs=1e-10)
        assert fit.df == pytest.approx(oracle.df, abs=1e-10)
        assert (fit.ci_low, fit.ci_high) == pytest.approx((interval.low, interval.high), abs=1e-10)
        assert fit.estimate == pytest.approx(x.mean() - y.mean(), abs=1e-12)


def test_four_group_contrast_by_hand():
    # (MR − MC) − (DR − DC) of four groups with 3, 3, 2, 3 values, written out term by term
    groups = {
        "MR": [7.1, 7.5, 6.9],
        "MC": [3.9, 4.4, 4.1],
        "DR": [6.6, 6.2],
        "DC": [5.5, 5.2, 5.9],
    }
    weights = {"MR": 1.0, "MC": -1.0, "DR": -1.0, "DC": 1.0}
    estimate, terms = 0.0, {}
    for code, values in groups.items():
        n = len(values)
        mean = sum(values) / n
        variance = sum((v - mean) ** 2 for v in values) / (n - 1)
        estimate += weights[code] * mean
        terms[code] = (weights[code] ** 2 * variance / n, n)
    se2 = sum(t for t, _ in terms.values())
    df = se2**2 / sum(t**2 / (n - 1) for t, n in terms.values())
    t = estimate / se2**0.5
    fit = linear_contrast([np.array(v) for v in groups.values()], list(weights.values()), 0.9)
    assert fit.estimate == pytest.approx(estimate, abs=1e-12) and fit.se == pytest.approx(se2**0.5, abs=1e-12)
    assert fit.df == pytest.approx(df, abs=1e-10) and fit.t == pytest.approx(t, abs=1e-10)
    assert fit.p_value == pytest.approx(2 * stats.t.sf(abs(t), df), abs=1e-12)
    half = stats.t.ppf(0.95, df) * se2**0.5
    assert (fit.ci_low, fit.ci_high) == pytest.approx((estimate - half, estimate + half), abs=1e-10)
    # Satterthwaite's df lies between the smallest group's n − 1 and the pooled df
    assert 1 <= fit.df <= sum(len(v) for v in groups.values()) - 4


@pytest.mark.parametrize("sds", [(0.5, 1.0, 2.0, 4.0), (1.0, 1.0, 1.0, 1.0)])
def test_interaction_interval_covers_at_three_runs_a_condition(sds):
    # 20 000 studies of 4 conditions × 3 runs, the true interaction 0: the Welch interval covers
    # within 2 points of 95 % (MC standard error 0.15 points); the normal shortcut does not
    rng = np.random.default_rng(23)
    draws = rng.normal(0.0, 1.0, (20000, 4, 3)) * np.array(sds)[None, :, None]
    estimate, se, df = welch_arrays(draws.mean(-1), draws.var(-1, ddof=1), np.full(4, 3), [1, -1, -1, 1])
    covered = np.abs(estimate) <= stats.t.ppf(0.975, df) * se
    assert 0.93 <= covered.mean() <= 0.97
    assert (np.abs(estimate) <= 1.96 * se).mean() < 0.92


@pytest.mark.parametrize("n", [3, 5, 10])
def test_mde_is_statsmodels_power_solution_for_equal_groups(n):
    deviations = np.linspace(-1.0, 1.0, n)
    x, y = 6.0 + deviations, 5.0 + deviations  # equal sample sds: Welch df = 2n − 2, se = s √(2/n)
    fit = linear_contrast([x, y], [1.0, -1.0], 0.95)
    assert fit.df == pytest.approx(2 * n - 2, abs=1e-9)
    effect_size = TTestIndPower().solve_power(nobs1=n, alpha=0.05, power=0.8, ratio=1.0)
    sd = np.std(x, ddof=1)
    assert mde(fit.se, fit.df, 0.05) / sd == pytest.approx(effect_size, abs=1e-3)
    # and the design has that power at its MDE, by the noncentral t
    assert TTestIndPower().power(effect_size=mde(fit.se, fit.df, 0.05) / sd, nobs1=n, alpha=0.05) == pytest.approx(
        0.8, abs=1e-6
    )


def test_effect_versus_gives_percent_of_the_baseline():
    out = effect_versus(np.array([5.5, 5.9, 5.7]), np.array([5.0, 5.2, 4.8]), 0.05)
    assert out["effect"] == pytest.approx(0.7) and out["effect_pct"] == pytest.approx(14.0)
    assert out["mde_pct"] == pytest.approx(out["mde"] / 5.0 * 100)
    assert effect_versus(np.array([5.0]), np.array([5.0, 5.2]), 0.05)["ci_low"] is None  # one run: no variance


def run_units(values: dict[str, list[tuple[float, float, float]]]):
    """Runs of (speed, throttle, brake) per condition; one collision per 500 m in every run."""
    runs = [
        {
            "run_id": f"{code}/run-{k:02d}",
            "condition": code,
            "status": "ok",
            "mean_speed_mps": s,
            "mean_throttle_pct": t,
            "mean_brake_pct": b,
            "collisions": 1,
            "collisions_per_m_study": 1 / 500,
            "study_rate_denominator_m": 500.0,
            "collisions_per_km_study": 2.0 + 0.01 * k + 0.1 * s,
        }
        for code, rows in values.items()
        for k, (s, t, b) in enumerate(rows)
    ]
    return runs, units_of("run", runs, pd.DataFrame())


def separated(gap: dict[str, float], spread: float = 0.1):
    """Three runs a condition; risky − cautious = gap[method] on every metric (brake: −gap)."""
    values = {"DN": [(5.0 + d, 20 + d, 10 - d) for d in (-spread, 0, spread)]}
    for method, g in gap.items():
        for style, sign in (("C", -0.5), ("R", 0.5)):
            values[method + style] = [
                (5.0 + sign * g + d, 20 + sign * g + d, 10 - sign * g - 0.7 * d)
                for d in (-spread, 0.3 * spread, spread)
            ]
    return values


def test_planned_contrasts_support_the_claim_when_the_separations_are_ordered():
    _, units = run_units(separated({"D": 1.0, "F": 2.0, "M": 3.0}))
    codes = ["DC", "DN", "DR", "FC", "FR", "MC", "MR"]
    result = planned_contrasts(units, codes, 0.05, 0.95)
    speed = {r["contrast"]: r for r in result["contrasts"] if r["metric"] == "speed"}
    assert list(speed) == [
        "MR − MC",
        "FR − FC",
        "DR − DC",
        "(MR − MC) − (FR − FC)",
        "(MR − MC) − (DR − DC)",
        "(FR − FC) − (DR − DC)",
    ]
    assert speed["(MR − MC) − (DR − DC)"]["estimate"] == pytest.approx(2.0)
    assert speed["(MR − MC) − (DR − DC)"]["weights"] == {"MR": 1.0, "MC": -1.0, "DR": -1.0, "DC": 1.0}
    # brake falls with risk: its contrasts are signed so that + is the expected direction
    brake = {r["contrast"]: r for r in result["contrasts"] if r["metric"] == "brake"}
    assert brake["−[MR − MC]"]["estimate"] == pytest.approx(3.0) and brake["−[MR − MC]"]["expected_sign"] == -1
    # Holm over the six of a metric, by statsmodels' definition
    from statsmodels.stats.multitest import multipletests

    raw = [r["p_value"] for r in speed.values()]
    assert [r["p_holm"] for r in speed.values()] == pytest.approx(list(multipletests(raw, method="holm")[1]))
    claims = {c["metric"]: c for c in result["claims"]}
    assert {m: c["verdict"] for m, c in claims.items()} == {
        "speed": "supported",
        "throttle": "supported",
        "brake": "supported",
        "collisions_per_km_study": "supported",
    }
    assert result["verdict"] == "supported"


def test_planned_contrasts_refute_or_cannot_decide():
    _, units = run_units(separated({"D": 3.0, "F": 2.0, "M": 1.0}))  # the other way round
    codes = ["DC", "DN", "DR", "FC", "FR", "MC", "MR"]
    result = planned_contrasts(units, codes, 0.05, 0.95)
    speed = next(c for c in result["claims"] if c["metric"] == "speed")
    assert speed["verdict"] == "refuted" and speed["reason"].startswith("a method's separation is significantly")
    assert result["verdict"] == "refuted"
    # separations that differ by 0.1 with a run-to-run spread of 1: nothing can be decided
    _, units = run_units(separated({"D": 1.0, "F": 1.05, "M": 1.1}, spread=1.0))
    result = planned_contrasts(units, codes, 0.05, 0.95)
    assert {c["verdict"] for c in result["claims"]} == {"undetermined"} and result["verdict"] == "undetermined"
    interactions = [r for r in result["contrasts"] if r["kind"] == "interaction"]
    assert {r["finding"] for r in interactions} == {"undetermined"}
    assert all(r["ci_low"] < 0 < r["ci_high"] for r in interactions)
    # without feedback's runs the claim cannot be tested at all
    result = planned_contrasts(units, ["DC", "DN", "DR", "MC", "MR"], 0.05, 0.95)
    assert result["claims"][0]["reason"] == "the claim needs all three methods with cautious and risky conditions"
    # a condition with one run has no variance: its contrasts say so
    values = separated({"D": 1.0, "F": 2.0, "M": 3.0})
    values["FC"] = values["FC"][:1]
    _, units = run_units(values)
    rows = planned_contrasts(units, codes, 0.05, 0.95)["contrasts"]
    fr = next(r for r in rows if r["metric"] == "speed" and r["contrast"] == "FR − FC")
    assert (fr["p_value"], fr["finding"], fr["note"]) == (
        None,
        "undetermined",
        "fewer than 2 runs in FC: no variance to test with",
    )


def pooled(runs):
    frame = pd.DataFrame(runs)
    means = frame.groupby("condition")[["mean_speed_mps", "mean_throttle_pct", "mean_brake_pct"]].mean()
    return [{"condition": code, **row.to_dict()} for code, row in means.iterrows()]


def test_style_check_says_undetermined_where_three_runs_cannot_decide():
    values = {
        "DN": [(5.0, 20.0, 10.0), (5.6, 21.0, 9.0), (4.4, 19.0, 11.0)],
        "DR": [(5.4, 21.0, 9.0), (6.2, 22.0, 8.0), (4.9, 20.0, 10.0)],  # +0.5 m/s, spread 0.6: cannot decide
        "DC": [(4.99, 19.0, 10.0), (5.01, 18.8, 10.0), (5.0, 19.2, 10.0)],
        "MR": [(7.5, 25.0, 8.0), (7.6, 25.5, 8.0), (7.4, 24.5, 8.0)],
        "MC": [(2.9, 15.0, 12.0), (3.0, 15.5, 12.0), (3.1, 14.5, 12.0)],
    }
    runs, units = run_units(values)
    checks = {r["condition"]: r for r in style_check(units, pooled(runs), EvaluateSection())}
    dr = checks["DR"]
    assert (dr["measured"], dr["agrees"], dr["test"]) == ("undetermined", None, "welch")
    oracle = stats.ttest_ind([5.4, 6.2, 4.9], [5.0, 5.6, 4.4], equal_var=False)
    interval = oracle.confidence_interval(0.95)
    assert dr["speed_p"] == pytest.approx(oracle.pvalue, abs=1e-10)
    assert (dr["speed_ci_low"], dr["speed_ci_high"]) == pytest.approx((interval.low, interval.high), abs=1e-10)
    assert dr["speed_effect"] == pytest.approx(0.5) and dr["speed_effect_pct"] == pytest.approx(10.0)
    assert dr["speed_mde"] > dr["speed_effect"] and dr["margin_pct"] == 5.0
    assert dr["reason"].endswith("but the interval reaches beyond ± 5 % of DN: the data cannot decide")
    assert "smallest effect detectable at 80 % power" in dr["reason"]
    # DC's speed differs from DN's by 0.0: not significant, but the interval ([−1.5, 1.5]) reaches
    # beyond ± 5 %: with DN's spread 3 runs cannot show equivalence either
    assert (checks["DC"]["measured"], checks["DC"]["agrees"]) == ("undetermined", None)
    assert (checks["MR"]["measured"], checks["MR"]["agrees"]) == ("risky", True)
    assert (checks["MC"]["measured"], checks["MC"]["agrees"]) == ("cautious", True)
    # a wider margin makes DC's equivalence a verdict: not distinguishable (it was meant cautious)
    wide = {r["condition"]: r for r in style_check(units, pooled(runs), EvaluateSection(style_margin_pct=40.0))}
    assert (wide["DC"]["measured"], wide["DC"]["agrees"]) == ("not-distinguishable", False)
    assert wide["DC"]["reason"].endswith("not significant, and the interval lies within ± 40 % of DN")
    # the Mann–Whitney option: 3 vs 3 cannot reach alpha, and that no longer reads as "no difference"
    mw = {r["condition"]: r for r in style_check(units, pooled(runs), EvaluateSection(style_test="mannwhitney"))}
    assert (mw["MR"]["measured"], mw["MR"]["agrees"], mw["MR"]["p_min"]) == ("undetermined", None, 0.1)
    assert "no p below 0.1 is possible): not significant; difference +2.5 [" in mw["MR"]["reason"]


def test_style_check_keeps_the_throttle_rule():
    values = {
        "DN": [(5.0, 20.0, 10.0), (5.1, 20.5, 10.0), (4.9, 19.5, 10.0)],
        # faster, but throttle below the baseline
        "MR": [(6.5, 18.0, 8.0), (6.6, 18.2, 8.0), (6.4, 17.8, 8.0)],
        # faster, throttle a little above, within noise
        "DR": [(6.0, 20.0, 9.0), (6.1, 22.0, 9.0), (5.9, 19.6, 9.0)],
    }
    runs, units = run_units(values)

    def run(rule):
        return {r["condition"]: r for r in style_check(units, pooled(runs), EvaluateSection(throttle_rule=rule))}

    above = run("above_mean")
    assert (above["MR"]["measured"], above["MR"]["agrees"]) == ("not-distinguishable", False)
    assert above["MR"]["reason"].endswith("not above the baseline")
    assert above["DR"]["measured"] == "risky"
    significant = run("significant")
    assert (significant["DR"]["measured"], significant["DR"]["agrees"]) == ("undetermined", None)
    assert significant["DR"]["reason"].endswith(
        "throttle: not significant, but the interval reaches beyond ± 5 % of DN: the data cannot decide"
    )
    ignore = run("ignore")
    assert (ignore["MR"]["measured"], ignore["DR"]["measured"]) == ("risky", "risky")


def test_the_report_shows_the_claim_and_the_primary_family_before_the_pairs(tmp_path):
    from mad_data.evaluate import load_options, run_evaluation
    from mad_data.report.document import Formats, Paragraph, Section, Table
    from mad_data.report.evaluation_comparisons import comparison_blocks
    from mad_data.sample.runs import write_runs

    runs = tmp_path / "runs"
    write_runs(runs)
    options = load_options(None, runs)[0].model_copy(update={"figures": False, "mixed_model": "none"})
    comparisons = run_evaluation(runs, tmp_path / "out", options).metrics.comparisons
    section = Section("evaluation", "Evaluation")
    comparison_blocks(section, comparisons, Formats(), 0.05)
    names = [b.name for b in section.blocks if isinstance(b, Table)]
    assert (
        names.index("evaluation_contrasts")
        < names.index("evaluation_kruskal_wallis")
        < names.index("evaluation_pairwise")
    )
    assert ("heading", "Planned contrasts: the paper's claim") in section.blocks
    texts = [b.text for b in section.blocks if isinstance(b, Paragraph)]
    claim = next(t for t in texts if t.startswith("The paper claims"))
    assert (
        "Overall, the data cannot decide (undetermined); per metric: speed: supported; throttle: supported; " in claim
    )
    assert any(t.startswith("brake: undetermined — not every difference of separations reaches alpha") for t in texts)
    table = next(b for b in section.blocks if isinstance(b, Table) and b.name == "evaluation_contrasts")
    assert len(table.rows) == 24 and table.rows[0][:2] == ["speed", "MR − MC"]
    style = next(b for b in section.blocks if isinstance(b, Table) and b.name == "evaluation_style_check")
    assert "but the interval reaches beyond ± 5 % of the baseline" in style.caption
    assert {r[0]: r[3] for r in style.rows}["DR"] == "undetermined"
