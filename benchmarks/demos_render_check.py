"""Issue 22 point 2: 40 demonstrations rendered with ``demos.frame = "framework"``, beside their
sources and facts, for a reader to check (invented fact? broken sentence?).

The set: the published spreadsheet alone (``/work/shared/data/driving-thinking/driving-thinking.xlsx``),
its ``Bilingual ver.`` units of eight labelled drivers (risky D03 D11 D17 D05, cautious D08 D20 D14
D02), mapped and renderable; 40 drawn, as near 20 per style as there are, with ``random.Random(22)``. The reader's
verdicts are in ``benchmarks/data/demos_render_check.jsonl`` (one line per unit); the script
prints the set and says whether the recorded verdicts still name the same units and renderings.

    PYTHONPATH=$PWD python benchmarks/demos_render_check.py [--write-set]
"""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

from mad_data.demos.facts import check_facts
from mad_data.demos.options import DemosSection
from mad_data.demos.render import REASONING_WORDS, SITUATION_WORDS, words
from mad_data.demos.structure import structure
from mad_data.interviews import read_interviews

SHEET = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "driving-thinking" / "driving-thinking.xlsx"
RECORD = Path(__file__).with_name("data") / "demos_render_check.jsonl"
LABELS = {d: "risky" for d in ("D03", "D11", "D17", "D05")} | {d: "cautious" for d in ("D08", "D20", "D14", "D02")}


def rendered_set():
    import shutil
    import tempfile

    options = DemosSection(frame="framework")
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(SHEET, Path(tmp) / SHEET.name)
        units, _ = read_interviews(Path(tmp))
    by_style: dict[str, list] = {"risky": [], "cautious": []}
    for unit in units:
        if unit.sheet != "Bilingual ver." or unit.driver_id not in LABELS or not unit.text_en:
            continue
        scored = structure(unit, options, LABELS[unit.driver_id])
        if scored.action != "unmapped" and not scored.facts_problem:
            by_style[LABELS[unit.driver_id]].append(scored)
    rng = random.Random(22)
    # as even across styles as the renderable units allow, 40 in all
    small = min(by_style, key=lambda k: len(by_style[k]))
    take = {small: min(20, len(by_style[small]))}
    other = next(k for k in by_style if k != small)
    take[other] = min(40 - take[small], len(by_style[other]))
    return [s for style in ("risky", "cautious") for s in rng.sample(by_style[style], take[style])]


def main() -> int:
    if not SHEET.is_file():
        print(f"skip: {SHEET} not found")
        return 0
    chosen = rendered_set()
    recorded = {}
    if RECORD.is_file():
        recorded = {r["unit_id"]: r for r in map(json.loads, RECORD.read_text(encoding="utf-8").splitlines())}
    lines, stale = [], 0
    for n, s in enumerate(chosen, 1):
        text = s.unit.text_en
        problems = check_facts(s.facts, text, s.unit.condition, "en")
        print(f"=== {n} {s.unit.unit_id} [{s.driver_label}] {s.unit.condition} -> {s.action}")
        print(f"source   : {text}")
        print(f"Situation: {s.situation} ({words(s.situation)}/{SITUATION_WORDS} words)")
        print(f"Reasoning: {s.reasoning} ({words(s.reasoning)}/{REASONING_WORDS} words)")
        for fact in s.facts:
            print(
                f"  fact {fact['kind']}: {fact['quote']!r} @ {fact.get('source', 'text')} {fact['start']}-{fact['end']}"
            )
        print(f"  check_facts: {problems or 'ok'}")
        verdict = recorded.get(s.unit.unit_id, {})
        if verdict.get("Situation") != s.situation or verdict.get("Reasoning") != s.reasoning:
            stale += 1
        print(f"  reader: {verdict.get('verdict', '(not read)')}")
        lines.append(
            {
                "unit_id": s.unit.unit_id,
                "style": s.driver_label,
                "Situation": s.situation,
                "Reasoning": s.reasoning,
                "facts": list(s.facts),
                "verdict": verdict.get("verdict"),
                "invented_fact": verdict.get("invented_fact"),
                "broken_sentence": verdict.get("broken_sentence"),
            }
        )
    if "--write-set" in sys.argv:
        RECORD.parent.mkdir(exist_ok=True)
        RECORD.write_text("".join(json.dumps(x, ensure_ascii=False) + "\n" for x in lines), encoding="utf-8")
    read = [x for x in lines if x["verdict"]]
    invented = sum(bool(x["invented_fact"]) for x in read)
    broken = sum(bool(x["broken_sentence"]) for x in read)
    print(
        f"\n{len(lines)} rendered, {len(read)} read: {invented} with an invented fact, {broken} with a broken sentence;"
        f" {stale} rendering(s) changed since the reading"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
