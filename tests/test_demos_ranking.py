"""Issue 22, points 1, 4 and 5: full prompts from the published spreadsheet alone (candidates are
ranked, not filtered), the build's stop when the labelled drivers hold too few, the coach's
example answers of its own style, the review files and the curation loop they feed, and
``mad-data prompts`` refusing to inject fewer demonstrations than the template holds."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import shared
from mad_data.cli import prompts_cli
from mad_data.core.errors import InputError
from mad_data.core.records import MemoryUnit
from mad_data.demos.answers import NEUTRAL, example_answers
from mad_data.demos.prompts import extract, render
from mad_data.demos.records import CurationEntry, Demonstration
from mad_data.demos.review import REVIEW_COLUMNS
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan

RISKY = ("D03", "D11", "D17", "D05")
CAUTIOUS = ("D08", "D20", "D14", "D02")


def _study(root: Path, labels: dict[str, str], toml: str = "") -> Path:
    """A study folder holding only the published spreadsheet and a drivers.csv (copied into a
    temporary folder, never into the project)."""
    raw = root / "raw"
    (raw / "interviews").mkdir(parents=True)
    shutil.copy(shared("driving-thinking", "driving-thinking.xlsx"), raw / "interviews" / "driving-thinking.xlsx")
    (raw / "mad-data.toml").write_text('[study]\nname = "driving-thinking"\n' + toml, encoding="utf-8")
    rows = [f"D{n:02d},ordinary,{labels.get(f'D{n:02d}', '')}" for n in range(1, 25)]
    (raw / "drivers.csv").write_text("driver_id,group,label\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return raw


def _labels() -> dict[str, str]:
    return {**{d: "risky" for d in RISKY}, **{d: "cautious" for d in CAUTIOUS}}


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    raw = _study(tmp_path_factory.mktemp("sheet"), _labels())
    out = raw.parent / "processed"
    run_build(raw, out, plan)
    return out


def _records(out: Path, style: str) -> list[Demonstration]:
    lines = (out / "demonstrations" / f"{style}.jsonl").read_text(encoding="utf-8").splitlines()
    return [Demonstration.model_validate(json.loads(line)) for line in lines]


def _review(out: Path, style: str) -> list[dict]:
    with open(out / "demonstrations" / f"review_{style}.csv", encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_spreadsheet_alone_fills_k_per_style_with_acceptable_units(built):
    units = pd.read_parquet(built / "demonstrations" / "units.parquet").set_index("unit_id")
    for style, drivers in (("risky", RISKY), ("cautious", CAUTIOUS)):
        records = _records(built, style)
        assert [d.rank for d in records] == [1, 2, 3, 4]  # demos.k_<style> = 4, the default
        for kind in ("demonstration", "feedback"):
            prompt = (built / "prompts" / f"{kind}_{style}.txt").read_text(encoding="utf-8")
            assert [e.unit.action for e in extract(prompt)] == [d.action for d in records]
        for d in records:
            row = units.loc[d.provenance.unit_id]
            assert d.driver_id in drivers and row["driver_label"] == style
            assert row["action"] != "unmapped" and row["condition"] is not pd.NA
            toward = row["style_score"] if style == "risky" else -row["style_score"]
            assert toward >= 0  # never of the other style
            assert row["candidate_rank"] >= 1 and row["quality"] > 0
            assert row["selection"].startswith(f"{style}: chosen, rank")
            assert d.provenance.shortfall is None
    # the hard filters of old are flags now, kept in units.parquet: units a confidence floor or
    # the stated-situation rule discarded are ranked candidates
    flagged = units[units["flags"].fillna("") != ""]
    assert flagged["flags"].str.contains("situation: states only the manoeuvre").any()
    assert flagged["flags"].str.contains("< demos.min_confidence 0.5").any()
    out = units[units["driver_label"].isin(["risky", "cautious"]) & units["candidate_rank"].isna()]
    in_scope = out[~out["selection"].str.startswith(("sheet ", "no en text"))]  # the study's own choice
    reasons = set(in_scope["selection"].str.split(":").str[0])
    assert {"unmapped", "wrong style"} <= reasons
    # demos.frame = framework: a unit no whole sentence of which states its action renders no Reasoning
    # ("the sentence of the action is not a whole sentence": "The preference is to overtake …" names no agent)
    whole = ("no whole sentence stat", "the sentence of the action is not a whole sentence")
    assert all(r.startswith(whole) for r in reasons - {"unmapped", "wrong style"}), reasons


def test_the_spreadsheet_s_prompts_speak_the_framework_s_words(built):
    """Issue 22 point 2 on the issue's own study: every demonstration's Situation is the agent's
    state (at most 30 words) from facts quoted from the unit or its condition, its Reasoning whole
    sentences put for the agent (at most 40 words); the driver's words stay beside them."""
    first_person = re.compile(r"\b(?:I|I'm|I've|me|my|mine|we|our)\b")
    for style in ("risky", "cautious"):
        records = _records(built, style)
        assert len(records) == 4
        for d in records:
            assert d.situation.startswith("The agent car ") and d.situation.endswith("."), d.situation
            assert len(d.situation.split()) <= 30 and len(d.reasoning.split()) <= 40
            assert d.reasoning[0].isupper() and d.reasoning.endswith("."), d.reasoning
            assert not first_person.search(d.reasoning), d.reasoning
            assert d.situation_as_said and d.reasoning_as_said
            assert d.facts[0]["kind"] == "manoeuvre"
            for fact in d.facts:
                if fact["source"] == "text":
                    assert d.text[fact["start"] : fact["end"]] == fact["quote"], fact
                else:
                    assert fact["quote"] == d.condition
            prompt = (built / "prompts" / f"demonstration_{style}.txt").read_text(encoding="utf-8")
            assert d.to_prompt_json() in prompt


