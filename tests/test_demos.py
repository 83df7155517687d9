"""Units → Situation / Reasoning / Action: the lexicon, its accuracy on hand-labelled real units,
style cues, the deterministic selection, curation, and the build stage on the sample study."""

from __future__ import annotations

import hashlib
import json
import re
from collections import Counter
from pathlib import Path

import jsonschema
import pandas as pd
import pytest

from conftest import PROCESSED, RAW, shared
from mad_data.core.errors import InputError
from mad_data.core.options.demos import DemosSection
from mad_data.demos.accuracy import measure, spreadsheet_labelled, transcript_units
from mad_data.demos.crossval import cross_validate
from mad_data.demos.cues import map_action, style_score
from mad_data.demos.curation import read_curation
from mad_data.demos.prompts import extract
from mad_data.demos.records import Demonstration
from mad_data.demos.selection import select_demonstrations
from mad_data.demos.stage import OUTPUTS, demonstration_inputs, stage_demonstrations, write_outputs
from mad_data.demos.structure import structure
from mad_data.interviews import read_interviews, read_xlsx

#: hand labels of real units: unit id, sheet, cell, span and sha256 of the text (the dataset itself
#: stays in ../shared/data), the action, and a note on the decision
LABELLED = Path(__file__).parent / "data" / "labelled_units.jsonl"
#: action-mapping accuracy on the labelled real units (``python benchmarks/demos_accuracy.py``);
#: "dev" units were looked at while writing the lexicon, "test" units (D17-D22) and "fresh" units
#: (D11-D16, D23, D24) were held out then; since the transcripts split was labelled, all 255 are
#: development data (docs/demonstrations.md)
ACCURACY = {"dev": (71, 74), "test": (45, 51), "fresh": (115, 130), "all": (231, 255)}
#: every unit of the three real interview transcripts (../shared/data/interview-transcripts) that
#: describes a driving decision of the driver's own, hand-labelled after the lexicon was last tuned
LABELLED_TRANSCRIPTS = Path(__file__).parent / "data" / "labelled_transcript_units.jsonl"
#: the mapping's score on them (173 with the lexicon as it was when they were labelled, 176 before
#: issue 22's clause analysis, which was tuned on them and on dev)
TRANSCRIPT_ACCURACY = (217, 231)
SAMPLE_LABELS = {"D03": "risky", "D11": "risky", "D17": "risky", "D08": "cautious", "D20": "cautious"}


# --- the lexicon -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, zh, action",
    [
        ("I didn't touch the brake at all.", None, "maintain_speed"),
        ("The car ahead kept braking, so I changed into the left lane.", None, "lane_changing_left"),
        (
            "If I stopped every time someone looked like crossing, I'd never get anywhere. I kept my speed.",
            None,
            "maintain_speed",
        ),
        ("A taxi on the main road was speeding up. So I slowed down a bit.", None, "speed_down"),
        ("I waited until they were clear. Then I pulled away gently and built up speed slowly.", None, "speed_up"),
        ("I prefer to overtake from the right.", None, "lane_changing_right"),
        ("Will actively yield to pedestrians.", "会主动避让行人", "stop"),
        (None, "我松了油门，把速度降了下来。", "speed_down"),
        (None, "并道时基本没给油，也没踩刹车。", "maintain_speed"),
        (None, "喜欢提速，会猛踩油门", "speed_up"),
    ],
)
def test_lexicon_maps_actions(text, zh, action):
    assert map_action(text, zh).action == action


