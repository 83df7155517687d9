"""The sample's MDSI answers and its own scoring key.

The official MDSI items and their assignment to factors come with the licensed questionnaire,
so the sample uses neutral item ids (``M01``–``M44``) and a key of its own: the eight factors
with the official number of items each, items shuffled, a few reverse-keyed. Answers are
integers on the 1–6 scale, drawn around a level per factor that follows what the driver claims.
"""

from __future__ import annotations

import random

from mad_data.sample.roster import SampleDriver

#: factor → number of items, 44 in all
FACTORS = {
    "dissociative": 8,
    "anxious": 8,
    "risky": 5,
    "angry": 4,
    "high-velocity": 6,
    "distress-reduction": 4,
    "patient": 4,
    "careful": 5,
}
ITEMS = tuple(f"M{n:02d}" for n in range(1, 45))

#: mean answer per factor for each claimed style (1 = not at all, 6 = very much)
LEVELS = {
    "risky": {"risky": 5.0, "high-velocity": 5.1, "patient": 2.3, "careful": 2.5, "angry": 3.8},
    "cautious": {"risky": 1.7, "high-velocity": 1.8, "patient": 5.0, "careful": 5.2, "anxious": 3.6},
    "none": {"risky": 2.9, "high-velocity": 3.0, "patient": 3.1, "careful": 3.2},
}


def key(seed: int) -> list[tuple[str, str, bool]]:
    """``(item, factor, reverse_keyed)`` for every item, sorted by item."""
    rng = random.Random(f"{seed}:mdsi-key")
    items = list(ITEMS)
    rng.shuffle(items)
    rows: list[tuple[str, str, bool]] = []
    position = 0
    for factor, count in FACTORS.items():
        chosen = items[position : position + count]
        position += count
        reverse = set(chosen[:1]) if factor in ("patient", "careful", "high-velocity") else set()
        rows.extend((item, factor, item in reverse) for item in chosen)
    return sorted(rows)


def answers(driver: SampleDriver, seed: int) -> dict[str, int]:
    rng = random.Random(f"{seed}:mdsi:{driver.driver_id}")
    levels = LEVELS[driver.claims]
    result = {}
    for item, factor, reverse in key(seed):
        level = levels.get(factor, 3.0)
        value = min(6, max(1, round(rng.gauss(level, 0.7))))
        result[item] = 7 - value if reverse else value
    return result


def key_csv(seed: int) -> str:
    lines = ["item,factor,reverse"]
    lines += [f"{item},{factor},{int(reverse)}" for item, factor, reverse in key(seed)]
    return "\n".join(lines) + "\n"


def answers_csv(drivers: list[SampleDriver], seed: int) -> str:
    lines = ["driver_id," + ",".join(ITEMS)]
    for driver in drivers:
        row = answers(driver, seed)
        lines.append(driver.driver_id + "," + ",".join(str(row[item]) for item in ITEMS))
    return "\n".join(lines) + "\n"