def test_the_review_files_list_the_ranked_candidates_with_their_curation_lines(built):
    for style in ("risky", "cautious"):
        rows = _review(built, style)
        assert tuple(rows[0]) == REVIEW_COLUMNS
        records = _records(built, style)
        assert [r["unit_id"] for r in rows[:4]] == [d.provenance.unit_id for d in records]
        assert [r["status"] for r in rows[:4]] == ["chosen"] * 4 and [r["rank"] for r in rows[:4]] == list("1234")
        statuses = [r["status"] for r in rows]
        assert statuses == sorted(statuses, key=["chosen", "candidate", "out"].index)
        candidates = [r for r in rows if r["status"] == "candidate"]
        assert [float(r["quality"]) for r in candidates if not r["flags"]] == sorted(
            (float(r["quality"]) for r in candidates if not r["flags"]), reverse=True
        )
        assert all(r["out"] and not r["rank"] for r in rows if r["status"] == "out")
        for row in rows:
            pin, rewrite, drop = (
                CurationEntry.model_validate(json.loads(row[k])) for k in ("pin", "rewrite", "exclude")
            )
            assert (pin.unit, pin.op, pin.style) == (row["unit_id"], "pin", style)
            assert (rewrite.op, rewrite.situation, rewrite.reasoning) == ("rewrite", row["Situation"], row["Reasoning"])
            assert (drop.unit, drop.op) == (row["unit_id"], "drop")


def test_the_risky_coach_answers_in_the_risky_style(built):
    coach = (built / "prompts" / "feedback_risky.txt").read_text(encoding="utf-8").splitlines()
    answers = coach[coach.index("Two example answers:") + 1 :]
    assert answers == example_answers("risky", _records(built, "risky"))
    assert json.loads(answers[0])["Reason"].endswith("as the risky drivers of the good examples do.")
    assert all(json.dumps(a, ensure_ascii=False) not in coach for a in NEUTRAL)  # the cautious-leaning pair
    cautious = (built / "prompts" / "feedback_cautious.txt").read_text(encoding="utf-8")
    assert "as the cautious drivers of the good examples do." in cautious
    neutral = (built / "prompts" / "feedback_not-aligned.txt").read_text(encoding="utf-8")
    assert all(json.dumps(a, ensure_ascii=False) in neutral for a in NEUTRAL)


def test_example_answers_name_the_action_and_condition():
    unit = MemoryUnit(Situation="s", Reasoning="r", Action="speed_up")
    unit.__dict__["condition"] = "entering_main_road"  # a Demonstration carries its condition
    good, bad = (json.loads(a) for a in example_answers("risky", [unit]))
    assert (
        good["Reason"] == "The car speeds up when entering the main road, as the risky drivers of the good examples do."
    )
    assert bad["Reason"] == (
        "The car slows down and waits when entering the main road, where the risky drivers of the good examples "
        "speed up."
    )
    assert bad["Guideline"] == "Speed up when entering the main road, as the good examples do."


