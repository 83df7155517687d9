"""What a mean per condition is, said in its label. A condition's throttle can be the mean over
every moving sample of its runs pooled (runs with more samples weigh more), the mean of its runs'
means (each run weighs the same: the unit the comparisons test), or the mean of the runs'
per-minute means; the three differ, so no table heads any of them just "throttle (%)".
The paper's own units sit beside the project's (SI inside, ``docs/report.md``)."""

from __future__ import annotations

from mad_data.evaluate.registry import MEAN_OF_RUN_MEANS, POOLED_OVER_MOVING_SAMPLES

# the pooling rules' own labels (mad_data.evaluate.registry), so a column says how it pooled
POOLED = POOLED_OVER_MOVING_SAMPLES.label
RUN_MEANS = MEAN_OF_RUN_MEANS.label
MINUTE_RUN_MEANS = "mean of runs' per-minute means"
SD_RUN_MEANS = "sd of run means"

#: m/s → km/h (the paper's speed unit: "the speed limit is km/h")
KMH_PER_MPS = 3.6


def label(channel: str, estimand: str) -> str:
    """``throttle, pooled over moving samples``: the header text before the unit."""
    return f"{channel}, {estimand}"


def kmh(mps: float | None) -> float | None:
    return None if mps is None else mps * KMH_PER_MPS


def per_m(per_km: float | None) -> float | None:
    """A rate per km as the paper gives it, per metre."""
    return None if per_km is None else per_km / 1000.0
