"""Run-level inference (the default), checked against the libraries: Mann–Whitney on per-run
means against scipy, Holm against statsmodels' multipletests, the mixed model against statsmodels
called directly, the cluster bootstrap against a hand-computed case, the smallest reachable p
against scipy on complete separations; and the report's rate names and distance evidence."""

from __future__ import annotations

import itertools
import json
import math
import re
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from test_evaluate_support import hand_run

from conftest import PROCESSED, RAW
from mad_data.evaluate import EvaluateSection, load_options, run_evaluation
from mad_data.evaluate.compare import separation
from mad_data.evaluate.mixed import mixed_model
from mad_data.evaluate.units import units_of
from mad_data.report import build_report
from mad_data.stats import (
    cluster_bootstrap_means,
    cluster_bootstrap_ratio,
    holm,
    kruskal_min_p,
    mann_whitney,
    mann_whitney_min_p,
)

PER_RUN = {
    "speed": "mean_speed_mps",
    "throttle": "mean_throttle_pct",
    "brake": "mean_brake_pct",
    "collisions_per_km_study": "collisions_per_km_study",
}


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    options, config = load_options(None, RAW / "runs")
    out = tmp_path_factory.mktemp("runlevel") / "results"
    run_evaluation(RAW / "runs", out, options.model_copy(update={"bootstrap_samples": 500}), config_file=config)
    return out


def assert_pairwise_is_scipy_on_run_means(metrics: dict) -> int:
    """Every default pairwise row: n = the condition's scored runs, p = scipy's two-sided
    Mann–Whitney U on the per-run values (exact without ties). Returns the rows checked."""
    conditions = {c["condition"]: c for c in metrics["conditions"]}
    checked = 0
    for row in metrics["comparisons"]["pairwise"]:
        assert row["unit"] == "run"
        values = {}
        for side in ("a", "b"):
            code = row[side]
            runs = [r for r in metrics["runs"] if r["condition"] == code and r["status"] != "failed"]
            assert row[f"n_{side}"] == conditions[code]["n_scored"] == len(runs)
            values[side] = [r[PER_RUN[row["metric"]]] for r in runs]
        x, y = values["a"], values["b"]
        ties = len(set(x + y)) < len(x + y)
        expected = stats.mannwhitneyu(x, y, alternative="two-sided", method="exact" if not ties else "asymptotic")
        if ties:  # issue 23: with ties the exact permutation distribution, not the normal approximation
            oracle = stats.permutation_test(
                (x, y),
                lambda a, b: stats.rankdata(np.concatenate([a, b]))[: len(a)].sum(),
                permutation_type="independent",
                n_resamples=np.inf,
            )
            assert row["test_method"] == "exact-permutation"
            assert row["p_value"] == pytest.approx(float(oracle.pvalue), abs=1e-12)
        else:
            assert row["test_method"] == "exact"
            assert row["p_value"] == pytest.approx(float(expected.pvalue), abs=1e-12)
        assert row["u_statistic"] == pytest.approx(float(expected.statistic), abs=1e-12)
        checked += 1
    return checked


def test_default_pairwise_on_the_sample_is_scipy_on_per_run_means(sample):
    metrics = json.loads((sample / "metrics.json").read_text())
    assert metrics["comparisons"]["unit"] == "run"
    assert assert_pairwise_is_scipy_on_run_means(metrics) == 28 * 4
    rows = {(r["metric"], r["a"], r["b"]): r for r in metrics["comparisons"]["pairwise"]}
    dc_dn = rows[("speed", "DC", "DN")]  # 3 runs against 3: the exact test cannot go below 2 / C(6, 3) = 0.1
    assert (dc_dn["n_a"], dc_dn["n_b"], dc_dn["p_min"], dc_dn["p_holm_min"]) == (3, 3, 0.1, 1.0)
    assert dc_dn["reachable"] is False and "no p below 0.1 is possible" in dc_dn["note"]
    assert rows[("speed", "DC", "FC")]["p_min"] == pytest.approx(0.2)  # FC has 2 scored runs: 2 / C(5, 2)
    assert not any(r["significant"] for r in metrics["comparisons"]["pairwise"])


