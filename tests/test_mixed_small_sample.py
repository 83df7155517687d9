"""The mixed model at the run counts real studies have (issue 23, point 3): t on the
between-within df, not the normal z; Holm over a metric's contrasts; a flagged boundary fit.
Oracles: statsmodels OLS on the run means (the one-way ANOVA of the same contrast) and
statsmodels' Holm; the bundled sample's evaluation for the numbers the issue quotes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from scipy import stats
from statsmodels.stats.multitest import multipletests

from conftest import RAW
from mad_data.evaluate import load_options, run_evaluation
from mad_data.evaluate.mixed import between_within_df, design, fit_random_intercept, mixed_model
from mad_data.evaluate.models import Comparisons
from mad_data.report.document import Section
from mad_data.report.evaluation_comparisons import mixed_blocks

CODES = ("DC", "DN", "DR", "FC")


def balanced(run_sd: float, minute_sd: float, runs: int = 3, minutes: int = 4, seed: int = 7) -> pd.DataFrame:
    """Equal minutes per run, ``runs`` runs a condition, condition levels 5, 6, 7.5, 5.5."""
    rng = np.random.default_rng(seed)
    rows = []
    for code, level in zip(CODES, (5.0, 6.0, 7.5, 5.5), strict=True):
        for k in range(runs):
            offset = rng.normal(0, run_sd)
            for minute in range(minutes):
                rows.append(
                    {
                        "run_id": f"{code}/run-{k}",
                        "condition": code,
                        "minute": minute,
                        "moving_samples": 50,
                        "mean_speed_mps": level + offset + rng.normal(0, minute_sd),
                        "mean_throttle_pct": 20.0,
                        "mean_brake_pct": 5.0,
                    }
                )
    return pd.DataFrame(rows)


def anova_on_run_means(frame: pd.DataFrame):
    means = frame.groupby(["run_id", "condition"], as_index=False)["mean_speed_mps"].mean()
    return smf.ols("mean_speed_mps ~ C(condition, Treatment('DC'))", means).fit()


def test_balanced_interior_fit_is_the_anova_of_the_run_means():
    frame = balanced(run_sd=0.8, minute_sd=0.3)
    model = mixed_model(frame, "speed", "condition", 0.95)
    assert model["boundary"] is False and model["icc"] > 0.5 and model["df_method"] == "between-within"
    ols = anova_on_run_means(frame)
    assert ols.df_resid == 12 - 4
    effects = {e["term"]: e for e in model["effects"]}
    for code in CODES[1:]:
        name = f"C(condition, Treatment('DC'))[T.{code}]"
        contrast = np.array([[1.0 if n == name else 0.0 for n in ols.params.index]])
        oracle = ols.t_test(contrast)  # the same contrast, pooled variance of the run means
        ours = effects[f"condition[T.{code}]"]
        assert ours["df"] == oracle.df_denom == 8.0
        assert ours["t"] == pytest.approx(float(oracle.tvalue[0, 0]), rel=1e-6)
        assert ours["p_value"] == pytest.approx(float(oracle.pvalue), rel=1e-6)
        low, high = oracle.conf_int(alpha=0.05)[0]
        assert (ours["ci_low"], ours["ci_high"]) == (pytest.approx(low, rel=1e-6), pytest.approx(high, rel=1e-6))
    # an arbitrary contrast (DR − DN) from the fit's own covariance agrees as well
    exog, _, _ = design(frame.sort_values(["run_id", "minute"], kind="mergesort"), "condition")
    sorted_frame = frame.sort_values(["run_id", "minute"], kind="mergesort")
    fit = fit_random_intercept(sorted_frame["mean_speed_mps"].to_numpy(), exog, sorted_frame["run_id"].to_numpy())
    assert fit.fe_params[2] - fit.fe_params[1] == pytest.approx(
        float(ols.params.iloc[2] - ols.params.iloc[1]), rel=1e-6
    )


def test_boundary_fit_is_flagged_and_no_more_confident_than_the_run_means():
    frame = balanced(run_sd=0.0, minute_sd=1.0, seed=2)  # no run effect: the REML estimate hits 0
    model = mixed_model(frame, "speed", "condition", 0.95)
    assert model["boundary"] is True and model["icc"] == 0.0
    assert model["note"] == (
        "the run variance is estimated at its boundary (0): the model cannot say whether the minutes "
        "cluster by run, and the inference falls back on the between-run df (8)"
    )
    assert "do not cluster" not in model["note"]
    ols = anova_on_run_means(frame)
    for code in CODES[1:]:
        ours = next(e for e in model["effects"] if e["term"] == f"condition[T.{code}]")
        assert ours["df"] == 8.0  # the between-run df, not the minutes' 48 − 4
        # at the boundary the pooled minutes' variance exceeds the run means' (MSB < MSW), so the
        # mixed model's t is no larger than the ANOVA's on the same df
        oracle = ols.tvalues[f"C(condition, Treatment('DC'))[T.{code}]"]
        assert abs(ours["t"]) <= abs(oracle) + 1e-12


def test_holm_runs_over_the_contrasts_and_leaves_the_intercept_out():
    frame = balanced(run_sd=0.4, minute_sd=0.5, seed=4)
    model = mixed_model(frame, "speed", "condition", 0.95)
    effects = model["effects"]
    assert effects[0]["term"] == "Intercept" and effects[0]["p_holm"] is None
    raw = [e["p_value"] for e in effects[1:]]
    expected = multipletests(raw, method="holm")[1]
    assert [e["p_holm"] for e in effects[1:]] == pytest.approx(list(expected), rel=1e-12)
    assert model["n_contrasts"] == 3 and "every term but the intercept" in model["family"]


def test_type_one_error_stays_near_alpha_with_two_runs_a_condition():
    """With 2 runs of 3 minutes a condition and ICC 0.7, the normal z rejected a true null ~15 %
    of the time (measured: 0.154 in 1000 simulations); t on the between-run df stays near 5 %."""
    rng = np.random.default_rng(20240624)
    runs = [f"{c}/{k}" for c in CODES for k in range(2)]
    run_ids = np.repeat(runs, 3)
    frame = pd.DataFrame({"run_id": run_ids, "condition": [r.split("/")[0] for r in run_ids]})
    exog, _, _ = design(frame, "condition")
    df = between_within_df(exog, run_ids)
    assert list(df) == [4.0] * 4  # 8 runs − 4 conditions
    reject_t = reject_z = 0
    simulations = 600
    for _ in range(simulations):
        y = np.repeat(rng.normal(0, np.sqrt(0.7), len(runs)), 3) + rng.normal(0, np.sqrt(0.3), len(run_ids))
        fit = fit_random_intercept(y, exog, run_ids)
        reject_t += fit.pvalues(df[1])[1] < 0.05
        reject_z += 2 * stats.norm.sf(abs(fit.fe_params[1] / fit.bse_fe[1])) < 0.05
    assert reject_t / simulations <= 0.08
    assert reject_z / simulations > 0.10  # what the z test did: the regression this guards against


@pytest.fixture(scope="module")
def sample_output(tmp_path_factory):
    if not (RAW / "runs").is_dir():
        pytest.skip("raw/runs (the bundled synthetic sample) is absent")
    options, config = load_options(None, RAW / "runs")
    out = tmp_path_factory.mktemp("mixed") / "results"
    options = options.model_copy(update={"bootstrap_samples": 100, "figures": False})
    result = run_evaluation(RAW / "runs", out, options, config_file=config)
    return result.metrics.comparisons, out


@pytest.fixture(scope="module")
def sample_models(sample_output):
    return sample_output[0]


def test_the_mixed_model_csv_carries_df_holm_and_the_boundary(sample_output):
    table = pd.read_csv(sample_output[1] / "comparisons" / "mixed_model.csv")
    assert {"t", "df", "p_value", "p_holm", "boundary", "df_method", "family", "n_contrasts"} <= set(table.columns)
    row = table[(table["metric"] == "throttle") & (table["term"] == "condition[T.DR]")].iloc[0]
    assert (row["df"], bool(row["boundary"]), row["df_method"]) == (15.0, True, "between-within")
    assert table[table["term"] == "Intercept"]["p_holm"].isna().all()


def test_the_samples_contrasts_use_the_between_run_df(sample_models):
    models = {m.metric: m for m in sample_models.mixed_model}
    speed = {e.term: e for e in models["speed"].effects}
    throttle = {e.term: e for e in models["throttle"].effects}
    # before: normal z, speed DN − DC p 1.97e-5, throttle DR − DC 9.76e-34
    assert speed["condition[T.DN]"].df == throttle["condition[T.DR]"].df == 23 - 8
    assert speed["condition[T.DN]"].p_value == pytest.approx(6.73e-4, rel=2e-3)
    assert throttle["condition[T.DR]"].p_value == pytest.approx(3.83e-9, rel=2e-3)
    for model in models.values():
        contrasts = model.effects[1:]
        assert [e.p_holm for e in contrasts] == pytest.approx(
            list(multipletests([e.p_value for e in contrasts], method="holm")[1]), rel=1e-12
        )
    assert {m: models[m].boundary for m in models} == {"speed": False, "throttle": True, "brake": True}


def test_the_report_says_what_a_boundary_fit_cannot_tell(sample_models):
    section = Section("evaluation", "Evaluation")
    mixed_blocks(section, Comparisons.model_validate(sample_models.model_dump()), 0.05)
    text = " ".join(getattr(block, "text", "") or "" for block in section.blocks)
    assert "do not cluster" not in text
    assert (
        "throttle: the run variance is estimated at its boundary (0, ICC 0), so the model cannot say "
        "whether the minutes cluster by run"
    ) in text
    assert "falls back on the between-run df (15)" in text
    table = next(block for block in section.blocks if getattr(block, "name", None) == "evaluation_mixed_model")
    labels = [c.label for c in table.columns]
    assert {"df", "p", "Holm p", "boundary"} <= set(labels)