@pytest.mark.parametrize(
    "text, zh, condition, action, cue",
    [  # the rules chosen on dev + test + fresh, each on a labelled unit of the spreadsheet
        (  # a cue right after an observation verb is what the driver looks at
            "First, check the non-motorized vehicle lane on the right, then the pedestrian sidewalk, "
            "yielding to both straight-going motorized and non-motorized traffic.",
            None,
            "turning",
            "stop",
            "lane_changing_right: lane on the right (what is looked at)",
        ),
        ("Entering the main road: Normal;", "进入主路：正常；", "entering_main_road", "normal_behavior", None),
        ("Self-reminder: 1) Keep the left turn signal and warning lights on;", None, "turning", "unmapped", None),
        ("I generally avoid overtaking.", "尽量都不超车。", "lane_change_overtake", "normal_behavior", None),
        (
            "It was a mistake not to complete the U-turn in one go, staying close to the right.",
            "算是失误，没有一次性掉头，往右靠近尽量不压线；",
            "u_turn",
            "unmapped",
            "position: 没有一次性掉头",
        ),
        (None, "判断能否一次性掉头。", "u_turn", "unmapped", "normal_behavior: 一次性掉头 (what is looked at)"),
        (None, "能否一次性掉头？", "u_turn", "unmapped", "normal_behavior: 一次性掉头 (conditional)"),
        (None, "可以将车身往右，确保可以一次性掉头；", "u_turn", "unmapped", "normal_behavior: 一次性掉头 (motive)"),
        (
            "Speed, following the driving speed of the vehicle ahead.",
            "车速，跟着前车的驾驶速度。",
            "steady_straight",
            "maintain_speed",
            "maintain_speed: 跟着前车的驾驶速度",
        ),
    ],
)
def test_lexicon_rules_from_the_labelling_rules(text, zh, condition, action, cue):
    mapped = map_action(text, zh, None, condition)
    assert mapped.action == action
    assert cue is None or cue in mapped.cues


def test_signalling_alone_is_no_action():
    assert map_action("Signal in advance.").reason == "only signals (the indicator); no atomic action"


def test_confidence_and_unmapped_reasons():
    clear = map_action("I slowed down.")
    assert (clear.action, clear.confidence, clear.scores) == ("speed_down", 1.0, {"speed_down": 1.0})
    mixed = map_action("I slowed down. Then I accelerated hard.")
    assert mixed.action == "speed_up" and mixed.scores == {"speed_down": 1.0, "speed_up": 1.5}
    assert mixed.confidence == 0.6  # 1.5 / 2.5, the conclusion "then" weighing 1.5
    looking = map_action("First look left, then check the right mirror.", "先看左边，再看右后视镜。")
    assert looking.action == "unmapped" and looking.reason == "only observes (looking, mirrors); no atomic action"
    steering = map_action("I steer right to make room.")
    assert steering.reason.startswith("only positions or steers the car")
    assert map_action("Overly sensitive radar warnings might pressure passengers.").reason == "names no driving action"


def test_style_cues():
    assert style_score("I waited patiently and let them go first.").score == -1.0
    assert style_score("I put my foot down and overtook the slow car.").score == 1.0
    assert style_score("The road was wide.").score == 0.0
    cues = style_score("I don't slow down for pedestrians.")
    assert cues.risky == 1.0 and cues.cautious == 0.0  # the negation is one risky cue, not a cautious one
    assert style_score(None, "不会让车，两个车距离大的时候超车。").score == 1.0


def test_structure_splits_situation_and_reasoning():
    units, _ = read_interviews(RAW / "interviews")
    unit = next(u for u in units if u.unit_id == "interviews/D03.txt#L82.2")
    scored = structure(unit, DemosSection(frame="driver"))  # the split of the driver's own words
    assert scored.situation == (
        "Crossing an intersection: Just before the junction my lane had a queue of cars waiting to turn."
    )
    assert scored.reasoning == (
        "I didn't want to wait in that queue, and the lane beside it went straight on. "
        "I switched to the left at the last moment and went straight through."
    )
    assert (scored.action, scored.action_confidence) == ("lane_changing_left", 0.562)
    assert scored.action_cues == (
        "stop: waiting (other road user)",
        "stop: wait (motive)",
        "lane_changing_left: switched to the left",
        "normal_behavior: went straight through",
    )
    assert scored.style_score == 0.818  # "didn't want to wait" (risky) against a queue of cars waiting (0.1)


