"""A cue found in a unit's text, weighted by its clause (shared by :mod:`mad_data.demos.cues` and
the language modules it calls, so neither imports the other)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Hit:
    label: str
    start: int
    end: int
    text: str
    weight: float  # after clause modifiers
    language: str
    note: str = ""  # which modifier applied
    habit: float = -1.0  # the weight without the conditional and hedge factors (-1: the same)

    @property
    def habit_weight(self) -> float:
        return self.weight if self.habit < 0 else self.habit
