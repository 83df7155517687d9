"""``[evaluate]``: every choice the evaluator makes, as a named option with its default.

Each option is documented in ``docs/evaluate.md``; every run record of ``metrics.json`` repeats
the choices that produced it, and ``provenance.config`` holds the whole section.
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from mad_data.core.bounded import BoundedModel
from mad_data.core.conditions import CONDITIONS, METHODS, expected_names
from mad_data.core.options import OptionsModel


class EvaluateSection(OptionsModel, BoundedModel):
    """Options of ``mad-data evaluate`` (the ``[evaluate]`` table of ``mad-data.toml``)."""

    #: the limits only refuse input: at their defaults they stay out of the dump, so out of
    #: ``provenance.config``, its sha256 and the build's digests (:mod:`mad_data.core.bounded`)
    limit_fields: ClassVar[tuple[str, ...]] = (
        "max_run_duration_s",
        "max_speed_mps",
        "max_sample_gap_s",
        "max_inflated_bytes",
    )

    # -- clock ---------------------------------------------------------------------------------
    time_base: Literal["sim", "wall"] = Field(
        default="sim",
        description=(
            "``sim``: simulator time (the study's per-minute bins are \"simulator time\"); the framework's "
            "wall-clock samples are mapped onto it linearly, see ``docs/evaluate.md``. ``wall``: the canbus "
            "log's own timestamps. Generic telemetry carries simulator time in ``t_s``: both agree."
        ),
    )
    fixed_step_s: float = Field(
        default=0.0014,
        gt=0,
        le=1,
        description=(
            "seconds of simulator time per tick (CARLA ``fixed_delta_seconds``); the framework's published "
            "``automatic_control.py`` sets 0.0014; the study used 0.0008–0.0015"
        ),
    )
    fixed_step_s_by_condition: dict[str, float] = Field(
        default_factory=dict,
        description="per-condition fixed step, overriding ``fixed_step_s`` (a run's ``run.toml`` overrides both)",
    )
    ticks_per_wall_s: float | None = Field(
        default=None,
        gt=0,
        description=(
            "simulator ticks per wall-clock second; when set, the wall→simulator scale is ``ticks_per_wall_s"
            " × fixed step`` instead of being estimated from the logged ticks"
        ),
    )
    canbus_speed_unit: Literal["km/h", "m/s"] = Field(
        default="km/h", description="unit of the ``speed`` column of ``canbus_log*.csv``"
    )

    # -- distance ------------------------------------------------------------------------------
    distance_source: Literal["speed", "waypoints", "odometer", "xy"] = Field(
        default="speed",
        description=(
            "``speed``: speed integrated over the time base; ``waypoints``: waypoints passed × spacing "
            "(framework logs); ``odometer``: the generic format's ``odometer_m``; ``xy``: the path length of"
            " the generic format's ``x_m``/``y_m``"
        ),
    )
    integration: Literal["trapezoid", "hold"] = Field(
        default="trapezoid",
        description=(
            "``trapezoid``: mean of the two samples' speeds over each interval; ``hold``: a sample's speed "
            "holds until the next sample (what a once-a-second logger strictly says)"
        ),
    )
    waypoint_spacing_m: float = Field(
        default=2.0,
        gt=0,
        description=(
            "metres between route waypoints: CARLA 0.9.14's agents plan routes with a 2.0 m sampling resolution"
        ),
    )

    # -- samples -------------------------------------------------------------------------------
    stationary_speed_mps: float = Field(
        default=0.0,
        ge=0,
        description="a sample is stationary when its speed is at most this; 0: exactly zero, as in the study",
    )
    pedal_pressed_pct: float = Field(
        default=0.0, ge=0, lt=100, description="a pedal counts as pressed when above this (0–100)"
    )
    on_bad_input: Literal["skip", "fail"] = Field(
        default="skip",
        description=(
            "``skip``: a bad line or sample (unparseable, NaN, negative speed, pedal outside 0–1, timestamp "
            "not after the previous one) is skipped and the run is ``partial``, with the reason; ``fail``: "
            "the run fails on the first one"
        ),
    )

    # -- bounds (what one run may claim; see "Limits" in docs/evaluate.md) ----------------------
    max_run_duration_s: float = Field(
        default=86400.0,
        gt=0,
        description=(
            "the longest run on the time base, seconds: a run claiming more (its ticks × fixed step, "
            "``final_ticks``, a collision's ticks, or its samples' span) is ``failed`` with the reason, "
            "before any per-minute bin is allocated"
        ),
    )
    max_speed_mps: float = Field(
        default=100.0,
        gt=0,
        description=(
            "the highest plausible speed, m/s (360 km/h); a sample above it is a bad sample (left out and "
            "named, like a negative speed)"
        ),
    )
    max_sample_gap_s: float = Field(
        default=3600.0,
        gt=0,
        description=(
            "the longest wall-clock gap between two consecutive canbus samples, seconds (the logger writes "
            "about one a second); a longer jump makes the run ``failed``: its wall clock cannot be mapped "
            "onto simulator time"
        ),
    )
    max_inflated_bytes: int = Field(
        default=512 * 1024 * 1024,
        gt=0,
        description="the most a gzipped log may inflate to, bytes; a larger one is refused (the run ``failed``)",
    )

    # -- collisions ----------------------------------------------------------------------------
    collision_rate: Literal["study", "whole_run"] = Field(
        default="study",
        description=(
            "which rate the collision figure draws: ``study``: ``collisions_per_km_study``, distance counted up "
            "to the last collision (the paper); ``whole_run``: ``collisions_per_km_whole_run``, the whole run's "
            "distance. Both are always reported, each under its own name."
        ),
    )
    rate_when_no_collisions: Literal["zero", "null"] = Field(
        default="zero",
        description=(
            "the study's rate of a run without collision: ``zero`` (0 per m, denominator the whole run) or "
            "``null`` (undefined, left out of the pooled rate)"
        ),
    )
    collision_dedup: Literal["logger", "none", "window"] = Field(
        default="logger",
        description=(
            "``logger``: a collision line with the same run number and waypoint count as the previous line "
            "is a repeat (the framework logger's own rule; idempotent on its output); ``none``: every line "
            "counts; ``window``: a collision within ``collision_window_s`` of the last counted one is the "
            "same contact (the only rule for generic events besides ``none``)"
        ),
    )
    collision_window_s: float = Field(
        default=1.0, ge=0, description='for ``collision_dedup = "window"``: seconds on the time base'
    )
    missing_collision_log: Literal["zero", "fail"] = Field(
        default="zero",
        description=(
            "``zero``: a framework run without ``collision*.txt`` had no collision (the logger creates the "
            "file at the first one); ``fail``: the run fails"
        ),
    )

    # -- per-minute means ----------------------------------------------------------------------
    minute_s: float = Field(default=60.0, gt=0, description="bin width on the time base, seconds")
    partial_minutes: Literal["keep", "drop"] = Field(
        default="drop",
        description=(
            "``drop``: only bins the run covers whole count (a run's last, incomplete bin, often a few "
            "seconds, would otherwise weigh as much as a full minute in the per-minute tests); ``keep``"
        ),
    )

    # -- gpt logs ------------------------------------------------------------------------------
    gpt_repair: bool = Field(
        default=True,
        description=(
            "try to repair an answer that is not JSON (code fences, extra lines, curly quotes, trailing "
            "commas) before counting it as failed to parse"
        ),
    )

    # -- comparisons ---------------------------------------------------------------------------
    comparison_unit: Literal["run", "minute"] = Field(
        default="run",
        description=(
            "the unit of the Kruskal–Wallis and Mann–Whitney tests, the separations, the planned contrasts and "
            "the style check: ``run``: each run contributes one value per metric (its mean over moving samples, "
            "its study collision rate); ``minute``: every per-minute mean is one value, treating the minutes of a "
            "run as independent (pseudo-replication: for exploration only, and labelled so in every output)"
        ),
    )
    mixed_model: Literal["none", "condition", "method_style"] = Field(
        default="condition",
        description=(
            "a linear mixed model on the per-minute means with a random intercept per run (REML, "
            "vectorised over the runs; checked against statsmodels ``MixedLM``): ``condition`` as the fixed "
            "effect, ``method_style``: method × style (the "
            "cells without runs left out), or ``none``; it reports the fixed effects with intervals at "
            "``confidence`` and p-values from t on the between-within df (runs − fixed effects), Holm over each "
            "metric's contrasts, the intraclass correlation of the runs and a flag when the run variance is at 0"
        ),
    )
    alpha: float = Field(default=0.05, gt=0, lt=1, description="significance level (Holm, style check)")
    bootstrap_samples: int = Field(
        default=2000,
        ge=100,
        le=100000,
        description="unused since the separations take Welch t and ratio-t intervals (kept so older configs load)",
    )
    bootstrap_seed: int = Field(
        default=20240624, ge=0, description="seed of the Monte Carlo permutation tests (and of the bootstrap helpers)"
    )
    confidence: float = Field(
        default=0.95,
        gt=0,
        lt=1,
        description="level of the separation, per-condition, contrast and mixed-model intervals",
    )
    style_baselines: dict[str, str] = Field(
        default_factory=lambda: {"D": "DN", "F": "FN", "M": "DN"},
        description="the not-aligned baseline of each method for the style check (multi-alignment has no MN)",
    )
    style_test: Literal["welch", "mannwhitney", "z"] = Field(
        default="welch",
        description=(
            "``welch``: the (1 − ``alpha``) Welch–Satterthwaite interval of the difference of the condition's "
            "and the baseline's means of their values (per run, or per minute with ``comparison_unit = "
            '"minute"``) excludes 0; ``mannwhitney``: the values differ by a two-sided Mann–Whitney test at '
            "``alpha``; ``z``: the condition's mean is more than ``z_threshold`` standard deviations of the "
            "baseline's values away from the baseline's mean. Without a difference, the verdict is "
            "not-distinguishable only where the Welch interval lies within ± ``style_margin_pct``, else "
            "undetermined"
        ),
    )
    style_margin_pct: float = Field(
        default=5.0,
        gt=0,
        le=100,
        description=(
            "the smallest difference from the baseline, % of the baseline's mean, that counts as a change of "
            "style: a condition is not distinguishable from its baseline only where the interval of the "
            "difference excludes ± this much"
        ),
    )
    z_threshold: float = Field(default=2.0, gt=0, description='for ``style_test = "z"``: standard deviations')
    throttle_rule: Literal["above_mean", "significant", "ignore"] = Field(
        default="above_mean",
        description=(
            "as ``[style] throttle_rule`` for human drivers: ``above_mean``: risky also needs throttle above"
            " the baseline (cautious: below); ``significant``: the throttle difference must pass the test "
            "too; ``ignore``: speed decides alone"
        ),
    )

    # -- outputs -------------------------------------------------------------------------------
    figures: bool = Field(default=True, description="draw the figures")
    steps: bool = Field(
        default=True,
        description=(
            "write the per-step dataset (``steps/``, a Parquet part per run that has samples); false "
            "for a fleet whose run, per-minute and condition tables are enough: every other output "
            "is the same"
        ),
    )

    @field_validator("fixed_step_s_by_condition")
    @classmethod
    def _steps(cls, value: dict[str, float]) -> dict[str, float]:
        for code, step in value.items():
            if code not in CONDITIONS:
                raise ValueError(f"unknown condition {code!r}; expected one of {', '.join(CONDITIONS)}")
            if not 0 < step <= 1:
                raise ValueError(f"{code}: a fixed step is in (0, 1] seconds, got {step}")
        return dict(sorted(value.items()))

    @field_validator("style_baselines")
    @classmethod
    def _baselines(cls, value: dict[str, str]) -> dict[str, str]:
        for method, baseline in value.items():
            if method not in METHODS:
                raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
            if baseline not in CONDITIONS:
                raise ValueError(f"{method}: baseline {baseline!r} is not a condition ({expected_names()})")
        return dict(sorted(value.items()))

    @model_validator(mode="after")
    def _all_methods(self) -> EvaluateSection:
        missing = sorted(set(METHODS) - set(self.style_baselines))
        if missing:
            raise ValueError(f"style_baselines has no baseline for method(s) {missing}")
        return self

    def step_for(self, condition: str) -> float:
        return self.fixed_step_s_by_condition.get(condition, self.fixed_step_s)