def test_a_curation_line_from_the_review_file_is_honoured_on_rebuild(tmp_path):
    raw = _study(tmp_path, _labels(), '[demos]\ncuration = "curation.jsonl"\n')
    (raw / "curation.jsonl").write_text("", encoding="utf-8")
    first = tmp_path / "first"
    run_build(raw, first, plan)
    rows = _review(first, "risky")
    dropped, pinned = rows[0], next(r for r in rows if r["status"] == "candidate")
    (raw / "curation.jsonl").write_text(dropped["exclude"] + "\n" + pinned["pin"] + "\n", encoding="utf-8")
    again = tmp_path / "again"
    run_build(raw, again, plan)
    records = _records(again, "risky")
    assert len(records) == 4 and records[0].provenance.unit_id == pinned["unit_id"]
    assert records[0].chosen_by == "pinned" and dropped["unit_id"] not in {d.provenance.unit_id for d in records}
    review = {r["unit_id"]: r for r in _review(again, "risky")}
    assert review[dropped["unit_id"]]["out"] == "dropped (curation.jsonl:1)"
    assert review[pinned["unit_id"]]["status"] == "pinned"


SHORT = {"D04": "risky", "D02": "cautious", "D22": "cautious"}


def test_too_few_stops_the_build_naming_the_drivers(tmp_path):
    raw = _study(tmp_path, SHORT)
    out = tmp_path / "processed"
    with pytest.raises(InputError) as caught:
        run_build(raw, out, plan)
    message = str(caught.value)
    assert message.startswith(
        f"{raw / 'mad-data.toml'}: demos.k_cautious = 4 but the cautious drivers' units give 1 [D02: 1 acceptable of"
    )
    assert "; and demos.k_risky = 4 but the risky drivers' units give 1 [D04: 1 acceptable of" in message
    assert "D22: 0 acceptable of" in message and "set demos.allow_fewer = true" in message
    assert "\n" not in message
    assert not (out / "prompts").exists()  # no prompt file written short


def test_allow_fewer_writes_them_and_says_so_in_the_provenance(tmp_path):
    raw = _study(tmp_path, SHORT, "[demos]\nallow_fewer = true\n")
    out = tmp_path / "processed"
    result = run_build(raw, out, plan)
    shortfall = [w for w in result.warnings if "demos.k_risky = 4" in w]
    assert len(shortfall) == 1
    records = _records(out, "risky")
    assert len(records) == 1 and records[0].driver_id == "D04"
    assert shortfall[0].endswith(records[0].provenance.shortfall)
    prompt = (out / "prompts" / "demonstration_risky.txt").read_text(encoding="utf-8")
    assert len(extract(prompt)) == 1


UNITS = [MemoryUnit(Situation=f"Situation {n}", Reasoning=f"Reasoning {n}", Action="stop") for n in range(4)]


def test_prompts_refuses_fewer_demonstrations_than_the_template_holds(tmp_path, capsysbinary):
    template = tmp_path / "demonstration_cautious.txt"
    template.write_text(render("driver", "cautious", UNITS), encoding="utf-8")
    two = tmp_path / "two.jsonl"
    two.write_text("".join(json.dumps(u.model_dump(by_alias=True)) + "\n" for u in UNITS[:2]), encoding="utf-8")
    empty = tmp_path / "empty.jsonl"
    empty.write_text("", encoding="utf-8")
    assert prompts_cli(template, "cautious", two, None) == 2
    err = capsysbinary.readouterr().err.decode()
    assert (
        err == f"error: {two}: 2 demonstration(s), fewer than the 4 of {template}; give --allow-fewer to inject them\n"
    )
    assert prompts_cli(template, "cautious", two, None, allow_fewer=True) == 0
    assert len(extract(capsysbinary.readouterr().out.decode())) == 2
    for allow in (False, True):  # an empty file never deletes the template's own examples
        assert prompts_cli(template, "cautious", empty, None, allow_fewer=allow) == 2
        assert capsysbinary.readouterr().err.decode() == (
            f"error: {empty}: no demonstrations; injecting none would delete the 4 of {template}\n"
        )
    assert len(extract(template.read_text(encoding="utf-8"))) == 4


def test_the_report_shows_the_review(built):
    index = (built / "report" / "index.md").read_text(encoding="utf-8")
    for style in ("risky", "cautious"):
        assert f"Review ({style}): " in index and f"`demonstrations/review_{style}.csv` holds every one" in index
    assert _review(built, "risky")[0]["exclude"].replace("|", "\\|") in index
