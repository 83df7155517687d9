"""The records of ``metrics.json``. ``schemas/`` holds their JSON Schema (``evaluation_metrics``
is the whole file); the definitions of every field are in ``docs/evaluate.md``."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Method = Literal["demonstrations", "feedback", "multi-alignment"]
Style = Literal["cautious", "not-aligned", "risky"]
Status = Literal["ok", "partial", "failed"]
CONDITION = r"^(DC|DN|DR|FC|FN|FR|MC|MN|MR)$"


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MinuteMeans(_Record):
    """One bin of the time base (``minute_s`` wide) of one run."""

    minute: int = Field(ge=0, description="bin index: [minute × minute_s, (minute + 1) × minute_s) of the time base")
    t_start_s: float
    span_s: float = Field(ge=0, description="time of the run inside the bin")
    samples: int = Field(ge=0)
    moving_samples: int = Field(ge=0)
    mean_speed_mps: float | None = Field(description="mean over the bin's moving samples")
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    distance_m: float | None = Field(
        description="distance driven inside the bin (the run's distance source, speed integration for waypoints)"
    )
    collisions: int = Field(ge=0, description="counted collisions whose time falls in the bin")


class ConditionMinute(_Record):
    """One bin across a condition's runs: the mean of the runs' per-minute means."""

    minute: int = Field(ge=0)
    n_runs: int = Field(ge=0, description="runs with moving samples in this bin")
    mean_speed_mps: float | None
    mean_throttle_pct: float | None
    mean_brake_pct: float | None


class GptStats(_Record):
    """What the gpt logs of a run (or a condition) hold."""

    answers: int = Field(ge=0, description="rows read")
    driver_answers: int = Field(ge=0)
    coach_answers: int = Field(ge=0)
    unknown_role: int = Field(ge=0, description="parsed, but neither Action nor Evaluation")
    parsed_json: int = Field(ge=0, description="JSON as written")
    repaired: int = Field(
        ge=0, description="JSON after removing extra lines, code fences, curly quotes, trailing commas"
    )
    parse_failed: int = Field(ge=0, description="not JSON even after repair")
    actions: dict[str, int] = Field(description="driver actions: the seven atomic actions, and other")
    latency_n: int = Field(ge=0)
    latency_mean_s: float | None = Field(description="time_r − time_s, wall clock")
    latency_median_s: float | None
    latency_max_s: float | None
    coach_good: int = Field(ge=0)
    coach_bad: int = Field(ge=0)
    coach_good_bad_ratio: float | None = Field(description="good / bad; none without a bad evaluation")
    coach_good_pct: float | None = Field(description="good / (good + bad) × 100")
    guideline_chars_first: int | None = Field(description="length of the first coach answer's Integrated Guideline")
    guideline_chars_last: int | None
    guideline_growth_chars: int | None = Field(description="last − first")
    guideline_chars: list[int] = Field(description="per coach answer, in log order (runs only)")


class RunMetrics(_Record):
    """One run, scored. Failed runs keep their place here, with every metric none."""

    run_id: str
    condition: str = Field(pattern=CONDITION)
    method: Method
    style: Style
    status: Status
    reasons: list[str] = Field(description="defects found, `<file>:<line>: <message>`; why partial or failed")
    notes: list[str] = Field(description="facts that qualify the figures without being defects")
    source: str = Field(description="the run folder or runs.toml entry, relative to RUNS")
    format: Literal["framework", "generic"] | None
    # choices that produced the figures
    time_base: Literal["sim", "wall"]
    distance_source: Literal["speed", "waypoints", "odometer", "xy"]
    integration: Literal["trapezoid", "hold"]
    collision_rate: Literal["study", "whole_run"]
    collision_dedup: Literal["logger", "none", "window"]
    stationary_speed_mps: float
    fixed_step_s: float | None = Field(description="seconds of simulator time per tick (framework runs)")
    sim_per_wall: float | None = Field(description="simulator seconds per wall-clock second (framework runs)")
    sim_clock: str | None = Field(description="how sim_per_wall was found: final_ticks, last_event, ticks_per_wall_s")
    ticks: int | None = Field(description="simulator ticks of the run (completed segments + the open one)")
    destinations: int | None = Field(description="route segments completed (times lines)")
    # samples and time
    samples: int = Field(ge=0, description="valid samples")
    moving_samples: int = Field(ge=0)
    wall_duration_s: float | None = Field(description="last − first timestamp of the canbus log")
    duration_s: float | None = Field(description="last − first sample on the time base")
    moving_time_s: float | None = Field(description="intervals that start at a moving sample, summed")
    # distance
    distance_m: float | None = Field(description="whole run, by distance_source")
    distance_speed_m: float | None
    distance_waypoints_m: float | None
    distance_odometer_m: float | None
    distance_xy_m: float | None
    distance_to_last_collision_m: float | None = Field(description="by distance_source")
    distance_to_last_collision_speed_m: float | None = Field(description="speed integrated up to the last collision")
    distance_to_last_collision_waypoints_m: float | None = Field(
        description="waypoints × waypoint_spacing_m up to the last collision (framework runs)"
    )
    # collisions
    collisions_logged: int | None = Field(description="collision lines or events read")
    collisions: int | None = Field(description="after collision_dedup")
    collisions_per_m_study: float | None = Field(description="collisions / distance up to the last collision")
    collisions_per_km_study: float | None = Field(description="collisions_per_m_study × 1000")
    study_rate_denominator_m: float | None = Field(
        description="what the study rate divides by: distance to the last collision (whole run without one)"
    )
    collisions_per_km_study_by_speed: float | None = Field(
        description="the study rate with the speed-based distance, whatever distance_source is"
    )
    collisions_per_km_study_by_waypoints: float | None = Field(
        description="the study rate with the waypoint-based distance (framework runs)"
    )
    collisions_per_m_whole_run: float | None = Field(description="collisions / the whole run's distance")
    collisions_per_km_whole_run: float | None
    # means over moving samples
    mean_speed_mps: float | None
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    throttle_on_share_pct: float | None = Field(description="moving samples with throttle above pedal_pressed_pct, %")
    brake_on_share_pct: float | None
    per_minute: list[MinuteMeans]
    gpt: GptStats | None


class SpreadStat(_Record):
    mean: float | None
    sd: float | None = Field(description="sample sd (n − 1) across runs")
    n: int = Field(ge=0)


class ConditionInterval(_Record):
    """A condition's estimate with an interval whose coverage is measured at 2–30 runs
    (benchmarks/interval_coverage.py); none, with the reason, where no method covers."""

    estimand: Literal["mean of the runs' means", "pooled rate"] = Field(
        description="means: the mean of the scored runs' means (not the pooled mean_*); rate: Σ collisions / "
        "Σ study denominators per km"
    )
    estimate: float | None
    ci_low: float | None
    ci_high: float | None
    confidence: float
    interval_method: Literal["welch-t", "quasi-score"] | None = Field(
        description="welch-t: the one-sample t interval, df n − 1; quasi-score: the Poisson score interval "
        "scaled by the Pearson dispersion, F(1, n − 1)"
    )
    df: float | None
    interval_note: str | None = Field(description="why there is no interval")
    n: int = Field(ge=0, description="runs used")


class ConditionMetrics(_Record):
    """A condition: its runs pooled, and mean ± sd across runs."""

    condition: str = Field(pattern=CONDITION)
    method: Method
    style: Style
    n_runs: int = Field(ge=0, description="every run found, failed ones included")
    n_scored: int = Field(ge=0, description="ok + partial")
    n_ok: int = Field(ge=0)
    n_partial: int = Field(ge=0)
    n_failed: int = Field(ge=0)
    run_ids: list[str]
    time_base: Literal["sim", "wall"]
    distance_source: Literal["speed", "waypoints", "odometer", "xy"]
    collision_rate: Literal["study", "whole_run"]
    samples: int = Field(ge=0)
    moving_samples: int = Field(ge=0)
    duration_s: float = Field(ge=0, description="sum over scored runs, on the time base (simulator time)")
    wall_duration_s: float = Field(ge=0, description="sum over scored runs of the canbus log's wall-clock span")
    moving_time_s: float = Field(ge=0)
    distance_m: float = Field(ge=0, description="sum over runs with a distance, by distance_source")
    distance_speed_m: float = Field(ge=0, description="sum of the speed-based distances")
    distance_waypoints_m: float | None = Field(description="sum of the waypoint-based distances (framework runs)")
    collisions: int = Field(ge=0)
    collisions_per_km_study: float | None = Field(
        description="pooled: Σ collisions / Σ study denominators of the runs with a study rate, × 1000"
    )
    study_rate_denominator_m: float | None = Field(description="Σ study denominators")
    collisions_per_km_study_by_speed: float | None = Field(description="pooled study rate, speed-based distances")
    collisions_per_km_study_by_waypoints: float | None = Field(
        description="pooled study rate, waypoint-based distances"
    )
    collisions_per_km_whole_run: float | None = Field(description="pooled: Σ collisions / Σ whole-run distances")
    mean_speed_mps: float | None = Field(description="pooled over the moving samples of all runs")
    mean_throttle_pct: float | None
    mean_brake_pct: float | None
    throttle_on_share_pct: float | None
    brake_on_share_pct: float | None
    across_runs: dict[str, SpreadStat] = Field(description="per-run values: mean, sd, n")
    intervals: dict[str, ConditionInterval] = Field(
        description="speed, throttle, brake (means of the runs' means) and collisions_per_km_study (pooled rate)"
    )
    per_minute: list[ConditionMinute]
    gpt: GptStats | None


Unit = Literal["run", "minute"]
#: the rank tests' methods (mad_data.stats.mann_whitney, kruskal_wallis_test)
TEST_METHOD_PATTERN = r"^(exact|exact-permutation|asymptotic|permutation \(\d+, seed \d+\))$"


class KruskalWallis(_Record):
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


class PairwiseTest(_Record):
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


class Separation(_Record):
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


class StyleCheck(_Record):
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


class PlannedContrast(_Record):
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


class ContrastClaim(_Record):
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


class Contrasts(_Record):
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


class MixedEffect(_Record):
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


class MixedModel(_Record):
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


class Comparisons(_Record):
    unit: Unit = Field(description="unit of analysis of the tests, intervals and style check (comparison_unit)")
    unit_note: str = Field(description="what the unit means, in words")
    metrics: dict[str, str] = Field(description="metric → the column of one observation it compares")
    kruskal_wallis: list[KruskalWallis]
    pairwise: list[PairwiseTest]
    separation: list[Separation]
    style_check: list[StyleCheck]
    contrasts: Contrasts = Field(description="the primary family: planned contrasts of the paper's claim")
    mixed_model: list[MixedModel] = Field(description="per metric, on per-minute means; empty with mixed_model none")


class EvaluationProvenance(_Record):
    version: str = Field(description="mad-data version")
    tool_versions: dict[str, str]
    config: dict = Field(description="the [evaluate] options used")
    config_sha256: str = Field(description="sha256 of the options (JSON, sorted keys)")
    config_file: str | None = Field(description="name of the file the options came from; none: defaults")
    config_file_sha256: str | None
    inputs: dict[str, str] = Field(description="every input read, relative to RUNS → sha256")


class EvaluationMetrics(_Record):
    """``metrics.json``."""

    format: Literal[1] = 1
    runs: list[RunMetrics]
    conditions: list[ConditionMetrics]
    missing_conditions: list[str] = Field(description="of the study's eight, those with no run")
    status_counts: dict[str, int]
    comparisons: Comparisons
    provenance: EvaluationProvenance


#: records to publish in ``schemas/`` (mad_data.core.records.PUBLIC_RECORDS)
PUBLIC_RECORDS = {
    "evaluation_metrics": EvaluationMetrics,
    "run_metrics": RunMetrics,
    "condition_metrics": ConditionMetrics,
}