def test_default_pairwise_on_hand_framework_runs_is_scipy_on_per_run_means(tmp_path):
    """Framework-format runs written here: four runs of DC and five of DR whose speeds differ."""
    base = [0.0, 36.0, 72.0, 0.0, 18.0, 54.0]
    for code, count, scale in (("DC", 4, 1.0), ("DR", 5, 1.3)):
        for k in range(count):
            speeds = [v * (scale + 0.02 * k) for v in base]
            canbus = "timestamp,speed,throttle,brake\n" + "".join(
                f"{1000 + i}.0,{v:.3f},{0.1 + 0.05 * k:.2f},0.1\n" for i, v in enumerate(speeds)
            )
            hand_run(tmp_path / "runs", f"{code}/run-{k}", canbus=canbus)
    result = run_evaluation(tmp_path / "runs", tmp_path / "out", EvaluateSection(figures=False))
    metrics = json.loads((result.out_dir / "metrics.json").read_text())
    assert assert_pairwise_is_scipy_on_run_means(metrics) == 4
    speed = next(r for r in metrics["comparisons"]["pairwise"] if r["metric"] == "speed")
    assert (speed["n_a"], speed["n_b"], speed["test_method"]) == (4, 5, "exact")
    assert speed["p_min"] == pytest.approx(2 / math.comb(9, 4), abs=1e-15)
    kw = next(k for k in metrics["comparisons"]["kruskal_wallis"] if k["metric"] == "speed")
    assert kw["n"] == {"DC": 4, "DR": 5}


def test_mann_whitney_method_and_the_smallest_reachable_p():
    exact = mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.5])
    assert (exact.method, exact.p_value, exact.p_min) == ("exact", pytest.approx(0.1), pytest.approx(0.1))
    # with ties: the exact permutation p of the mid-rank sum (issue 23; was the asymptotic 0.164,
    # below what any split of these values can give): 1 and two of the three 2s is the most
    # extreme split, 3 of the 20, two-sided 0.3, and it is also the floor
    tied = mann_whitney([1.0, 2.0, 2.0], [2.0, 5.0, 6.0])
    assert tied.method == "exact-permutation" and tied.permutations == 20
    assert tied.p_value == pytest.approx(0.3, abs=1e-12) and tied.p_min == pytest.approx(0.3, abs=1e-12)
    for n_a, n_b in ((2, 2), (3, 3), (3, 5), (6, 7)):
        low, high = np.arange(n_a), np.arange(n_a, n_a + n_b)
        separated = stats.mannwhitneyu(low, high, alternative="two-sided", method="exact").pvalue
        assert mann_whitney_min_p(n_a, n_b, "exact") == pytest.approx(separated, abs=1e-12)
        assert mann_whitney_min_p(n_a, n_b, "exact") == pytest.approx(min(1.0, 2 / math.comb(n_a + n_b, n_a)))


def test_kruskal_smallest_p_is_the_best_complete_separation():
    for sizes in ((3, 3, 3), (2, 3, 4), (3, 3, 3, 3, 2, 3, 3, 3)):
        best = 1.0
        for order in set(itertools.permutations(sizes)):
            start, groups = 0, []
            for n in order:
                groups.append(np.arange(start, start + n, dtype=float))
                start += n
            best = min(best, stats.kruskal(*groups).pvalue)
        assert kruskal_min_p(list(sizes)) == pytest.approx(best, rel=1e-12)


def test_holm_agrees_with_statsmodels_multipletests():
    from statsmodels.stats.multitest import multipletests

    rng = np.random.default_rng(3)
    for size in (1, 4, 28):
        p = list(rng.uniform(0, 0.2, size))
        assert holm(p) == pytest.approx(list(multipletests(p, method="holm")[1]), abs=1e-15)


