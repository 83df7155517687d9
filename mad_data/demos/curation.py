"""Curation files: one JSON object per line that pins, drops or rewrites a unit. Curation wins
over the automatic choice, and what it did is recorded in the demonstration's provenance."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from mad_data.core.errors import InputError
from mad_data.core.files import jsonl_objects
from mad_data.demos.records import CurationEntry, ScoredUnit
from mad_data.demos.situation import situation_problem
from mad_data.demos.structure import condition_label


@dataclass
class Curation:
    source: str
    pins: list[tuple[CurationEntry, int]] = field(default_factory=list)
    drops: dict[str, tuple[CurationEntry, int]] = field(default_factory=dict)
    rewrites: dict[str, list[tuple[CurationEntry, int]]] = field(default_factory=dict)


def _entry(path: Path, data: dict, number: int, known_units: set[str] | None) -> CurationEntry:
    try:
        entry = CurationEntry.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise InputError(
            path, first["msg"], line=number, field=".".join(str(p) for p in first["loc"]) or None
        ) from None
    if known_units is not None and entry.unit not in known_units:
        raise InputError(path, f"no unit {entry.unit!r} (see units.parquet for the ids)", line=number, field="unit")
    return entry


def _add(curation: Curation, pinned: dict[str, int], entry: CurationEntry, path: Path, number: int) -> None:
    """File ``entry`` under its operation; a unit both pinned and dropped, or pinned twice, is an error."""
    if entry.op == "rewrite":
        if entry.situation is None and entry.reasoning is None and entry.action is None:
            raise InputError(path, "a rewrite needs Situation, Reasoning or Action", line=number)
        curation.rewrites.setdefault(entry.unit, []).append((entry, number))
    elif entry.op == "drop":
        if entry.unit in pinned:
            raise InputError(path, f"unit {entry.unit!r} is pinned on line {pinned[entry.unit]}", line=number)
        curation.drops[entry.unit] = (entry, number)
    else:
        if entry.unit in curation.drops:
            raise InputError(
                path, f"unit {entry.unit!r} is dropped on line {curation.drops[entry.unit][1]}", line=number
            )
        if entry.unit in pinned:
            raise InputError(path, f"unit {entry.unit!r} is pinned already on line {pinned[entry.unit]}", line=number)
        pinned[entry.unit] = number
        curation.pins.append((entry, number))


def read_curation(path: str | Path, known_units: set[str] | None = None, source: str | None = None) -> Curation:
    """Read a curation file: one JSON object per line (blank lines and ``#`` lines skipped)."""
    path = Path(path)
    source = source or path.name
    if not path.is_file():
        raise InputError(path, "curation file not found (demos.curation)")
    try:
        lines = path.read_bytes().decode("utf-8-sig").split("\n")
    except UnicodeDecodeError:
        raise InputError(path, "not UTF-8 text") from None
    curation = Curation(source)
    pinned: dict[str, int] = {}
    for number, data in jsonl_objects(path, lines):
        _add(curation, pinned, _entry(path, data, number, known_units), path, number)
    return curation


def apply_rewrites(scored: ScoredUnit, curation: Curation | None) -> ScoredUnit:
    """``scored`` with the curation file's rewrites of it applied, each noted with its line."""
    if curation is None or scored.unit.unit_id not in curation.rewrites:
        return scored
    update: dict = {}
    notes = []
    for entry, number in curation.rewrites[scored.unit.unit_id]:
        changed = []
        if entry.situation is not None:
            update.update(situation=entry.situation, situation_source="curation")
            changed.append("Situation")
        if entry.reasoning is not None:
            update["reasoning"] = entry.reasoning
            changed.append("Reasoning")
        if entry.action is not None:
            update.update(action=entry.action.value, action_confidence=1.0, unmapped_reason=None)
            changed.append("Action")
        notes.append(f"rewritten {', '.join(changed)} ({curation.source}:{number})")
    update["curation"] = "; ".join(filter(None, [scored.curation, *notes]))
    if "situation" in update or "reasoning" in update:
        unit = scored.unit
        language = "en" if unit.text_en else unit.language
        update["situation_problem"] = situation_problem(
            update.get("situation", scored.situation),
            update.get("reasoning", scored.reasoning),
            condition_label(unit.condition, language),
            language,
        )
    return scored.model_copy(update=update)
