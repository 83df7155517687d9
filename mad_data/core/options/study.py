"""The study's own tables of ``mad-data.toml``: its name and roster (``[study]``), how per-driver
means treat a stopped car (``[driver_stats]``), the MDSI answers and key (``[mdsi]``), and the
driving side of a label (``[style]``). Declarations and validators only, like every module of
``core/options/``; the composed file is :class:`mad_data.study_plan.config.Config`."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mad_data.core.options import OptionsModel


class StudySection(OptionsModel):
    name: str = Field(default="unnamed study", description="the study's name, shown in reports")
    drivers: str = Field(
        default="drivers.csv",
        description=(
            "CSV with columns driver_id, group and optional can_log, label (``risky``, ``cautious`` or "
            "empty: a label given by hand) and mdsi/interview columns."
        ),
    )


class DriverStatsSection(OptionsModel):
    """How per-driver means treat a stopped car.

    ``include`` (default): every sample counts, stops at lights included; the study reports the
    human drivers' average speed over the drive (6.40 m/s over a 5.7 km urban route is about
    15 minutes, stops included). ``exclude``: samples below ``stationary_speed_mps`` are dropped,
    as the paper does for the agents' metrics."""

    stationary: Literal["include", "exclude"] = Field(
        default="include",
        description="``include``: every sample with a speed counts, stops at red lights included (the study's "
        "human average speed); ``exclude``: samples below ``stationary_speed_mps`` are left out of all means",
    )
    stationary_speed_mps: float = Field(default=0.1, ge=0, description="threshold for ``exclude``, m/s")


class MdsiSection(OptionsModel):
    """MDSI answers, the scoring key, and how a self-reported style is read from the scores."""

    answers: str = Field(
        default="mdsi/answers.csv",
        description="one row per driver: ``driver_id`` then one column per item, integers 1-6, empty for unanswered",
    )
    key: str = Field(default="mdsi/key.csv", description="the scoring key: ``item,factor,reverse``")
    min_answered: float = Field(
        default=0.75, gt=0, le=1, description="a factor with fewer than this fraction of its items answered is missing"
    )
    style_rule: Literal["threshold", "dominant"] = Field(
        default="threshold",
        description=(
            "``threshold``: the risky (cautious) group mean is at least ``style_threshold`` and above the "
            "other group's; ``dominant``: the style of the driver's single highest factor"
        ),
    )
    style_threshold: float = Field(
        default=4.0,
        ge=1,
        le=6,
        description="for ``threshold``: the least risky (cautious) score, on the 1-6 scale, for that style",
    )


class StyleSection(OptionsModel):
    """The driving side of a label: which outlier test decides, and its parameters.

    All three tests are computed and reported; ``speed_test`` is the one the label uses. The
    default, the generalised ESD (Grubbs' test iterated), suits a cohort of a few dozen drivers
    with several outliers on both sides, where one extreme driver inflates the standard
    deviation enough to hide the next (masking) under a plain z-score."""

    speed_test: Literal["esd", "z", "iqr"] = Field(
        default="esd",
        description="the outlier test the label uses: ``esd`` (generalised ESD), ``z``, ``iqr``; all three are reported",
    )
    alpha: float = Field(default=0.05, gt=0, lt=1, description="significance level of the generalised ESD")
    max_outliers: int | None = Field(
        default=None,
        ge=1,
        description="upper bound on outliers for the generalised ESD; default: a quarter of the cohort",
    )
    z_threshold: float = Field(default=2.0, gt=0, description="for ``z``: standard deviations from the cohort mean")
    iqr_k: float = Field(default=1.5, gt=0, description="for ``iqr``: interquartile ranges beyond the quartiles")
    throttle_rule: Literal["above_mean", "outlier", "ignore"] = Field(
        default="above_mean",
        description=(
            "``above_mean``: a risky label also needs throttle above the cohort mean (cautious: below); "
            "``outlier``: throttle must be an outlier too; ``ignore``: speed alone decides"
        ),
    )
    require_questionnaire: bool = Field(
        default=True,
        description=(
            "``true``: a label needs the MDSI self-report to agree with the driving; ``false``: the outlier "
            "tests alone decide (for studies without MDSI answers)"
        ),
    )
