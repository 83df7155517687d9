"""Choosing the demonstrations: from the units of drivers labelled risky, the most
risky-sounding, confident ones; from cautious drivers', the most cautious-sounding; per condition
in turn, k per style (:class:`~mad_data.demos.options.DemosSection`). Pins of the curation file
come first; dropped units are never chosen."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field

from mad_data.core.errors import InputError
from mad_data.demos.curation import Curation, apply_rewrites
from mad_data.demos.injection import instruction_warnings
from mad_data.demos.lexicon import STYLES, UNMAPPED
from mad_data.demos.options import DemosSection
from mad_data.demos.records import Demonstration, DemoProvenance, ScoredUnit
from mad_data.demos.structure import condition_label, structure
from mad_data.interviews.conditions import KEYS
from mad_data.interviews.model import InterviewUnit


def _eligible(scored: ScoredUnit, style: str, options: DemosSection) -> str | None:
    """Why a unit of a ``style`` driver cannot be chosen automatically, or None."""
    unit = scored.unit
    if unit.sheet is not None and unit.sheet not in options.sheets:
        return f"sheet {unit.sheet!r} is not in demos.sheets"
    if unit.condition is None:
        return "no driving condition"
    if options.conditions and unit.condition not in options.conditions:
        return "condition not in demos.conditions"
    if (unit.text_en if options.language == "en" else unit.text_zh) is None:
        return f"no {options.language} text"
    if scored.action == UNMAPPED:
        return f"unmapped: {scored.unmapped_reason}"
    if scored.situation_problem:
        return f"no stated situation: {scored.situation_problem}"
    if scored.action_confidence < options.min_confidence:
        return f"confidence {scored.action_confidence:.3f} < demos.min_confidence {options.min_confidence}"
    toward = scored.style_score if style == "risky" else -scored.style_score
    if (options.style_cue == "toward" and toward <= 0) or (options.style_cue == "not_against" and toward < 0):
        return f"style-cue score {scored.style_score:+.3f} does not point to {style} (demos.style_cue = {options.style_cue})"
    return None


def _rank_key(scored: ScoredUnit, style: str):
    direction = scored.style_score if style == "risky" else -scored.style_score
    return (-direction, -scored.action_confidence, scored.unit.unit_id)


def selection_summary(options: DemosSection, style: str) -> str:
    parts = [
        f"k={options.k(style)}",
        f"per_condition={options.per_condition}",
        f"min_confidence={options.min_confidence}",
        f"style_cue={options.style_cue}",
        f"language={options.language}",
        f"sheets={','.join(options.sheets)}",
    ]
    if options.conditions:
        parts.append(f"conditions={','.join(options.conditions)}")
    if options.max_per_condition:
        parts.append(f"max_per_condition={options.max_per_condition}")
    if options.max_per_driver:
        parts.append(f"max_per_driver={options.max_per_driver}")
    if options.curation:
        parts.append(f"curation={options.curation}")
    return "; ".join(parts)


@dataclass
class Selection:
    demonstrations: dict[str, list[Demonstration]]
    scored: list[ScoredUnit]  # every unit, rewrites applied
    notes: dict[str, str]  # unit_id -> why (not) chosen
    warnings: list[str]


def _demonstration(
    scored: ScoredUnit, style: str, rank: int, chosen_by: str, options: DemosSection, curation: str | None
) -> Demonstration:
    unit = scored.unit
    language = options.language if (unit.text_en if options.language == "en" else unit.text_zh) else unit.language
    provenance = DemoProvenance(
        source=unit.source,
        line=unit.line,
        offset=unit.span_start,
        sheet=unit.sheet,
        cell=unit.cell,
        unit_id=unit.unit_id,
        span_start=unit.span_start,
        span_end=unit.span_end,
        driver_id=unit.driver_id,
        condition=unit.condition,
        zh_cell=unit.zh_cell,
        zh_line=unit.zh_line,
        zh_span_start=unit.zh_span_start,
        zh_span_end=unit.zh_span_end,
        curation=curation,
    )
    return Demonstration(
        Situation=scored.situation,
        Reasoning=scored.reasoning,
        Action=scored.action,
        style=style,
        rank=rank,
        driver_id=unit.driver_id,
        condition=unit.condition,
        condition_label=condition_label(unit.condition, language),
        action_confidence=scored.action_confidence,
        style_score=scored.style_score,
        chosen_by=chosen_by,
        selection=selection_summary(options, style),
        text=unit.text_en or unit.text,
        text_zh=unit.text_zh,
        situation_as_said=scored.situation_as_said,
        reasoning_as_said=scored.reasoning_as_said,
        facts=scored.facts,
        provenance=provenance,
    )


@dataclass
class _Picks:
    """The demonstrations of one style chosen so far, with the counts per condition and per driver
    that ``max_per_condition`` and ``max_per_driver`` cap."""

    style: str
    options: DemosSection
    notes: dict[str, str]
    picked: list[Demonstration] = field(default_factory=list)
    taken: set[str] = field(default_factory=set)
    per_condition: Counter = field(default_factory=Counter)
    per_driver: Counter = field(default_factory=Counter)

    def full(self) -> bool:
        return len(self.picked) >= self.options.k(self.style)

    def add(self, scored: ScoredUnit, chosen_by: str, curation: str | None, note: str) -> None:
        unit = scored.unit
        self.picked.append(_demonstration(scored, self.style, len(self.picked) + 1, chosen_by, self.options, curation))
        self.taken.add(unit.unit_id)
        self.per_condition[unit.condition] += 1
        self.per_driver[unit.driver_id] += 1
        self.notes[unit.unit_id] = note

    def allowed(self, scored: ScoredUnit) -> bool:
        options = self.options
        return (
            options.max_per_condition is None or self.per_condition[scored.unit.condition] < options.max_per_condition
        ) and (options.max_per_driver is None or self.per_driver[scored.unit.driver_id] < options.max_per_driver)

    def take(self, scored: ScoredUnit) -> None:
        self.add(scored, "automatic", scored.curation, f"{self.style}: chosen, rank {len(self.picked) + 1}")


def _pin(picks: _Picks, by_id: dict[str, ScoredUnit], curation: Curation) -> None:
    """The curation file's pins of this style, in file order."""
    for entry, number in curation.pins:
        target = by_id[entry.unit]
        pin_style = entry.style or (target.driver_label if target.driver_label in STYLES else None)
        if pin_style is None:
            raise InputError(
                curation.source,
                f'driver {target.unit.driver_id} has no style label; give "style"',
                line=number,
                field="style",
            )
        if pin_style != picks.style:
            continue
        if target.action == UNMAPPED:
            raise InputError(
                curation.source,
                f"unit is unmapped ({target.unmapped_reason}); rewrite its Action to pin it",
                line=number,
            )
        note = "; ".join(filter(None, [target.curation, f"pinned ({curation.source}:{number})"]))
        picks.add(target, "pinned", note, f"{picks.style}: pinned")