def test_cluster_bootstrap_resamples_whole_runs_by_hand():
    """Two runs, rate (collisions, metres) = (1, 100) and (3, 100): a resample of two runs is
    {a, a}, {a, b}, {b, a} or {b, b}, pooled rate 10, 20, 20 or 30 per km, with probability ¼, ½,
    ¼; the mean of two run means 1 and 5 is 1, 3 or 5 likewise. A minute bootstrap would give
    other values."""
    rng = np.random.default_rng(11)
    rates = cluster_bootstrap_ratio(np.array([1.0, 3.0]), np.array([100.0, 100.0]), 20000, rng, scale=1000.0)
    values, counts = np.unique(np.round(rates, 9), return_counts=True)
    assert list(values) == [10.0, 20.0, 30.0]
    assert counts / counts.sum() == pytest.approx([0.25, 0.5, 0.25], abs=0.015)
    means = cluster_bootstrap_means(np.array([1.0, 5.0]), 20000, np.random.default_rng(12))
    values, counts = np.unique(means, return_counts=True)
    assert list(values) == [1.0, 3.0, 5.0]
    assert counts / counts.sum() == pytest.approx([0.25, 0.5, 0.25], abs=0.015)


def test_separation_at_run_level_is_welch_on_the_runs_means():
    """DC runs of mean speed 4 and 6 (their minutes as many as they like), DR runs 7 and 9: the
    difference is 8 − 5 = 3 with Welch's interval on the two runs a side (df 2); the rate's by
    ratio-t, by hand."""

    def run(code, k, speed, collisions, to_last):
        return {
            "run_id": f"{code}/{k}",
            "condition": code,
            "status": "ok",
            "mean_speed_mps": speed,
            "mean_throttle_pct": speed,
            "mean_brake_pct": 1.0,
            "collisions": collisions,
            "collisions_per_m_study": collisions / to_last,
            "study_rate_denominator_m": to_last,
        }

    runs = [run("DC", 0, 4.0, 1, 100.0), run("DC", 1, 6.0, 1, 100.0), run("DR", 0, 7.0, 2, 100.0)]
    runs.append(run("DR", 1, 9.0, 4, 100.0))
    units = units_of("run", runs, pd.DataFrame())
    rows = {r["metric"]: r for r in separation(units, ["DC", "DR"], EvaluateSection())}
    speed = rows["speed"]
    # 2 vs 2 runs: Satterthwaite's df 2 moved 40 % towards Welch's 1947 df 4 (mad_data.intervals.two_run_df)
    assert (speed["difference"], speed["n_cautious"], speed["interval_method"]) == (3.0, 2, "welch-t (2-run df)")
    assert speed["df"] == pytest.approx(2.8, abs=1e-12)
    half = stats.t.ppf(0.975, 2.8) * np.sqrt(2.0 / 2 + 2.0 / 2)
    assert (speed["ci_low"], speed["ci_high"]) == pytest.approx((3.0 - half, 3.0 + half), abs=1e-12)
    rate = rows["collisions_per_km_study"]  # pooled: 6 / 200 m − 2 / 200 m, per km
    assert rate["difference"] == pytest.approx(30.0 - 10.0)
    # per-km rates: DR 20, 40 over 0.1 km each (pooled 30), DC 10, 10 (pooled 10); linearised
    # variances n/(n−1) Σ (y − R e)² / (Σ e)²: DR 2·(1² + 1²)/0.2² = 100, DC 0
    assert (rate["interval_method"], rate["df"]) == ("ratio-t (2-run df)", pytest.approx(1.0))
    half = stats.t.ppf(0.975, 1) * 10.0
    assert (rate["ci_low"], rate["ci_high"]) == pytest.approx((20.0 - half, 20.0 + half), abs=1e-9)


def minute_frame() -> pd.DataFrame:
    rng = np.random.default_rng(5)
    rows = []
    for code, level in (("DC", 5.0), ("DN", 6.0), ("DR", 7.5)):
        for k in range(4):
            offset = rng.normal(0, 0.6)  # the run's own level: minutes of a run cluster
            for minute in range(6):
                rows.append(
                    {
                        "run_id": f"{code}/run-{k}",
                        "condition": code,
                        "minute": minute,
                        "moving_samples": 50,
                        "mean_speed_mps": level + offset + rng.normal(0, 0.3),
                        "mean_throttle_pct": 20.0 + rng.normal(0, 1),
                        "mean_brake_pct": 5.0 + rng.normal(0, 1),
                    }
                )
    return pd.DataFrame(rows)


