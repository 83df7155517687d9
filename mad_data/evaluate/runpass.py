"""What a registered metric's function sees of one run (:mod:`mad_data.evaluate.registry`): its
samples (:class:`RunSamples`, a :class:`~mad_data.evaluate.registry.Metric`'s), or the run as
read with them (:class:`RunPass`, a :class:`~mad_data.evaluate.registry.MultiMetric`'s). Apart
from the registry, so a function's module can name them without importing the registry that
names the function."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the run as read: only a MultiMetric's function looks at it
    from mad_data.core.options.evaluate import EvaluateSection
    from mad_data.evaluate.layout import RunSpec
    from mad_data.evaluate.readers import Problems
    from mad_data.evaluate.timebase import Collision, RunData


@dataclass(frozen=True)
class RunSamples:
    """One run's valid samples, as the metric functions see them: speeds m/s, pedals 0–100 %,
    ``moving`` by ``stationary_speed_mps``; ``t`` the time base (None when the run has none)."""

    speed_mps: np.ndarray
    throttle_pct: np.ndarray
    brake_pct: np.ndarray
    moving: np.ndarray
    t: np.ndarray | None
    pedal_pressed_pct: float


@dataclass
class RunPass:
    """What a :class:`MultiMetric`'s function sees: the run as read (``record``: its record so
    far, read only) and its samples. The distance pass leaves here what the run's own tables
    (steps, minutes, collisions) take from it: the cumulative distance along the samples by
    ``distance_source`` and the counted collisions."""

    spec: RunSpec
    options: EvaluateSection
    data: RunData
    samples: RunSamples
    problems: Problems
    notes: list[str]
    record: Mapping
    cumulative: np.ndarray | None = None
    counted: list[Collision] = field(default_factory=list)