def _candidates(picks: _Picks, scored: list[ScoredUnit], curation: Curation | None) -> list[ScoredUnit]:
    """The units of this style's drivers that may be chosen automatically, best first; why each
    other one may not goes into the notes."""
    style = picks.style
    candidates = []
    for s in scored:
        if s.driver_label != style or s.unit.unit_id in picks.taken:
            continue
        if curation is not None and s.unit.unit_id in curation.drops:
            picks.notes[s.unit.unit_id] = f"dropped ({curation.source}:{curation.drops[s.unit.unit_id][1]})"
            continue
        why = _eligible(s, style, picks.options)
        if why:
            picks.notes.setdefault(s.unit.unit_id, why)
            continue
        candidates.append(s)
    candidates.sort(key=lambda s: _rank_key(s, style))
    return candidates


def _take_best(picks: _Picks, candidates: list[ScoredUnit]) -> None:
    for s in candidates:
        if picks.full():
            break
        if picks.allowed(s):
            picks.take(s)


def _take_round_robin(picks: _Picks, candidates: list[ScoredUnit]) -> None:
    """The best allowed unit of each condition in turn, conditions in interview order, so the
    demonstrations cover different situations."""
    conditions = picks.options.conditions
    order = [c for c in KEYS if not conditions or c in conditions]
    queues = {c: [s for s in candidates if s.unit.condition == c] for c in order}
    while not picks.full() and any(queues.values()):
        for condition in order:
            if picks.full():
                break
            queue = queues[condition]
            index = next((i for i, s in enumerate(queue) if picks.allowed(s)), None)
            if index is None:
                queue.clear()
            else:
                picks.take(queue.pop(index))


