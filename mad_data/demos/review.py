"""The review loop: per style, every unit of its drivers as ranked, with its flags and the
curation lines that would pin, rewrite or exclude it (``demonstrations/review_<style>.csv`` and
the report's demonstrations section), and the one-line account of a style that has fewer
acceptable candidates than ``demos.k_<style>``.

A researcher reads the review file, copies the lines they agree with into the curation file
(``demos.curation``) and rebuilds: the choice stays a function of the inputs."""

from __future__ import annotations

import csv
import io
import json
from collections import Counter

from mad_data.demos.lexicon import UNMAPPED
from mad_data.demos.ranking import Ranked
from mad_data.demos.records import Demonstration

REVIEW_COLUMNS = (
    "rank",
    "status",
    "unit_id",
    "driver_id",
    "condition",
    "action",
    "action_confidence",
    "style_score",
    "quality",
    "flags",
    "out",
    "Situation",
    "Reasoning",
    "source",
    "pin",
    "rewrite",
    "exclude",
)


def _line(data: dict) -> str:
    return json.dumps(data, ensure_ascii=False)


def curation_lines(ranked: Ranked) -> dict[str, str]:
    """The curation-file lines (docs/demonstrations.md#selecting-demonstrations) that would pin,
    rewrite (its Situation and Reasoning as they stand, to be edited) or exclude this unit."""
    scored, unit_id = ranked.scored, ranked.scored.unit.unit_id
    rewrite = {"unit": unit_id, "op": "rewrite", "Situation": scored.situation, "Reasoning": scored.reasoning}
    if scored.action != UNMAPPED:
        rewrite["Action"] = scored.action
    return {
        "pin": _line({"unit": unit_id, "op": "pin", "style": ranked.style}),
        "rewrite": _line(rewrite),
        "exclude": _line({"unit": unit_id, "op": "drop"}),
    }


def _where(ranked: Ranked) -> str:
    unit = ranked.scored.unit
    if unit.sheet is not None:
        return f"{unit.source}!{unit.sheet}!{unit.cell}"
    return f"{unit.source}:{unit.line}" if unit.line is not None else unit.source


def review_rows(ranked: list[Ranked], chosen: list[Demonstration]) -> list[dict]:
    """One row per judged unit, in rank order: the chosen (in prompt order), the other
    acceptable candidates best first, then the units that are out."""
    picked = {d.provenance.unit_id: d for d in chosen}
    order = {unit_id: n for n, unit_id in enumerate(picked)}
    rows = []
    candidates = [r for r in ranked if r.out is None or r.scored.unit.unit_id in picked]
    candidates.sort(key=lambda r: (r.scored.unit.unit_id not in picked, order.get(r.scored.unit.unit_id, 0), r.key))
    number = 0
    for r in candidates + [r for r in ranked if r.out is not None and r.scored.unit.unit_id not in picked]:
        unit_id = r.scored.unit.unit_id
        if unit_id in picked:
            status = "pinned" if picked[unit_id].chosen_by == "pinned" else "chosen"
        else:
            status = "candidate" if r.out is None else "out"
        if status != "out":
            number += 1
        s = r.scored
        rows.append(
            {
                "rank": number if status != "out" else None,
                "status": status,
                "unit_id": unit_id,
                "driver_id": s.unit.driver_id,
                "condition": s.unit.condition,
                "action": s.action,
                "action_confidence": round(s.action_confidence, 4),
                "style_score": round(s.style_score, 4),
                "quality": r.quality if r.out is None else None,
                "flags": " | ".join(r.flags),
                "out": r.out or "",
                "Situation": s.situation,
                "Reasoning": s.reasoning,
                "source": _where(r),
                **curation_lines(r),
            }
        )
    return rows


def review_csv(rows: list[dict]) -> str:
    """The rows as CSV (UTF-8, ``\\n`` line ends, every field quoted where it needs to be)."""
    out = io.StringIO(newline="")
    writer = csv.DictWriter(out, fieldnames=list(REVIEW_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if row[k] is None else row[k] for k in REVIEW_COLUMNS})
    return out.getvalue()


def _kind(out: str) -> str:
    """The kind of an exclusion, for counting: ``unmapped``, ``wrong style``, ``dropped`` ..."""
    return out.split(":", 1)[0].split(" (", 1)[0]


def shortfall(style: str, k: int, chosen: int, ranked: list[Ranked], drivers: list[str]) -> str | None:
    """None when ``chosen`` reaches ``k``; else one line naming the style's drivers, what each
    holds and why the rest is out."""
    if chosen >= k:
        return None
    if not drivers:
        return (
            f"demonstrations: demos.k_{style} = {k} but no driver is labelled {style}, so there are "
            f"{chosen}; label {style} drivers (drivers.csv label column) or set demos.k_{style} = {chosen}"
        )
    parts = []
    for driver in sorted(drivers):
        mine = [r for r in ranked if r.scored.unit.driver_id == driver]
        if not mine:
            parts.append(f"{driver}: no interview unit in scope")
            continue
        good = sum(r.out is None for r in mine)
        reasons = Counter(_kind(r.out) for r in mine if r.out is not None)
        why = ", ".join(f"{n} {kind}" for kind, n in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])))
        parts.append(f"{driver}: {good} acceptable of {len(mine)}" + (f" ({why})" if why else ""))
    return (
        f"demonstrations: demos.k_{style} = {k} but the {style} drivers' units give {chosen} "
        f"[{'; '.join(parts)}]; label more {style} drivers, pin or rewrite units "
        f"(demonstrations/review_{style}.csv lists each with its curation lines), lower demos.k_{style}, "
        "or set demos.allow_fewer = true"
    )