# --- accuracy -----------------------------------------------------------------------------------


def measure_accuracy() -> dict[str, tuple[int, int]]:
    return measure(shared("driving-thinking", "driving-thinking.xlsx"), LABELLED).figures()


def test_labelled_units_are_real_and_valid():
    rows = [json.loads(line) for line in LABELLED.read_text(encoding="utf-8").splitlines()]
    assert len(rows) >= 60 and len({r["unit_id"] for r in rows}) == len(rows)
    assert {r["action"] for r in rows} <= {
        "stop",
        "lane_changing_left",
        "lane_changing_right",
        "normal_behavior",
        "maintain_speed",
        "speed_up",
        "speed_down",
        "unmapped",
    }
    assert Counter(r["split"] for r in rows) == {"dev": 74, "test": 51, "fresh": 130}


def test_action_mapping_accuracy_does_not_drop():
    measured = measure_accuracy()
    for split, (right, total) in ACCURACY.items():
        assert measured[split][1] == total
        assert measured[split][0] >= right, f"{split}: {measured[split][0]}/{total}, was {right}/{total}"


def test_labelled_transcript_units_are_real_and_valid():
    folder = shared("interview-transcripts")
    rows = [json.loads(line) for line in LABELLED_TRANSCRIPTS.read_text(encoding="utf-8").splitlines()]
    assert len({r["unit_id"] for r in rows}) == len(rows) == 231
    assert Counter(r["driver_id"] for r in rows) == {"P10": 80, "P12": 79, "P04": 72}
    assert {r["split"] for r in rows} == {"transcripts"} and all(r["note"] for r in rows)
    units = transcript_units(folder)
    for row in rows:  # each label names a unit the reader still makes, with the same text
        unit = units[row["unit_id"]]
        assert (unit.line, [unit.span_start, unit.span_end]) == (row["line"], row["span"])
        assert hashlib.sha256(unit.text.encode("utf-8")).hexdigest() == row["text_sha256"]


def test_action_mapping_accuracy_on_real_transcripts_does_not_drop():
    folder = shared("interview-transcripts")
    result = measure(
        shared("driving-thinking", "driving-thinking.xlsx"),
        LABELLED,
        transcripts=folder,
        transcript_labels=LABELLED_TRANSCRIPTS,
    )
    right, total = result.figures()["transcripts"]
    assert total == TRANSCRIPT_ACCURACY[1]
    assert right >= TRANSCRIPT_ACCURACY[0], f"transcripts: {right}/{total}, was {TRANSCRIPT_ACCURACY}"
    # the units chosen automatically (at or above demos.min_confidence): >= 95 % right (issue 22)
    right, total = result.confident
    assert total >= 180 and right / total >= 0.95, f"confident: {right}/{total}"


def test_a_moved_transcript_label_is_refused(tmp_path):
    folder = shared("interview-transcripts")
    row = json.loads(LABELLED_TRANSCRIPTS.read_text(encoding="utf-8").splitlines()[0])
    row["span"] = [row["span"][0] + 1, row["span"][1]]
    labels = tmp_path / "labels.jsonl"
    labels.write_text(json.dumps(row) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match=f"unit {re.escape(row['unit_id'])} moved or changed"):
        measure(
            shared("driving-thinking", "driving-thinking.xlsx"), LABELLED, transcripts=folder, transcript_labels=labels
        )


def test_leave_one_driver_out_estimate_over_the_spreadsheet_labels():
    pairs = spreadsheet_labelled(shared("driving-thinking", "driving-thinking.xlsx"), LABELLED)
    cv = cross_validate(pairs, {"min_action_score": (0.5, 5.0), "condition_prior": (0.5, 0.3)})
    assert cv.total == 255 and sum(t for _, t in cv.per_driver.values()) == 255 and len(cv.per_driver) == 24
    assert cv.defaults_right == ACCURACY["all"][0]
    # a min_action_score of 5 leaves nearly everything unmapped: no fold chooses it
    assert all("min_action_score=0.5" in setting for setting in cv.chosen)
    assert cv.right >= 217 and sum(r for r, _ in cv.per_driver.values()) == cv.right  # >= 85 %