def _choose(
    style: str,
    scored: list[ScoredUnit],
    by_id: dict[str, ScoredUnit],
    options: DemosSection,
    curation: Curation | None,
    notes: dict[str, str],
    warnings: list[str],
) -> list[Demonstration]:
    """The demonstrations of one style: the pins first, then the automatic choice."""
    k = options.k(style)
    picks = _Picks(style, options, notes)
    if curation is not None:
        _pin(picks, by_id, curation)
    if len(picks.picked) > k:
        warnings.append(
            f"demonstrations: {len(picks.picked)} {style} units pinned, more than demos.k_{style} = {k}; all pins kept"
        )
    candidates = _candidates(picks, scored, curation)
    if options.per_condition == "best":
        _take_best(picks, candidates)
    else:
        _take_round_robin(picks, candidates)
    for s in candidates:
        notes.setdefault(s.unit.unit_id, f"{style}: candidate, not chosen")
    if len(picks.picked) < k:
        warnings.append(f"demonstrations: only {len(picks.picked)} {style} unit(s) qualify, demos.k_{style} = {k}")
    return picks.picked


def select_demonstrations(
    units: list[InterviewUnit],
    labels: dict[str, str],
    options: DemosSection | None = None,
    curation: Curation | None = None,
) -> Selection:
    """Structure and score every unit, then choose k demonstrations per style.

    ``labels`` maps driver id → ``risky`` / ``cautious`` / ``unlabelled``. Deterministic: the
    ranking is by style-cue score (towards the style), then confidence, then unit id."""
    options = options or DemosSection()
    warnings: list[str] = []
    unknown = [c for c in options.conditions if c not in KEYS]
    if unknown:
        raise InputError(
            None, f"unknown condition(s) {unknown}; expected some of {list(KEYS)}", field="demos.conditions"
        )
    scored = [apply_rewrites(structure(u, options, labels.get(u.driver_id, "unlabelled")), curation) for u in units]
    by_id = {s.unit.unit_id: s for s in scored}
    if len(by_id) != len(scored):
        raise InputError(None, "two interview units share an id; are two files named alike?")
    notes: dict[str, str] = {}
    chosen = {style: _choose(style, scored, by_id, options, curation, notes, warnings) for style in STYLES}
    warnings += instruction_warnings(chosen)  # words an interview carries to the agent as orders
    return Selection(chosen, scored, notes, warnings)


UNIT_COLUMNS = (
    "unit_id",
    "driver_id",
    "group",
    "driver_label",
    "condition",
    "source",
    "sheet",
    "cell",
    "line",
    "span_start",
    "span_end",
    "zh_cell",
    "zh_line",
    "zh_span_start",
    "zh_span_end",
    "language",
    "alignment",
    "index",
    "marker",
    "heading",
    "speaker",
    "question",
    "text",
    "text_en",
    "text_zh",
    "situation",
    "reasoning",
    "situation_source",
    "situation_problem",
    "situation_as_said",
    "reasoning_as_said",
    "facts",
    "facts_problem",
    "action",
    "action_confidence",
    "unmapped_reason",
    "action_cues",
    "style_score",
    "risky_cues",
    "cautious_cues",
    "style_cues",
    "curation",
    "selection",
)


def units_rows(selection: Selection) -> list[dict]:
    """The rows of units.parquet, in unit order (source, then sheet/cell or line order as read)."""
    rows = []
    for s in selection.scored:
        u = s.unit
        rows.append(
            {
                "unit_id": u.unit_id,
                "driver_id": u.driver_id,
                "group": u.group,
                "driver_label": s.driver_label,
                "condition": u.condition,
                "source": u.source,
                "sheet": u.sheet,
                "cell": u.cell,
                "line": u.line,
                "span_start": u.span_start,
                "span_end": u.span_end,
                "zh_cell": u.zh_cell,
                "zh_line": u.zh_line,
                "zh_span_start": u.zh_span_start,
                "zh_span_end": u.zh_span_end,
                "language": u.language,
                "alignment": u.alignment,
                "index": u.index,
                "marker": u.marker,
                "heading": u.heading,
                "speaker": u.speaker,
                "question": u.question,
                "text": u.text,
                "text_en": u.text_en,
                "text_zh": u.text_zh,
                "situation": s.situation,
                "reasoning": s.reasoning,
                "situation_source": s.situation_source,
                "situation_problem": s.situation_problem,
                "situation_as_said": s.situation_as_said,
                "reasoning_as_said": s.reasoning_as_said,
                "facts": json.dumps(list(s.facts), ensure_ascii=False) if s.facts else None,
                "facts_problem": s.facts_problem,
                "action": s.action,
                "action_confidence": s.action_confidence,
                "unmapped_reason": s.unmapped_reason,
                "action_cues": " | ".join(s.action_cues),
                "style_score": s.style_score,
                "risky_cues": s.risky_cues,
                "cautious_cues": s.cautious_cues,
                "style_cues": " | ".join(s.style_cues),
                "curation": s.curation,
                "selection": selection.notes.get(u.unit_id, ""),
            }
        )
    return rows
