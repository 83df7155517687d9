"""Who is in the synthetic sample study, and what each drive is calibrated to.

The five labelled drivers carry the study's published figures exactly; the other nineteen are
spread around the cohort so that the cohort means come out at 6.40 m/s and 23.09 %.
A few drivers claim a style in the questionnaire that their driving does not show.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Literal

Style = Literal["risky", "cautious", "none"]

COHORT_SPEED_MPS = 6.40
COHORT_THROTTLE_PCT = 23.09

#: driver id → (speed m/s, throttle %, driving style) for the drivers the study singles out
PUBLISHED = {
    "D03": (7.73, 29.09, "risky"),
    "D11": (7.50, 24.42, "risky"),
    "D17": (7.41, 24.37, "risky"),
    "D08": (5.15, 21.00, "cautious"),
    "D20": (5.28, 21.34, "cautious"),
}

#: drivers whose questionnaire claims a style their driving does not show
CLAIMS_WITHOUT_DRIVING = {"D05": "risky", "D14": "cautious", "D22": "risky"}

PROFESSIONAL = {"D02", "D06", "D11", "D13", "D16", "D19", "D20", "D23"}

#: log format per driver, cycling through the python-can formats the sample ships
FORMATS = ("blf", "asc.gz", "log.gz")


@dataclass(frozen=True)
class SampleDriver:
    driver_id: str
    group: Literal["ordinary", "professional"]
    speed_mps: float  # calibrated mean speed of the drive
    throttle_pct: float  # calibrated mean throttle of the drive
    drives: Style  # style the driving shows
    claims: Style  # style the questionnaire reports
    log_suffix: str

    @property
    def can_log(self) -> str:
        return f"can/{self.driver_id}.{self.log_suffix}"


def roster(seed: int = 20240624) -> list[SampleDriver]:
    """The 24 sample drivers, deterministically."""
    rng = random.Random(seed)
    ids = [f"D{n:02d}" for n in range(1, 25)]
    others = [d for d in ids if d not in PUBLISHED]
    n = len(ids)
    speed_sum = n * COHORT_SPEED_MPS - sum(v[0] for v in PUBLISHED.values())
    throttle_sum = n * COHORT_THROTTLE_PCT - sum(v[1] for v in PUBLISHED.values())
    speeds = _spread(rng, len(others), speed_sum, sd=0.14, decimals=4)
    throttles = _spread(rng, len(others), throttle_sum, sd=0.45, decimals=4)
    table = dict(PUBLISHED)
    for driver_id, speed, throttle in zip(others, speeds, throttles, strict=True):
        table[driver_id] = (speed, throttle, "none")
    drivers = []
    for index, driver_id in enumerate(ids):
        speed, throttle, drives = table[driver_id]
        claims = CLAIMS_WITHOUT_DRIVING.get(driver_id, drives)
        drivers.append(
            SampleDriver(
                driver_id=driver_id,
                group="professional" if driver_id in PROFESSIONAL else "ordinary",
                speed_mps=speed,
                throttle_pct=throttle,
                drives=drives,
                claims=claims,
                log_suffix=FORMATS[index % len(FORMATS)],
            )
        )
    return drivers


def _spread(rng: random.Random, count: int, total: float, sd: float, decimals: int) -> list[float]:
    """``count`` values near ``total / count`` that add up to ``total`` at ``decimals``."""
    mean = total / count
    offsets = [rng.gauss(0.0, sd) for _ in range(count)]
    shift = sum(offsets) / count
    values = [round(mean + o - shift, decimals) for o in offsets]
    values[-1] = round(total - sum(values[:-1]), decimals)
    return values
