"""What the alignment framework loads: demonstrations, and the driver's short-term memory.

>>> from mad_data import load_demonstrations            # doctest: +SKIP
>>> demos = load_demonstrations("cautious")             # processed/demonstrations/cautious.jsonl
>>> demos[0].to_prompt_json()                           # one line of a driver prompt's EXAMPLE section
>>> demos.few_shot(2)                                   # the first two, as the EXAMPLE section lists them
>>> demos.coach_examples()                              # "Good example (01): {...}," lines for the coach

The framework's driver keeps its last driving behaviours in a queue of at most four: when a
fifth arrives the oldest leaves (newest in, oldest out). :class:`ShortTermMemory` is that queue,
and writes it the way the framework puts it into its messages (``json.dumps`` of the list, or
``null`` when empty, for the driver; the list's Python ``repr`` for the coach).
"""

from __future__ import annotations

import json
from collections import deque
from collections.abc import Iterable, Iterator
from pathlib import Path

from pydantic import ValidationError

from mad_data.core.catalog import Processed
from mad_data.core.errors import InputError
from mad_data.core.files import jsonl_objects
from mad_data.core.records import MemoryUnit
from mad_data.demos.records import Demonstration, PromptUnit, prompt_json

__all__ = ["Demonstrations", "ShortTermMemory", "coach_examples", "few_shot", "load_demonstrations", "prompt_json"]

#: the framework's short-term memory holds up to four driving behaviours
MEMORY_CAPACITY = 4
_TRIPLE = {"Situation", "Reasoning", "Action"}


def few_shot(units: Iterable[MemoryUnit], k: int | None = None) -> str:
    """The first ``k`` units (all when None) as a driver prompt lists them: one JSON object per
    line, each followed by a comma."""
    if k is not None and k < 0:
        raise ValueError("k must be at least 0")
    chosen = list(units)[:k] if k is not None else list(units)
    return "\n".join(prompt_json(u) + "," for u in chosen)


def coach_examples(units: Iterable[MemoryUnit]) -> str:
    """The units as a coach prompt lists them: ``Good example (01): {...},`` lines."""
    return "\n".join(f"Good example ({n:02d}): {prompt_json(u)}," for n, u in enumerate(units, 1))


class Demonstrations(list):
    """A list of demonstrations (``Demonstration`` or plain ``PromptUnit`` records) with the
    framework's renderings."""

    def few_shot(self, k: int | None = None) -> str:
        return few_shot(self, k)

    def coach_examples(self) -> str:
        return coach_examples(self)

    def memory_units(self) -> list[MemoryUnit]:
        """The bare Situation / Reasoning / Action records."""
        return [MemoryUnit(Situation=u.situation, Reasoning=u.reasoning, Action=u.action) for u in self]


def _resolve(style: str, path: str | Path | None) -> Path:
    if path is None:
        return Processed(Path("processed")).demonstrations(style)
    path = Path(path)
    if path.is_dir():  # a processed/ folder, or its demonstrations/ folder
        for candidate in (Processed(path).demonstrations(style), path / Processed(path).demonstrations(style).name):
            if candidate.is_file():
                return candidate
        return Processed(path).demonstrations(style)
    return path


def load_demonstrations(style: str, path: str | Path | None = None) -> Demonstrations:
    """The demonstrations of ``style`` (``cautious``, ``risky``; ``not-aligned`` has none).

    ``path``: a JSONL file, a ``processed/`` folder, or its ``demonstrations/`` folder; default
    ``processed/demonstrations/<style>.jsonl`` below the working directory. A line holding only
    ``Situation``, ``Reasoning`` and ``Action`` (as ``mad-data prompts --extract`` writes) is read
    as a bare unit; any other line must be a whole demonstration record."""
    if style == "not-aligned":
        return Demonstrations()
    if style not in ("cautious", "risky"):
        raise InputError(None, f"unknown style {style!r}; expected cautious, risky or not-aligned", field="style")
    file = _resolve(style, path)
    if not file.is_file():
        raise InputError(file, "demonstrations not found (run `mad-data build`, or give the file)")
    try:
        lines = file.read_bytes().decode("utf-8-sig").split("\n")
    except UnicodeDecodeError:
        raise InputError(file, "not UTF-8 text") from None
    found = Demonstrations()
    for number, data in jsonl_objects(file, lines, comments=False):
        try:
            unit = PromptUnit.model_validate(data) if set(data) == _TRIPLE else Demonstration.model_validate(data)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise InputError(
                file, first["msg"], line=number, field=".".join(str(p) for p in first["loc"]) or None
            ) from None
        if isinstance(unit, Demonstration) and unit.style != style:
            raise InputError(file, f"a {unit.style} demonstration in the {style} file", line=number, field="style")
        found.append(unit)
    return found


class ShortTermMemory:
    """The driver's last driving behaviours, at most ``capacity``: newest in, oldest out."""

    def __init__(self, capacity: int = MEMORY_CAPACITY, units: Iterable[MemoryUnit | dict] = ()) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self._capacity = capacity
        self._units: deque[MemoryUnit] = deque(maxlen=capacity)
        for unit in units:
            self.add(unit)

    @property
    def capacity(self) -> int:
        return self._capacity

    def add(self, unit: MemoryUnit | dict) -> MemoryUnit | None:
        """Remember ``unit`` (a record, or a dict such as the driver's parsed answer); return the
        behaviour that fell out, if the memory was full."""
        if not isinstance(unit, MemoryUnit):
            unit = MemoryUnit.model_validate(unit)
        evicted = self._units[0] if len(self._units) == self.capacity else None
        self._units.append(unit)
        return evicted

    def clear(self) -> None:
        self._units.clear()

    @property
    def units(self) -> tuple[MemoryUnit, ...]:
        """Oldest first."""
        return tuple(self._units)

    @property
    def full(self) -> bool:
        return len(self._units) == self.capacity

    def __len__(self) -> int:
        return len(self._units)

    def __iter__(self) -> Iterator[MemoryUnit]:
        return iter(self._units)

    def dicts(self) -> list[dict]:
        return [{"Situation": u.situation, "Reasoning": u.reasoning, "Action": u.action.value} for u in self._units]

    def driver_message(self) -> str:
        """As the framework's driver message carries it: ``json.dumps`` of the list, ``null`` when empty."""
        return json.dumps(self.dicts() or None)

    def coach_message(self) -> str:
        """As the framework's coach message carries it: the Python ``repr`` of the list."""
        return str(self.dicts())

    def to_prompt(self) -> str:
        """One framework JSON line per behaviour, oldest first."""
        return "\n".join(prompt_json(u) for u in self._units)