def test_sample_mapping_matches_the_generator():
    """The sample's generator knows each unit's action: the lexicon gets all 319 right."""
    from mad_data.sample import interviews as generator
    from mad_data.sample.roster import roster

    units, _ = read_interviews(RAW / "interviews")
    by_text = {(u.driver_id, u.text_en): u for u in units}
    right = total = 0
    for driver in roster():
        for truth in generator._build(driver, 20240624).units:
            unit = by_text[(driver.driver_id, truth.en)]
            right += map_action(unit.text_en, unit.text_zh, None, unit.condition).action == truth.action
            total += 1
    assert (right, total) == (319, 319)


# --- selection ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sample_units():
    return read_interviews(RAW / "interviews")[0]


def test_selection_is_deterministic_and_round_robin(sample_units):
    first = select_demonstrations(sample_units, SAMPLE_LABELS)
    again = select_demonstrations(list(reversed(sample_units)), SAMPLE_LABELS)
    for style in ("cautious", "risky"):
        assert [d.to_jsonl() for d in first.demonstrations[style]] == [
            d.to_jsonl() for d in again.demonstrations[style]
        ]
    risky = first.demonstrations["risky"]
    assert [(d.rank, d.driver_id, d.condition, d.action.value) for d in risky] == [
        # a Situation stating a scene ranks before a bare manoeuvre (demos.frame = framework)
        (1, "D17", "turning", "maintain_speed"),
        (2, "D11", "entering_main_road", "lane_changing_left"),
        (3, "D11", "steady_straight", "maintain_speed"),
        (4, "D03", "u_turn", "speed_up"),
    ]
    cautious = first.demonstrations["cautious"]
    assert [d.condition for d in cautious] == [
        "turning",
        "entering_main_road",
        "steady_straight",
        "lane_change_overtake",
    ]
    assert all(d.driver_id in ("D08", "D20") and d.style_score < 0 for d in cautious)
    assert all(d.style_score > 0 and d.chosen_by == "automatic" for d in risky)
    assert risky[0].selection.startswith("k=4; per_condition=round_robin; min_confidence=0.5; style_cue=not_against")


def test_selection_options(sample_units):
    best = select_demonstrations(sample_units, SAMPLE_LABELS, DemosSection(per_condition="best", k_risky=6))
    assert len(best.demonstrations["risky"]) == 6
    capped = select_demonstrations(
        sample_units,
        SAMPLE_LABELS,
        DemosSection(per_condition="best", k_risky=6, max_per_condition=1, max_per_driver=2),
    )
    risky = capped.demonstrations["risky"]
    assert len({d.condition for d in risky}) == len(risky)
    assert max(Counter(d.driver_id for d in risky).values()) <= 2
    only = select_demonstrations(sample_units, SAMPLE_LABELS, DemosSection(conditions=("u_turn",), k_cautious=2))
    assert {d.condition for d in only.demonstrations["cautious"]} == {"u_turn"}
    none = select_demonstrations(sample_units, SAMPLE_LABELS, DemosSection(k_cautious=50))
    assert none.shortfall["cautious"].startswith(
        "demonstrations: demos.k_cautious = 50 but the cautious drivers' units give 25 [D08: 12 acceptable of 19 "
        "(4 unmapped, 2 wrong style, 1 facts cannot be stated); D20: 13 acceptable of 19"
    )
    assert none.shortfall["cautious"] in none.warnings and "risky" not in none.shortfall
    assert {d.provenance.shortfall for d in none.demonstrations["cautious"]} == {none.shortfall["cautious"]}
    with pytest.raises(InputError, match="unknown condition"):
        select_demonstrations(sample_units, SAMPLE_LABELS, DemosSection(conditions=("parking",)))