def test_mixed_model_agrees_with_statsmodels_called_directly():
    import statsmodels.formula.api as smf

    frame = minute_frame()
    ours = mixed_model(frame, "speed", "condition", 0.95)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        direct = smf.mixedlm("mean_speed_mps ~ C(condition)", frame, groups=frame["run_id"]).fit(
            reml=True, method=["powell", "lbfgs"]
        )
    names = ["Intercept", "C(condition)[T.DN]", "C(condition)[T.DR]"]
    effects = {e["term"]: e for e in ours["effects"]}
    assert list(effects) == ["Intercept", "condition[T.DN]", "condition[T.DR]"]
    # statsmodels tests with z; ours with t on the between-within df, 12 runs − 3 conditions = 9,
    # so the p and the interval are statsmodels' estimate and se read on t(9)
    q = stats.t.ppf(0.975, 9)
    for term, name in zip(effects, names, strict=True):
        estimate, se = direct.fe_params[name], direct.bse_fe[name]
        assert effects[term]["estimate"] == pytest.approx(estimate, rel=1e-6)
        assert effects[term]["se"] == pytest.approx(se, rel=1e-5)
        assert effects[term]["df"] == 9.0
        assert effects[term]["p_value"] == pytest.approx(2 * stats.t.sf(abs(estimate / se), 9), rel=1e-3, abs=1e-12)
        assert effects[term]["ci_low"] == pytest.approx(estimate - q * se, rel=1e-5, abs=1e-5 * se)
    var_run, scale = float(direct.cov_re.iloc[0, 0]), float(direct.scale)
    assert ours["icc"] == pytest.approx(var_run / (var_run + scale), rel=1e-5)
    assert (ours["n_minutes"], ours["n_runs"], ours["reference"]) == (72, 12, "DC")
    assert 0.3 < ours["icc"] < 1.0  # the runs' offsets (sd 0.6) dominate the minutes' noise (sd 0.3)


def test_mixed_model_method_style_drops_the_empty_cell():
    frame = minute_frame()
    extra = frame[frame["condition"] == "DR"].assign(
        condition="MR", run_id=lambda f: "MR/" + f["run_id"].str.split("/").str[1]
    )
    model = mixed_model(pd.concat([frame, extra], ignore_index=True), "speed", "method_style", 0.95)
    terms = [e["term"] for e in model["effects"]]
    # no MC, MN: multi-alignment × not-aligned has no cell, so its product is left out
    assert terms == [
        "Intercept",
        "method[T.multi-alignment]",
        "style[T.not-aligned]",
        "style[T.risky]",
    ]
    assert model["reference"] == "demonstrations, cautious"


def test_mixed_model_says_why_it_has_no_fit():
    frame = minute_frame()
    one_each = frame[frame["run_id"].str.endswith("run-0")]
    model = mixed_model(one_each, "speed", "condition", 0.95)
    assert model["effects"] == [] and "confounded" in model["note"]


def test_report_names_every_rate_and_shows_driving_time_and_both_distances(sample, tmp_path):
    report = build_report(PROCESSED, sample, None, tmp_path / "report")
    text = (report.out_dir / "index.md").read_text(encoding="utf-8")
    definition = r"(up to the last collision|whole run's distance|whole per-minute bins)"
    for match in re.finditer(r"collisions? per (km|kilometre)", text, flags=re.IGNORECASE):  # the bare phrase
        assert re.search(definition, text[match.start() : match.start() + 200]), text[match.start() :][:200]
    names = set(re.findall(r"collisions_per_km_\w+", text))
    assert {"collisions_per_km_study", "collisions_per_km_whole_run"} <= names
    for name in names:  # every rate name is defined where the report first uses it in prose
        assert re.search(re.escape(name) + r"[ :,(]+[^.]*?" + definition, text), name
    data = json.loads((report.out_dir / "report.json").read_text(encoding="utf-8"))["sections"]["evaluation"]
    tables = data["tables"]
    driving = {r["condition"]: r for r in tables["evaluation_driving"]["rows"]}
    metrics = json.loads((sample / "metrics.json").read_text())
    dc = next(c for c in metrics["conditions"] if c["condition"] == "DC")
    assert driving["DC"]["time_base_minutes"] == pytest.approx(dc["duration_s"] / 60, abs=1e-12)
    assert driving["DC"]["wall_hours"] == pytest.approx(dc["wall_duration_s"] / 3600, abs=1e-12)
    assert driving["DC"]["distance_waypoints_km"] == pytest.approx(dc["distance_waypoints_m"] / 1000, abs=1e-12)
    assert driving["all"]["n_scored"] == 23
    sources = {r["condition"]: r for r in tables["evaluation_distance_sources"]["rows"]}
    assert sources["DC"]["collisions_per_km_study_by_waypoints"] == dc["collisions_per_km_study_by_waypoints"]
    assert sources["DC"]["distance_diff_pct"] == pytest.approx(
        (dc["distance_waypoints_m"] / dc["distance_speed_m"] - 1) * 100, abs=1e-9
    )
    assert len(tables["evaluation_distance_runs"]["rows"]) == 23
    assert {"per_minute_throttle", "per_minute_brake", "coach_judgements", "guideline_growth"} <= set(report.figures)


