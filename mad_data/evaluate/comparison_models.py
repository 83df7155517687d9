"""The records of the comparisons between conditions (``metrics.json``'s ``comparisons``), and the
types the records of ``metrics.json`` share; :mod:`mad_data.evaluate.models` names them all."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Method = Literal["demonstrations", "feedback", "multi-alignment"]
Style = Literal["cautious", "not-aligned", "risky"]
Status = Literal["ok", "partial", "failed"]
CONDITION = r"^(DC|DN|DR|FC|FN|FR|MC|MN|MR)$"


class Record(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Unit = Literal["run", "minute"]
#: the rank tests' methods (mad_data.stats.mann_whitney, kruskal_wallis_test)
TEST_METHOD_PATTERN = r"^(exact|exact-permutation|asymptotic|permutation \(\d+, seed \d+\))$"


class KruskalWallis(Record):
    metric: str
    unit: Unit = Field(description="run: one value per run; minute: minutes treated as independent")
    n: dict[str, int] = Field(description="values per condition (runs, or per-minute means)")
    statistic: float | None = Field(description="H, tie-corrected as scipy.stats.kruskal")
    p_value: float | None = Field(description="p of H by test_method")
    test_method: str | None = Field(
        default=None,
        pattern=TEST_METHOD_PATTERN,
        description="exact-permutation: every assignment of the pooled values to the groups enumerated (at most "
        "200,000); permutation (N, seed S): N seeded random assignments, p = (count + 1) / (N + 1); "
        "asymptotic: the chi-square approximation (more than 100 values)",
    )
    permutations: int | None = Field(default=None, description="assignments counted (all, or the random ones)")
    p_chi2: float | None = Field(default=None, description="the chi-square approximation's p, for reference")
    p_min: float | None = Field(
        description="the smallest p test_method can give these values: exact, the largest H's share of the "
        "assignments; Monte Carlo, 1 / (N + 1); asymptotic, chi-square at the best complete separation"
    )
    note: str | None


class PairwiseTest(Record):
    metric: str
    unit: Unit
    a: str
    b: str
    n_a: int = Field(description="values of a: runs at run level")
    n_b: int
    median_a: float | None
    median_b: float | None
    u_statistic: float | None = Field(description="Mann–Whitney U of a")
    p_value: float | None = Field(description="two-sided")
    test_method: str | None = Field(
        pattern=TEST_METHOD_PATTERN,
        description="exact: scipy's exact distribution (no ties); exact-permutation: ties, every one of the "
        "C(n_a + n_b, n_a) ≤ 200,000 splits of the pooled values enumerated (mid-ranks); permutation (N, seed S): "
        "ties and more splits, N seeded random ones; asymptotic: tie-corrected normal (more than 100 values)",
    )
    permutations: int | None = Field(default=None, description="splits counted (all, or the random ones)")
    p_min: float | None = Field(
        description="the smallest p test_method can give these values: exact, 2 / C(n_a + n_b, n_a); "
        "exact-permutation, the smallest over every split of the pooled values (ties raise it); Monte Carlo, "
        "2 / (N + 1); asymptotic, the normal p at the extreme split"
    )
    p_holm: float | None = Field(description="Holm-adjusted over the pairs of this metric")
    p_holm_min: float | None = Field(description="the smallest Holm-adjusted p reachable: m × p_min")
    cliffs_delta: float | None = Field(description="P(a > b) − P(a < b) = 2U/(n_a n_b) − 1")
    significant: bool | None = Field(description="p_holm < alpha")
    reachable: bool | None = Field(description="p_holm_min < alpha: the design can reach significance at all")
    note: str | None = Field(description="says when the design cannot reach alpha")


IntervalMethod = Literal[
    "welch-t",
    "welch-t (2-run df)",
    "quasi-score",
    "ratio-t",
    "ratio-t (2-run df)",
    "ratio-t (HC1.5)",
    "ratio-t (HC3)",
]


class Separation(Record):
    """R − C per method and metric; the interval's coverage is measured at 2–30 runs a side in
    benchmarks/interval_coverage.py (docs/evaluate.md)."""

    method: Method
    metric: str
    unit: Unit
    cautious: float | None = Field(description="the C condition's statistic")
    risky: float | None
    difference: float | None = Field(description="risky − cautious")
    ci_low: float | None = Field(description="None where no method covers at these run counts (interval_note)")
    ci_high: float | None
    confidence: float
    interval_method: IntervalMethod | None = Field(
        description="welch-t: Welch–Satterthwaite t on the unit's means; (2-run df): the smaller condition has "
        "2 runs, df by mad_data.intervals.two_run_df; ratio-t: the rate difference with the ratio estimators' "
        "linearised variances, Welch–Satterthwaite df; (HC1.5), (HC3): leverage-corrected variances "
        "(from 5, 10 runs a side)"
    )
    df: float | None = Field(description="degrees of freedom of the interval's t or F quantile")
    interval_note: str | None = Field(description="why there is no interval")
    n_cautious: int
    n_risky: int
    rank: int | None = Field(
        description="1: the method with the largest |difference| on this metric; an ordering of point "
        "estimates, not a test"
    )


class StyleCheck(Record):
    condition: str = Field(pattern=CONDITION)
    method: Method
    intended: Style
    baseline: str = Field(pattern=CONDITION)
    measured: Literal["risky", "cautious", "not-distinguishable", "baseline", "undetermined"] = Field(
        description=(
            "undetermined: no difference shown, but the interval reaches beyond ± margin_pct (the data cannot "
            "decide); not-distinguishable: no difference shown and the interval lies within ± margin_pct"
        )
    )
    agrees: bool | None = Field(
        description="measured matches intended (not-aligned: not distinguishable); none when baseline or undetermined"
    )
    test: Literal["welch", "mannwhitney", "z"]
    unit: Unit
    n: int | None = Field(description="the condition's values (runs at run level)")
    n_baseline: int | None
    speed_dev_pct: float | None = Field(description="(condition / baseline − 1) × 100, pooled means")
    throttle_dev_pct: float | None
    brake_dev_pct: float | None
    speed_p: float | None = Field(description="p of the speed values by the named test (welch or mannwhitney)")
    throttle_p: float | None
    p_min: float | None = Field(description="the smallest Mann–Whitney speed p the design can reach (mannwhitney)")
    speed_z: float | None = Field(description="(condition − baseline mean) / baseline sd of its values")
    throttle_z: float | None
    speed_effect: float | None = Field(description="mean of the condition's values − mean of the baseline's (m/s)")
    speed_effect_pct: float | None = Field(description="speed_effect / the baseline's mean × 100")
    speed_ci_low: float | None = Field(description="Welch–Satterthwaite interval of speed_effect at `confidence`")
    speed_ci_high: float | None
    speed_df: float | None = Field(description="Welch–Satterthwaite degrees of freedom")
    speed_mde: float | None = Field(
        description="smallest |speed_effect| a two-sided Welch t test at alpha detects with `power` (noncentral t)"
    )
    speed_mde_pct: float | None = Field(description="speed_mde / the baseline's mean × 100")
    throttle_effect: float | None = Field(description="as speed_effect, percentage points of throttle")
    throttle_effect_pct: float | None
    throttle_ci_low: float | None
    throttle_ci_high: float | None
    throttle_df: float | None
    throttle_mde: float | None
    throttle_mde_pct: float | None
    confidence: float = Field(description="1 − alpha: the interval excludes 0 exactly when Welch p < alpha")
    power: float = Field(description="the power at which the minimum detectable effect is stated")
    margin_pct: float = Field(description="style_margin_pct: the smallest difference that counts as a change")
    reason: str


class PlannedContrast(Record):
    """One linear contrast of the primary family (mad_data.evaluate.contrasts)."""

    metric: str
    unit: Unit
    kind: Literal["separation", "interaction"] = Field(
        description="separation: a method's risky − cautious; interaction: the difference of two separations"
    )
    contrast: str = Field(description="e.g. MR − MC, (MR − MC) − (DR − DC); −[…]: signed for a metric risky lowers")
    methods: list[Method]
    weights: dict[str, float] = Field(description="condition → weight of its mean, signed by expected_sign")
    n: dict[str, int] = Field(description="values per condition (runs at run level)")
    expected_sign: Literal[-1, 1] = Field(description="the direction risky − cautious should have on the metric")
    estimate: float | None = Field(description="Σ weight × mean: positive = separation in the expected direction")
    se: float | None
    df: float | None = Field(description="Welch–Satterthwaite degrees of freedom")
    t_statistic: float | None
    p_value: float | None = Field(description="two-sided, t with df")
    p_holm: float | None = Field(description="Holm-adjusted over the metric's family")
    ci_low: float | None = Field(description="unadjusted interval at `confidence`")
    ci_high: float | None
    confidence: float
    mde: float | None = Field(description="smallest |estimate| detectable at 80 % power, alpha, unadjusted")
    significant: bool | None = Field(description="p_holm < alpha")
    finding: Literal["expected", "opposite", "undetermined"] = Field(
        description="significant in the expected direction, significant the other way, or not significant"
    )
    note: str | None


class ContrastClaim(Record):
    metric: str
    unit: Unit
    statement: str
    verdict: Literal["supported", "refuted", "undetermined"] = Field(
        description=(
            "supported: every interaction significant (Holm) in the claimed order; refuted: one significant "
            "the other way; undetermined: otherwise"
        )
    )
    reason: str


class Contrasts(Record):
    """The primary family: the paper's claim as planned contrasts."""

    claim: str
    test: str
    family: str
    alpha: float
    confidence: float
    power: float
    verdict: Literal["supported", "refuted", "undetermined"] = Field(
        description="over the metrics: refuted if one is, supported if all are, else undetermined"
    )
    contrasts: list[PlannedContrast]
    claims: list[ContrastClaim]


