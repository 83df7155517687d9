"""Leave-one-driver-out cross-validation of the action mapping's weights over hand-labelled units.

The lexicon's weights (``min_action_score``, ``condition_prior``, the clause modifiers, all
:class:`~mad_data.core.options.demos.DemosSection` fields) are chosen on labelled units. To estimate how
a choice made that way does on a driver never seen, each driver is held out in turn: the setting
of the grid that gets most units right on the other drivers is chosen (ties: the one listed first,
so the defaults win a tie when they come first) and scored on the held-out driver's units. The sum
over the folds is the estimate; which setting each fold chose shows whether the choice is stable.
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action

#: the weights searched by default: each around its default (listed first, so a tie keeps it)
GRID: dict[str, tuple[float, ...]] = {
    "min_action_score": (0.5, 0.3, 0.8),
    "condition_prior": (0.5, 0.3, 0.8),
    "other_subject_weight": (0.2, 0.1, 0.4),
    "conditional_weight": (0.5, 0.3, 0.8),
}


@dataclass(frozen=True)
class CrossValidation:
    right: int  # held-out units the fold's chosen setting got right, summed over the folds
    total: int
    defaults_right: int  # the default weights on all units (no choice made)
    chosen: Counter  # setting (as "key=value, …") → how many folds chose it
    per_driver: dict[str, tuple[int, int]]  # driver → (right, total) held out

    @property
    def share(self) -> float:
        return self.right / self.total if self.total else 0.0


def settings(grid: dict[str, tuple[float, ...]]) -> list[dict[str, float]]:
    """Every combination of the grid's values, the first values' combination first."""
    keys = list(grid)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*(grid[k] for k in keys))]


def cross_validate(labelled: list[tuple[dict, object]], grid: dict[str, tuple[float, ...]] = GRID) -> CrossValidation:
    """Nested leave-one-driver-out estimate over ``labelled`` (label row, unit) pairs: each fold
    chooses the grid setting best on the other drivers and is scored on its own."""
    candidates = settings(grid)
    drivers = sorted({row["driver_id"] for row, _ in labelled})
    # right[d][j]: units of driver d that setting j maps to their label
    right = {d: [0] * len(candidates) for d in drivers}
    total = Counter(row["driver_id"] for row, _ in labelled)
    for j, values in enumerate(candidates):
        options = DemosSection(**values)
        for row, unit in labelled:
            got = map_action(unit.text_en, unit.text_zh, options, unit.condition).action
            right[row["driver_id"]][j] += got == row["action"]
    overall = [sum(right[d][j] for d in drivers) for j in range(len(candidates))]
    estimate, chosen, per_driver = 0, Counter(), {}
    for d in drivers:
        others = [overall[j] - right[d][j] for j in range(len(candidates))]
        j = others.index(max(others))
        estimate += right[d][j]
        chosen[", ".join(f"{k}={v}" for k, v in candidates[j].items())] += 1
        per_driver[d] = (right[d][j], total[d])
    defaults = DemosSection()
    defaults_right = sum(
        map_action(u.text_en, u.text_zh, defaults, u.condition).action == row["action"] for row, u in labelled
    )
    return CrossValidation(estimate, len(labelled), defaults_right, chosen, per_driver)