def test_curation_pins_drops_rewrites(sample_units, tmp_path):
    automatic = select_demonstrations(sample_units, SAMPLE_LABELS).demonstrations["risky"]
    top = automatic[0].provenance.unit_id
    neutral = next(u.unit_id for u in sample_units if u.driver_id == "D01" and u.condition == "u_turn")
    path = tmp_path / "curation.jsonl"
    path.write_text(
        "\n".join(
            [
                "# researcher's choices",
                json.dumps({"unit": top, "op": "drop", "note": "too similar"}),
                json.dumps(
                    {
                        "unit": neutral,
                        "op": "rewrite",
                        "Action": "speed_up",
                        "Situation": "Making a U-turn: clear road.",
                    }
                ),
                json.dumps({"unit": neutral, "op": "pin", "style": "risky"}),
            ]
        )
        + "\n",
        encoding="utf-8",
    )
    curation = read_curation(path, {u.unit_id for u in sample_units}, source="curation.jsonl")
    chosen = select_demonstrations(sample_units, SAMPLE_LABELS, curation=curation)
    risky = chosen.demonstrations["risky"]
    assert risky[0].provenance.unit_id == neutral and risky[0].chosen_by == "pinned"
    assert risky[0].action.value == "speed_up" and risky[0].situation == "Making a U-turn: clear road."
    assert risky[0].provenance.curation == "rewritten Situation, Action (curation.jsonl:3); pinned (curation.jsonl:4)"
    assert top not in [d.provenance.unit_id for d in risky] and len(risky) == 4
    assert chosen.notes[top] == "dropped (curation.jsonl:2)"


def test_the_documented_curation_example(sample_units, tmp_path):
    import re

    text = (Path(__file__).parents[1] / "docs" / "demonstrations.md").read_text(encoding="utf-8")
    block = re.search(r"\*\*Curation\.\*\*.*?```json\n(.*?)```", text, re.S).group(1)
    (tmp_path / "curation.jsonl").write_text(block, encoding="utf-8")
    curation = read_curation(tmp_path / "curation.jsonl", {u.unit_id for u in sample_units})
    risky = select_demonstrations(sample_units, SAMPLE_LABELS, curation=curation).demonstrations["risky"]
    assert [(d.provenance.unit_id, d.chosen_by) for d in risky[:2]] == [
        ("interviews/D03.txt#L58.1", "pinned"),
        ("interviews/D05.txt#L46.1", "pinned"),
    ]
    assert risky[1].situation == "Entering the main road: a short merge lane, a busy main road."
    assert "interviews/D17.txt#L50.1" not in [d.provenance.unit_id for d in risky]


@pytest.mark.parametrize(
    "lines, message, line",
    [
        (['{"unit": "nope", "op": "pin"}'], "no unit 'nope'", 1),
        (['{"unit": "%(u)s", "op": "drop"}', '{"unit": "%(u)s", "op": "pin"}'], "is dropped on line 1", 2),
        (['{"unit": "%(u)s", "op": "rewrite"}'], "a rewrite needs", 1),
        (["", '{"unit": "%(u)s", "op": "keep"}'], "Input should be 'pin', 'drop' or 'rewrite'", 2),
        (['{"unit": "%(u)s", "op": "rewrite", "Action": "fly"}'], "Input should be", 1),
        (['{"unit": "%(u)s"'], "not valid JSON", 1),
    ],
)
def test_curation_errors_name_the_line(sample_units, tmp_path, lines, message, line):
    unit = sample_units[0].unit_id
    path = tmp_path / "c.jsonl"
    path.write_text(
        "\n".join(text % {"u": unit} if "%(u)s" in text else text for text in lines) + "\n", encoding="utf-8"
    )
    with pytest.raises(InputError, match=message) as info:
        read_curation(path, {u.unit_id for u in sample_units})
    assert info.value.line == line


