"""demos.frame = "agent": the driver's first person rewritten into the framework's "the agent
car", by rule, on real units; the hand check that keeps "driver" the default."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from conftest import RAW, shared
from mad_data.core.options.demos import DemosSection
from mad_data.demos.frame import agent_frame, agent_situation
from mad_data.demos.selection import select_demonstrations
from mad_data.demos.structure import structure
from mad_data.interviews import read_interviews, read_xlsx

CHECK = Path(__file__).parent / "data" / "agent_frame_check.jsonl"
SAMPLE_LABELS = {"D03": "risky", "D11": "risky", "D17": "risky", "D08": "cautious", "D20": "cautious"}


@pytest.mark.parametrize(
    "said, agent",
    [
        (
            "I was picking up speed after the junction when the next light turned yellow.",
            "The agent car was picking up speed after the junction when the next light turned yellow.",
        ),
        (
            "I'd rather stop early than brake hard at the line. I eased off the throttle and rolled up to the line.",
            "The agent car would rather stop early than brake hard at the line. The agent car eased off the throttle "
            "and rolled up to the line.",
        ),
        (
            "I think I usually try to keep my distance; the car in front of me was slow.",
            "The agent car thinks it usually tries to keep its distance; the car in front of it was slow.",
        ),
        (
            "If I see an approaching vehicle, I signal in advance and then stop completely. \"You go first, I'll "
            'follow."',
            'If the agent car sees an approaching vehicle, it signals in advance and then stops completely. "You go '
            "first, I'll follow.\"",
        ),
        (
            "I've seen it before, I'm careful and I don't rush.",
            "The agent car has seen it before, it is careful and it doesn't rush.",
        ),
        ("I'd stopped already when the bus pulled out.", "The agent car had stopped already when the bus pulled out."),
        (
            "I look left, keeping my foot on the brake.",
            "The agent car looks left, keeping light pressure on the brake.",
        ),
        ("I slow down, with my foot resting on the brake.", "The agent car slows down, with the brake covered."),
        ("I tilt my head to look further.", "The agent car tilts the driver's head to look further."),
        # a clause of its own suspends the agreement, the comma that closes it gives it back
        (
            "I check the mirror, judge if the following car is far away, and then accelerate.",
            "The agent car checks the mirror, judges if the following car is far away, and then accelerates.",
        ),
        ("I stop, wait for it to pass, then proceed.", "The agent car stops, waits for it to pass, then proceeds."),
        # an infinitive's second verb stays an infinitive
        ("I always try to brake and slow down.", "The agent car always tries to brake and slow down."),
        (
            "I signal and then stop if they come and wait.",
            "The agent car signals and then stops if they come and wait.",
        ),
        ("A slow car makes me impatient, so I pass it.", "A slow car makes the agent car impatient, so it passes it."),
        ("I keep my car in the middle.", "The agent car keeps itself in the middle."),
        ("My car is slow, so I keep my vehicle left.", "The agent car is slow, so it keeps itself left."),
        # a possessive in a phrase leading into the driver as subject points forward
        (
            "After checking my mirrors twice, I moved over to the right.",
            "After checking its mirrors twice, the agent car moved over to the right.",
        ),
        ("My mirror shows a car, so I wait.", "The agent car's mirror shows a car, so it waits."),
        # the driver's foot put down is the agent car's accelerator, in the tense of its sentence
        (
            "I put my foot down and slipped into the gap.",
            "The agent car pressed hard on the accelerator and slipped into the gap.",
        ),
        ("I put my foot down and go.", "The agent car presses hard on the accelerator and goes."),
        ("Accelerate slowly", "Accelerate slowly"),
    ],
)
def test_first_person_becomes_the_agent_car(said, agent):
    assert agent_frame(said) == agent


def test_the_situation_keeps_its_condition_label():
    assert agent_situation(
        "Crossing an intersection: Just before the junction my lane had a queue.", "Crossing an intersection"
    ) == ("Crossing an intersection: Just before the junction the agent car's lane had a queue.")


def _units() -> dict:
    units = {u.unit_id: u for u in read_interviews(RAW / "interviews")[0]}
    units.update({u.unit_id: u for u in read_xlsx(shared("driving-thinking", "driving-thinking.xlsx"))[0]})
    return units


def test_the_hand_check_is_current_and_the_agent_frame_is_not_the_default():
    """50 real units (25 sample, 25 of the spreadsheet) rewritten and checked by hand; a rule change
    that alters any rewrite fails here until the check is redone."""
    rows = [json.loads(line) for line in CHECK.read_text(encoding="utf-8").splitlines()]
    units = _units()
    agent = DemosSection(frame="agent")
    for row in rows:
        scored = structure(units[row["unit_id"]], agent)
        digest = hashlib.sha256(f"{scored.situation}\n{scored.reasoning}".encode()).hexdigest()
        assert digest == row["agent_sha256"], f"{row['unit_id']}: the rewrite changed; check it again by hand"
    right = sum(r["right"] for r in rows)
    # 96 %; the first pass was 43 / 50, three rule fixes made it 47, the agreement after an if-clause 48
    assert (right, len(rows)) == (48, 50)
    assert sum(r["first_pass"] == "right" for r in rows) == 43
    assert DemosSection().frame == "framework"  # the agent frame rewrites the driver's words; it is not the default


def test_the_agent_frame_keeps_the_driver_s_words_in_the_record():
    units = read_interviews(RAW / "interviews")[0]
    unit = next(u for u in units if u.unit_id == "interviews/D06.txt#L66.2")
    scored = structure(unit, DemosSection(frame="agent"))
    assert scored.situation == (
        "Accelerating on a straight road: The agent car was picking up speed after the junction when the next "
        "light turned yellow."
    )
    assert scored.situation_as_said == (
        "Accelerating on a straight road: I was picking up speed after the junction when the next light turned yellow."
    )
    assert scored.reasoning_as_said.startswith("I'd rather stop early") and scored.reasoning.startswith(
        "The agent car would rather stop early"
    )
    assert structure(unit, DemosSection(frame="driver")).situation_as_said is None
    selection = select_demonstrations(units, SAMPLE_LABELS, DemosSection(frame="agent"))
    for demo in selection.demonstrations["cautious"] + selection.demonstrations["risky"]:
        assert demo.situation_as_said and demo.reasoning_as_said
        assert " I " not in f" {demo.situation} {demo.reasoning} ".replace('"', " ")
        assert "agent car" in demo.situation + demo.reasoning