def test_the_vectorised_reml_fit_is_statsmodels_optimum_or_better_on_unbalanced_runs():
    from statsmodels.regression.mixed_linear_model import MixedLM, MixedLMParams

    from mad_data.evaluate.mixed import design, fit_random_intercept

    rng = np.random.default_rng(11)
    rows = []
    for code, level in (("DC", 5.0), ("DN", 6.0), ("DR", 7.5), ("FC", 5.5)):
        for k in range(7):
            offset = rng.normal(0, 0.4)
            for _minute in range(int(rng.integers(1, 9))):  # runs of 1 to 8 whole minutes
                rows.append({"run_id": f"{code}/r{k}", "condition": code, "y": level + offset + rng.normal(0, 0.5)})
    frame = pd.DataFrame(rows).sort_values("run_id", kind="mergesort").reset_index(drop=True)
    exog, names, _ = design(frame, "condition")
    ours = fit_random_intercept(frame["y"].to_numpy(), exog, frame["run_id"].to_numpy())
    model = MixedLM(frame["y"].to_numpy(), pd.DataFrame(exog, columns=names), groups=frame["run_id"].to_numpy())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        direct = model.fit(reml=True, method=["powell", "lbfgs"])
        at_ours = model.loglike(
            MixedLMParams.from_components(fe_params=ours.fe_params, cov_re=np.array([[ours.var_run / ours.scale]])),
            profile_fe=True,
        )
    assert at_ours >= direct.llf - 1e-9  # statsmodels' own likelihood: our optimum is no worse
    assert ours.fe_params == pytest.approx(np.asarray(direct.fe_params), rel=1e-5)
    assert ours.var_run == pytest.approx(float(direct.cov_re.iloc[0, 0]), rel=1e-3)
    assert ours.scale == pytest.approx(float(direct.scale), rel=1e-4)
    # standard errors from (Xᵀ V⁻¹ X)⁻¹ (lme4's and nlme's); statsmodels inverts the full Hessian
    assert ours.bse_fe == pytest.approx(np.asarray(direct.bse_fe), rel=5e-3)


def test_the_mixed_model_fits_a_fleet_of_runs():
    rng = np.random.default_rng(3)
    runs = 20_000
    condition = np.repeat(np.array(["DC", "DN", "DR", "FC"]), runs // 4)
    offset = rng.normal(0, 0.5, runs)
    frame = pd.DataFrame(
        {
            "run_id": np.repeat([f"r{i:05d}" for i in range(runs)], 3),
            "condition": np.repeat(condition, 3),
            "minute": np.tile([0, 1, 2], runs),
            "moving_samples": 50,
            "mean_speed_mps": np.repeat(offset, 3) + rng.normal(0, 0.5, 3 * runs) + 6.0,
        }
    )
    model = mixed_model(frame, "speed", "condition", 0.95)
    assert model["n_runs"] == runs and model["converged"]
    assert model["icc"] == pytest.approx(0.5, abs=0.02)  # equal run and minute variances
    assert model["effects"][1]["estimate"] == pytest.approx(0.0, abs=0.05)