def test_pinning_an_unlabelled_or_unmapped_unit_needs_more(sample_units, tmp_path):
    unit = next(u for u in sample_units if u.driver_id == "D01" and u.condition == "u_turn")
    path = tmp_path / "c.jsonl"
    path.write_text(json.dumps({"unit": unit.unit_id, "op": "pin"}) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match="has no style label") as info:
        select_demonstrations(sample_units, SAMPLE_LABELS, curation=read_curation(path))
    assert info.value.line == 1
    small_talk = next(u for u in sample_units if u.driver_id == "D03" and u.condition is None)
    path.write_text(json.dumps({"unit": small_talk.unit_id, "op": "pin", "style": "risky"}) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match="unit is unmapped"):
        select_demonstrations(sample_units, SAMPLE_LABELS, curation=read_curation(path))


# --- the build stage ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def work_dir(tmp_path_factory) -> Path:
    """A work folder holding the drivers table the stage reads (labels of the sample study)."""
    work = tmp_path_factory.mktemp("work")
    source = PROCESSED / "drivers.csv"
    if source.is_file():
        table = pd.read_csv(source, usecols=["driver_id", "label"])
    else:
        ids = [f"D{n:02d}" for n in range(1, 25)]
        table = pd.DataFrame({"driver_id": ids, "label": [SAMPLE_LABELS.get(i, "unlabelled") for i in ids]})
    assert dict(zip(table.driver_id, table.label, strict=True)) == {
        **{f"D{n:02d}": "unlabelled" for n in range(1, 25)},
        **SAMPLE_LABELS,
    }
    table.to_parquet(work / "drivers.parquet")
    return work


