"""The unit of analysis of the comparisons between conditions: what one observation is.

- ``run`` (default): each scored run contributes one value per metric — its mean over its moving
  samples (speed, throttle, brake) and its study collision rate; the tests and intervals count
  runs. The run is the experimental unit: an agent's minutes within one run share its prompt, its
  traffic and its seed, so they are not independent.
- ``minute``: every per-minute mean with moving samples is one value. This treats the minutes of
  one run as independent observations (pseudo-replication): its p-values are too small and its
  intervals too narrow, and every output of it says so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

#: the per-sample means compared at either unit: metric → column (registered metrics, which the
#: per-minute bins also hold: a metric compared at minute level needs a per-minute column)
MEAN_METRICS = {"speed": "mean_speed_mps", "throttle": "mean_throttle_pct", "brake": "mean_brake_pct"}
#: the collision rate of each unit: a run's study rate; at minute level, the rate of the binned minutes
RATE_METRIC = {"run": "collisions_per_km_study", "minute": "collisions_per_km_binned_minutes"}
UNIT_LABELS = {
    "run": "run level: each run contributes one value per metric; the tests and intervals count runs",
    "minute": (
        "minute level: minutes treated as independent observations (pseudo-replication; the minutes of a run "
        "are not independent, so p-values are too small)"
    ),
}


def study_denominator_m(run: Mapping) -> float | None:
    """The distance the study rate of a run divides by: up to its last collision, or its whole
    distance when it had none (``rate_when_no_collisions = "zero"``); None without a study rate."""
    if run.get("collisions_per_m_study") is None:
        return None
    return run["study_rate_denominator_m"]


@dataclass(frozen=True)
class Units:
    """The observations of one unit of analysis, per condition."""

    unit: str
    runs: Sequence[Mapping]
    minutes: pd.DataFrame | Any  # the table held whole, or a fleet's FleetTable (read per condition)

    @property
    def label(self) -> str:
        return UNIT_LABELS[self.unit]

    @property
    def rate_metric(self) -> str:
        return RATE_METRIC[self.unit]

    @property
    def test_metrics(self) -> dict[str, str]:
        """The metrics of the rank tests, metric → the column of one observation; at run level the
        study collision rate is one of them (a minute has no rate of its own worth testing)."""
        if self.unit == "run":
            return {**MEAN_METRICS, "collisions_per_km_study": "collisions_per_km_study"}
        return dict(MEAN_METRICS)

    def _of(self, code: str) -> list[Mapping]:
        """The runs of ``code``, found in one pass over the fleet for every condition (the tests ask
        for a condition's values hundreds of times: a pass each was the comparisons' whole cost)."""
        groups = self.__dict__.get("_groups")
        if groups is None:
            groups = {}
            for run in self.runs:
                groups.setdefault(run["condition"], []).append(run)
            object.__setattr__(self, "_groups", groups)  # a cache of a frozen dataclass
        return groups.get(code, [])

    def values(self, code: str, metric: str) -> np.ndarray:
        """One value per observation of ``code`` for ``metric`` (a key of :attr:`test_metrics`)."""
        column = self.test_metrics[metric]
        if self.unit == "run":
            cache = self.__dict__.setdefault("_values", {})
            found = cache.get((code, column))
            if found is None:
                found = cache[(code, column)] = np.array(
                    [v for v in (r[column] for r in self._of(code)) if v is not None], dtype=np.float64
                )
            return found.copy()  # the callers' own array, as before
        return self._minute_arrays(code, ("moving_samples", column))[0].copy()

    def rate_rows(self, code: str) -> tuple[np.ndarray, np.ndarray]:
        """Per observation, collisions and the distance they are counted over (metres): a run's
        study numerator and denominator, or a minute's collisions and distance."""
        if self.unit == "run":
            pairs = [(r["collisions"], study_denominator_m(r)) for r in self._of(code)]
            pairs = [(c, d) for c, d in pairs if d is not None]
            return (
                np.array([c for c, _ in pairs], dtype=np.float64),
                np.array([d for _, d in pairs], dtype=np.float64),
            )
        collisions, distance = self._minute_arrays(code, ("collisions", "distance_m"))
        return collisions.copy(), distance.copy()

    def _minute_arrays(self, code: str, columns: tuple[str, str]) -> tuple[np.ndarray, ...]:
        """A condition's per-minute observations of ``columns``: (``moving_samples``, a mean) gives
        the mean of each minute with moving samples; (``collisions``, ``distance_m``) each minute's
        collisions and distance where it has one. Read once per condition and pair of columns,
        from a table held whole or only those columns from a fleet's spilled table
        (:class:`mad_data.evaluate.spill.FleetTable`)."""
        cache = self.__dict__.setdefault("_minute_values", {})
        found = cache.get((code, columns))
        if found is not None:
            return found
        if self.minutes.empty:
            found = (np.zeros(0), np.zeros(0)) if columns[0] == "collisions" else (np.zeros(0),)
        else:
            if isinstance(self.minutes, pd.DataFrame):
                rows = self.minutes[self.minutes["condition"] == code]
            else:
                rows = self.minutes.of(code, list(columns))
            if columns[0] == "collisions":
                rows = rows[rows["distance_m"].notna()]
                found = (rows["collisions"].to_numpy(dtype=np.float64), rows["distance_m"].to_numpy(dtype=np.float64))
            else:
                found = (rows[rows["moving_samples"] > 0][columns[1]].dropna().to_numpy(dtype=np.float64),)
        cache[(code, columns)] = found
        return found


def units_of(unit: str, runs: Sequence[Mapping], minutes) -> Units:
    """The observations at ``unit`` (``run`` or ``minute``), from the run records (scored runs
    only) and the per-minute table."""
    return Units(unit, [r for r in runs if r["status"] != "failed"], minutes)
