"""Choosing the demonstrations: from the units of drivers labelled risky, the most
risky-sounding, confident ones; from cautious drivers', the most cautious-sounding; per condition
in turn, k per style (:class:`~mad_data.core.options.demos.DemosSection`). Pins of the curation file
come first; dropped units are never chosen."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field

from mad_data.core.driving_conditions import KEYS
from mad_data.core.errors import InputError
from mad_data.core.options.demos import DemosSection
from mad_data.demos.curation import Curation, apply_rewrites
from mad_data.demos.evidence import style_evidence
from mad_data.demos.injection import instruction_warnings
from mad_data.demos.lexicon import STYLES, UNMAPPED
from mad_data.demos.ranking import Ranked, assess, out_of_scope
from mad_data.demos.records import Demonstration, DemoProvenance, ScoredUnit
from mad_data.demos.review import shortfall
from mad_data.demos.structure import condition_label, structure
from mad_data.interviews.model import InterviewUnit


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
    ranked: dict[str, list[Ranked]] = field(default_factory=dict)  # per style: its drivers' units judged, best first
    shortfall: dict[str, str] = field(default_factory=dict)  # per style with fewer than k: which drivers, what lacks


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
        style_evidence=style_evidence(unit, style, options),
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


def _candidates(picks: _Picks, scored: list[ScoredUnit], curation: Curation | None) -> list[Ranked]:
    """Every in-scope unit of this style's drivers, judged as a candidate: the acceptable ones best
    first, then the ones that are out; why each is out goes into the notes."""
    style = picks.style
    judged = []
    for s in scored:
        if s.driver_label != style:
            continue
        scope = out_of_scope(s, picks.options)
        if scope:
            picks.notes.setdefault(s.unit.unit_id, scope)
            continue
        if curation is not None and s.unit.unit_id in curation.drops:
            why = f"dropped ({curation.source}:{curation.drops[s.unit.unit_id][1]})"
            judged.append(Ranked(s, style, why))
            picks.notes[s.unit.unit_id] = why
            continue
        ranked = assess(s, style, picks.options)
        if ranked.out and s.unit.unit_id not in picks.taken:
            picks.notes.setdefault(s.unit.unit_id, ranked.out)
        judged.append(ranked)
    judged.sort(key=lambda r: (r.out is not None, r.key))
    return judged


def _take_best(picks: _Picks, candidates: list[Ranked]) -> None:
    for r in candidates:
        if picks.full():
            break
        if picks.allowed(r.scored):
            picks.take(r.scored)


def _take_round_robin(picks: _Picks, candidates: list[Ranked]) -> None:
    """Tier by tier (:attr:`~mad_data.demos.ranking.Ranked.tier`: style evidence, then fewer
    flags), the best allowed unit of each condition in turn,
    conditions in interview order, so the demonstrations cover different situations without a
    flagged unit going before a clean one."""
    conditions = picks.options.conditions
    order = [c for c in KEYS if not conditions or c in conditions]
    for tier in sorted({r.tier for r in candidates}):
        queues = {c: [r for r in candidates if r.scored.unit.condition == c and r.tier == tier] for c in order}
        while not picks.full() and any(queues.values()):
            for condition in order:
                if picks.full():
                    break
                queue = queues[condition]
                index = next((i for i, r in enumerate(queue) if picks.allowed(r.scored)), None)
                if index is None:
                    queue.clear()
                else:
                    picks.take(queue.pop(index).scored)


def _choose(
    style: str,
    scored: list[ScoredUnit],
    by_id: dict[str, ScoredUnit],
    options: DemosSection,
    curation: Curation | None,
    notes: dict[str, str],
    warnings: list[str],
) -> tuple[list[Demonstration], list[Ranked]]:
    """The demonstrations of one style (the pins first, then the best candidates) and every
    candidate judged, in rank order."""
    k = options.k(style)
    picks = _Picks(style, options, notes)
    if curation is not None:
        _pin(picks, by_id, curation)
    if len(picks.picked) > k:
        warnings.append(
            f"demonstrations: {len(picks.picked)} {style} units pinned, more than demos.k_{style} = {k}; all pins kept"
        )
    judged = _candidates(picks, scored, curation)
    acceptable = [r for r in judged if r.out is None and r.scored.unit.unit_id not in picks.taken]
    if options.per_condition == "best":
        _take_best(picks, acceptable)
    else:
        _take_round_robin(picks, acceptable)
    for r in acceptable:
        flags = f" ({'; '.join(r.flags)})" if r.flags else ""
        notes.setdefault(r.scored.unit.unit_id, f"{style}: candidate, not chosen{flags}")
    seen = {r.scored.unit.unit_id for r in judged}
    judged += [Ranked(by_id[u], style, None, 0.0, ("pinned",)) for u in picks.taken if u not in seen]
    return picks.picked, judged


def select_demonstrations(
    units: list[InterviewUnit],
    labels: dict[str, str],
    options: DemosSection | None = None,
    curation: Curation | None = None,
) -> Selection:
    """Structure and score every unit, then choose k demonstrations per style.

    ``labels`` maps driver id → ``risky`` / ``cautious`` / ``unlabelled``. Deterministic: the
    candidates are ranked by :mod:`mad_data.demos.ranking` (flags, quality, unit id). A style
    that gets fewer than k is in ``shortfall`` (and the warnings), and every demonstration of it
    carries the line in ``provenance.shortfall``."""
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
    chosen, ranked, short = {}, {}, {}
    for style in STYLES:
        chosen[style], ranked[style] = _choose(style, scored, by_id, options, curation, notes, warnings)
        drivers = [d for d, label in labels.items() if label == style]
        line = shortfall(style, options.k(style), len(chosen[style]), ranked[style], drivers)
        if line:
            short[style] = line
            warnings.append(line)
            chosen[style] = [_short(d, line) for d in chosen[style]]
    warnings += instruction_warnings(chosen)  # words an interview carries to the agent as orders
    return Selection(chosen, scored, notes, warnings, ranked, short)


def _short(demonstration: Demonstration, line: str) -> Demonstration:
    provenance = demonstration.provenance.model_copy(update={"shortfall": line})
    return demonstration.model_copy(update={"provenance": provenance})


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
    "candidate_rank",
    "quality",
    "flags",
)


def units_rows(selection: Selection) -> list[dict]:
    """The rows of units.parquet, in unit order (source, then sheet/cell or line order as read)."""
    judged: dict[str, tuple[int | None, Ranked]] = {}
    for ranked in selection.ranked.values():
        acceptable = [r for r in ranked if r.out is None]
        for r in ranked:
            rank = acceptable.index(r) + 1 if r.out is None else None
            judged.setdefault(r.scored.unit.unit_id, (rank, r))
    rows = []
    for s in selection.scored:
        u = s.unit
        rank, ranked = judged.get(u.unit_id, (None, None))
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
                "candidate_rank": rank,
                "quality": ranked.quality if ranked is not None and ranked.out is None else None,
                "flags": " | ".join(ranked.flags) if ranked is not None else None,
            }
        )
    return rows