@pytest.fixture(scope="module")
def stage_out(work_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("stage")
    assert stage_demonstrations(str(RAW), str(work_dir), str(out)) == []
    return out


def test_stage_writes_its_outputs(stage_out):
    written = sorted(str(p.relative_to(stage_out)) for p in stage_out.rglob("*") if p.is_file())
    assert written == sorted(OUTPUTS)
    assert demonstration_inputs(RAW, type("C", (), {})()) == tuple(f"interviews/D{n:02d}.txt" for n in range(1, 25))


def test_stage_records_validate_and_point_at_their_source(stage_out):
    schema = Demonstration.model_json_schema(by_alias=True)
    for style in ("cautious", "risky"):
        lines = (stage_out / "demonstrations" / f"{style}.jsonl").read_text(encoding="utf-8").splitlines()
        assert len(lines) == 4
        for line in lines:
            data = json.loads(line)
            jsonschema.validate(data, schema)
            record = Demonstration.model_validate(data)
            assert record.style == style and record.driver_id in SAMPLE_LABELS
            assert SAMPLE_LABELS[record.driver_id] == style
            source = (RAW / record.provenance.source).read_text(encoding="utf-8")
            p = record.provenance
            assert source[p.span_start : p.span_end] == record.text
            assert source.count("\n", 0, p.span_start) + 1 == p.line
            assert p.driver_id == record.driver_id and p.condition == record.condition
            if p.zh_span_start is not None:
                assert source[p.zh_span_start : p.zh_span_end] == record.text_zh
            # the style evidence is quoted from the demonstration's own text, in its language
            texts = {"en": record.text, "zh": record.text_zh}
            for cue in p.style_evidence:
                assert texts[cue["language"]][cue["start"] : cue["end"]] == cue["cue"]
        assert all(json.loads(x)["provenance"]["style_evidence"] for x in lines)  # each quotes its cue
        prompt = (stage_out / "prompts" / f"demonstration_{style}.txt").read_text(encoding="utf-8")
        assert [e.unit.model_dump() for e in extract(prompt)] == [
            {
                "situation": json.loads(x)["Situation"],
                "reasoning": json.loads(x)["Reasoning"],
                "action": json.loads(x)["Action"],
            }
            for x in lines
        ]
        coach = (stage_out / "prompts" / f"feedback_{style}.txt").read_text(encoding="utf-8")
        assert len(extract(coach)) == 4
    for kind in ("demonstration", "feedback"):
        assert extract((stage_out / "prompts" / f"{kind}_not-aligned.txt").read_text(encoding="utf-8")) == []


def test_stage_units_table(stage_out):
    table = pd.read_parquet(stage_out / "demonstrations" / "units.parquet")
    assert len(table) == 439 and table["unit_id"].is_unique
    import pyarrow.parquet as pq

    schema = pq.read_schema(stage_out / "demonstrations" / "units.parquet")
    assert str(schema.field("span_start").type) == "int64" and str(schema.field("zh_line").type) == "int64"
    assert str(schema.field("style_score").type) == "double" and str(schema.field("text").type) in (
        "string",
        "large_string",
    )
    chosen = table[table["selection"].str.contains("chosen, rank", na=False)]
    assert sorted(chosen["selection"].str.split(":").str[0]) == ["cautious"] * 4 + ["risky"] * 4
    mapped = table[table["condition"].notna()]
    assert (mapped["action"] != "unmapped").mean() > 0.95
    assert set(table["driver_label"]) == {"risky", "cautious", "unlabelled"}


def test_stage_is_deterministic(stage_out, work_dir, tmp_path):
    stage_demonstrations(str(RAW), str(work_dir), str(tmp_path))
    for rel in OUTPUTS:
        if rel.endswith(".parquet"):
            pd.testing.assert_frame_equal(pd.read_parquet(stage_out / rel), pd.read_parquet(tmp_path / rel))
        else:
            assert (stage_out / rel).read_bytes() == (tmp_path / rel).read_bytes(), rel


def test_stage_needs_the_driver_table(tmp_path):
    with pytest.raises(InputError, match="driver table not found"):
        stage_demonstrations(str(RAW), str(tmp_path), str(tmp_path / "out"))


def test_real_spreadsheet_demonstrations(tmp_path):
    """Selection on the real dataset, with labels given for the test (the dataset has none)."""
    units, _ = read_xlsx(shared("driving-thinking", "driving-thinking.xlsx"))
    labels = {"D17": "risky", "D19": "risky", "D06": "risky", "D08": "cautious", "D14": "cautious", "D09": "cautious"}
    selection = select_demonstrations(units, labels)
    write_outputs(selection, tmp_path)
    import openpyxl

    book = openpyxl.load_workbook(shared("driving-thinking", "driving-thinking.xlsx"), read_only=True)
    for style in ("cautious", "risky"):
        chosen = selection.demonstrations[style]
        # ranked, not filtered: these drivers' habits fill k = 4 per style
        assert len(chosen) == 4
        assert [d.rank for d in chosen] == list(range(1, len(chosen) + 1))
        for d in chosen:
            p = d.provenance
            assert p.sheet == "Bilingual ver." and labels[d.driver_id] == style
            assert book[p.sheet][p.cell].value[p.span_start : p.span_end] == d.text
            assert (d.style_score > 0) if style == "risky" else (d.style_score < 0)
    book.close()
    risky = selection.demonstrations["risky"]
    assert [(d.driver_id, d.provenance.cell, d.action.value) for d in risky] == [
        ("D19", "E21", "speed_down"),
        ("D17", "G19", "maintain_speed"),
        ("D06", "K8", "lane_changing_right"),
        ("D06", "E8", "speed_up"),
    ]
    cautious = selection.demonstrations["cautious"]
    assert [(d.driver_id, d.provenance.cell) for d in cautious] == [
        ("D09", "O11"),
        ("D08", "E10"),
        ("D08", "G10"),
        ("D08", "O10"),  # C10 went: its "it generally means coming to a stop" names no one who stops
    ]
    assert selection.shortfall == {}
    assert risky[0].situation == "The agent car is about to enter the main road, and there is a vehicle."