class MixedEffect(Record):
    term: str = Field(description="Intercept (the reference level) or a treatment-coded effect, e.g. condition[T.DN]")
    estimate: float
    se: float = Field(description="standard error from (XᵀV⁻¹X)⁻¹ · var_residual at the REML fit")
    t: float = Field(description="estimate / se")
    df: float = Field(description="degrees of freedom of t (df_method): n_runs − rank of the run-level design")
    ci_low: float = Field(description="estimate − t quantile(df) × se, at confidence")
    ci_high: float
    p_value: float = Field(description="two-sided, from t with df (not the normal z); raw, before Holm")
    p_holm: float | None = Field(
        description="Holm-adjusted over the model's family of contrasts; none for the Intercept"
    )


class MixedModel(Record):
    """value ~ fixed effects + (1 | run) on the per-minute means, REML (vectorised over the runs; see mad_data.evaluate.mixed)."""

    metric: str
    column: str
    fixed: Literal["condition", "method_style"]
    reference: str | None
    n_minutes: int
    n_runs: int
    converged: bool | None
    var_run: float | None = Field(description="variance of the runs' random intercepts")
    var_residual: float | None
    icc: float | None = Field(description="intraclass correlation of runs: var_run / (var_run + var_residual)")
    boundary: bool | None = Field(
        description="var_run estimated at its boundary 0 (ICC 0): the fit cannot say whether minutes cluster by run"
    )
    df_method: Literal["between-within"] = Field(
        description="the effects' df: between-within (containment), n_runs − rank of the run-level design"
    )
    family: str = Field(description="the multiplicity family p_holm adjusts over")
    n_contrasts: int = Field(description="size of the family (the terms but the intercept)")
    effects: list[MixedEffect]
    note: str | None = Field(description="why there is no fit, or the fit's warnings (the boundary)")


class Comparisons(Record):
    unit: Unit = Field(description="unit of analysis of the tests, intervals and style check (comparison_unit)")
    unit_note: str = Field(description="what the unit means, in words")
    metrics: dict[str, str] = Field(description="metric → the column of one observation it compares")
    kruskal_wallis: list[KruskalWallis]
    pairwise: list[PairwiseTest]
    separation: list[Separation]
    style_check: list[StyleCheck]
    contrasts: Contrasts = Field(description="the primary family: planned contrasts of the paper's claim")
    mixed_model: list[MixedModel] = Field(description="per metric, on per-minute means; empty with mixed_model none")
