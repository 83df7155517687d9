"""``[humaneval]``: where the questionnaires are, the validity filters, the style score, the tests."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator, model_validator

from mad_data.core.options import OptionsModel

#: the study's eight conditions, in study order
CLIPS = ("DC", "DN", "DR", "FC", "FN", "FR", "MC", "MR")
#: the paper's four ranking groups (Feedback has DN as its baseline)
GROUPS = {
    "demonstrations": ["DC", "DN", "DR"],
    "feedback": ["FC", "FN", "FR", "DN"],
    "cautious": ["DC", "FC", "MC"],
    "risky": ["DR", "FR", "MR"],
}


class HumanEvalSection(OptionsModel):
    """``[humaneval]``: where the questionnaires are, the validity filters, the style score, the
    tests. Every option is reported in the analysis output (``options``)."""

    participants: str = Field(default="participants.csv", description="participants and Part I answers, in the folder")
    key: str = Field(default="key.csv", description="the indicator key, in the folder")
    rankings: str = Field(default="rankings.csv", description="questionnaire 1 rankings; absent: no ranking analysis")
    scores: str = Field(default="scores.csv", description="questionnaire 2 scores; absent: no score analysis")
    scale_min: int = Field(default=1, description="lowest Part I option (the MDSI's 6-point scale: 1)")
    scale_max: int = Field(default=6, description="highest Part I option")
    score_min: float = Field(default=0.0, description="lowest score of questionnaire 2")
    score_max: float = Field(default=10.0, description="highest score of questionnaire 2")
    min_answer_time_q1_s: float = Field(
        default=390.0,
        ge=0,
        description="questionnaire 1 answered faster is invalid; default: its 13 clips × 30 s, the time to watch them",
    )
    min_answer_time_q2_s: float = Field(
        default=240.0, ge=0, description="questionnaire 2 likewise; default: its 8 clips × 30 s"
    )
    max_trap_failures: int = Field(default=0, ge=0, description="more failed (or unanswered) trap questions is invalid")
    require_licence: bool = Field(default=True, description="a participant without a driving licence is invalid")
    negative_items: Literal["negate", "reverse"] = Field(
        default="negate",
        description="negatively worded indicators: `negate` — the option enters its sum as a negative value (the "
        "paper's rule); `reverse` — as scale_min + scale_max − option",
    )
    cautious_below: float = Field(default=-4.0, description="S below this: cautious")
    risky_above: float = Field(default=5.0, description="S above this: risky")
    groups: dict[str, list[str]] = Field(
        default_factory=lambda: {k: list(v) for k, v in GROUPS.items()},
        description="ranking groups: name → clips, in display order",
    )
    alpha: float = Field(default=0.05, gt=0, lt=1, description="significance level (of the adjusted p)")
    posthoc: Literal["wilcoxon", "conover", "nemenyi"] = Field(
        default="wilcoxon",
        description="pairwise test of a group's clips: `wilcoxon` — Wilcoxon signed-rank per pair (scipy), Holm; "
        "`conover` — Conover's test on the Friedman ranks (scikit-posthocs), Holm; `nemenyi` — Nemenyi's "
        "studentized-range test (scikit-posthocs), single-step, no further adjustment",
    )
    holm_scope: Literal["group", "all"] = Field(
        default="group",
        description="Holm over the pairs of each group, or over all pairs of all groups (not used by `nemenyi`)",
    )
    wilcoxon_method: Literal["auto", "exact", "asymptotic"] = Field(
        default="auto",
        description="scipy.stats.wilcoxon method (auto: exact without ties up to 50 pairs; with ties, "
        "exhaustive permutations up to 13 pairs, else the normal approximation)",
    )
    wilcoxon_zero_method: Literal["wilcox", "pratt", "zsplit"] = Field(
        default="wilcox", description="zero differences (none in complete rankings): wilcox drops them"
    )
    wilcoxon_correction: bool = Field(default=False, description="continuity correction of the normal approximation")
    confidence: float = Field(default=0.95, gt=0, lt=1, description="level of the correlation intervals")

    @field_validator("groups")
    @classmethod
    def _known_clips(cls, value: dict[str, list[str]]) -> dict[str, list[str]]:
        out = {}
        for name, clips in value.items():
            upper = [c.upper() for c in clips]
            unknown = [c for c in upper if c not in CLIPS]
            if unknown:
                raise ValueError(f"group {name}: unknown clip(s) {unknown}; expected some of {list(CLIPS)}")
            if len(set(upper)) != len(upper) or len(upper) < 2:
                raise ValueError(f"group {name}: needs two or more distinct clips")
            out[name.lower()] = upper
        return out

    @model_validator(mode="after")
    def _ranges(self) -> HumanEvalSection:
        if self.scale_min >= self.scale_max:
            raise ValueError("scale_min must be below scale_max")
        if self.score_min >= self.score_max:
            raise ValueError("score_min must be below score_max")
        if self.cautious_below > self.risky_above:
            raise ValueError("cautious_below must not exceed risky_above")
        return self
