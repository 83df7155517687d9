"""Issue 22 point 2: 40 demonstrations rendered with ``demos.frame = "framework"`` (the default),
beside their sources and facts, for a reader to check (invented fact? broken sentence?).

The set: the published spreadsheet alone (``/work/shared/data/driving-thinking/driving-thinking.xlsx``),
its ``Bilingual ver.`` units with English text, mapped and renderable (no ``facts_problem``). First
the eight labelled drivers' (risky D03 D11 D17 D05, cautious D08 D20 D14 D02), at most 20 per style
drawn with ``random.Random(22)``; they hold fewer than 40, so the set is topped up to 40 from the
other drivers' units, drawn with the same generator and marked ``unlabelled`` (a rendering does not
depend on its style). The unit ids are those of a build of the spreadsheet's own folder
(``driving-thinking/driving-thinking.xlsx#…``): the sheet is read from a copy in a folder of that
name, so the ids do not change from run to run. The reader's verdicts are in
``benchmarks/data/demos_render_check.jsonl`` (one line per unit); the script prints the set and says
whether the recorded verdicts still name the same units and renderings; ``--write-set`` rewrites the
file with the current renderings (verdicts kept only where the rendering is unchanged). The set is
stable: the recorded units stay in it, in their order, while they are renderable; one that a fix
takes out (a sentence now refused as broken) is printed as having left the set, with why, and the
set is topped up from the seeded draw.

    PYTHONPATH=$PWD python benchmarks/demos_render_check.py [--write-set]
"""

from __future__ import annotations

import json
import random
import re
import sys
from pathlib import Path

from mad_data.core.options.demos import DemosSection
from mad_data.demos.facts import check_facts
from mad_data.demos.frame import QUOTED
from mad_data.demos.render import REASONING_WORDS, SITUATION_WORDS, whole_sentence, words
from mad_data.demos.structure import structure
from mad_data.interviews import read_interviews

SHEET = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "driving-thinking" / "driving-thinking.xlsx"
RECORD = Path(__file__).with_name("data") / "demos_render_check.jsonl"
LABELS = {d: "risky" for d in ("D03", "D11", "D17", "D05")} | {d: "cautious" for d in ("D08", "D20", "D14", "D02")}


SET_SIZE = 40
PER_STYLE = 20


def rendered_set(recorded: list[str] | None = None):
    """The set: the recorded units still renderable, in their order, topped up from the pools (the
    seeded draw of the module doc); and the recorded units that left the set, with why."""
    import shutil
    import tempfile

    options = DemosSection(frame="framework")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / SHEET.parent.name  # ids "driving-thinking/driving-thinking.xlsx#…", as a build's
        folder.mkdir()
        shutil.copy(SHEET, folder / SHEET.name)
        units, _ = read_interviews(folder)
    pools: dict[str, list] = {"risky": [], "cautious": [], "unlabelled": []}
    out: dict[str, str] = {}
    for unit in units:
        if unit.sheet != "Bilingual ver." or not unit.text_en:
            continue
        style = LABELS.get(unit.driver_id, "unlabelled")
        scored = structure(unit, options, style)
        if scored.action != "unmapped" and not scored.facts_problem:
            pools[style].append(scored)
        else:
            out[unit.unit_id] = scored.facts_problem or f"unmapped: {scored.unmapped_reason}"
    by_id = {s.unit.unit_id: s for pool in pools.values() for s in pool}
    kept = [by_id[i] for i in recorded or [] if i in by_id]
    gone = {i: out.get(i, "no longer a unit of the sheet") for i in recorded or [] if i not in by_id}
    taken = {s.unit.unit_id for s in kept}
    rng = random.Random(22)
    chosen = list(kept)
    for style, size in (("risky", PER_STYLE), ("cautious", PER_STYLE), ("unlabelled", SET_SIZE)):
        have = sum(s.driver_label == style for s in chosen) if style != "unlabelled" else len(chosen)
        free = [s for s in pools[style] if s.unit.unit_id not in taken]
        chosen += rng.sample(free, max(0, min(size - have, len(free))))
    return chosen[:SET_SIZE], gone


_FIRST_PERSON = re.compile(r"\b(?:I|me|my|mine|myself|we|us|our)\b|\bI'")


def sentence_problems(reasoning: str) -> list[str]:
    """What a reader checks of a Reasoning by eye: whole sentences (the first standing alone), the
    agent's (no first person outside quoted speech)."""
    problems = []
    parts = re.findall(r"[^.!?]+[.!?]+[\"”]?", reasoning) or [reasoning]
    for i, part in enumerate(parts):
        if not whole_sentence(part.strip(), "en", alone=i == 0):
            problems.append(f"not a whole sentence: {part.strip()!r}")
    if _FIRST_PERSON.search(QUOTED.sub("", reasoning)):
        problems.append("first person")
    return problems


def main() -> int:
    if not SHEET.is_file():
        print(f"skip: {SHEET} not found")
        return 0
    recorded = {}
    if RECORD.is_file():
        recorded = {r["unit_id"]: r for r in map(json.loads, RECORD.read_text(encoding="utf-8").splitlines())}
    chosen, gone = rendered_set(list(recorded))
    for unit_id, why in gone.items():
        print(f"left the set: {unit_id} (read {recorded[unit_id].get('verdict')}): now out, {why}")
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
        print(f"  sentences: {sentence_problems(s.reasoning) or 'ok'}")
        verdict = recorded.get(s.unit.unit_id, {})
        if verdict.get("Situation") != s.situation or verdict.get("Reasoning") != s.reasoning:
            stale += 1
            verdict = {}  # a verdict on another rendering says nothing of this one
        print(f"  reader: {verdict.get('verdict') or '(not read)'}")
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
                **({"note": verdict["note"]} if verdict.get("note") else {}),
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
