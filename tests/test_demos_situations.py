"""A demonstration's Situation states a situation: on the sample's committed prompt files, on a
build of the published spreadsheet with given labels, and unit by unit."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import PROCESSED, RAW, shared
from mad_data.core.driving_conditions import CONDITIONS
from mad_data.core.options.demos import DemosSection
from mad_data.demos.prompts import extract
from mad_data.demos.situation import situation_from_question, situation_problem, split_situation
from mad_data.demos.structure import structure
from mad_data.engine.runner import run_build
from mad_data.interviews import read_interviews
from mad_data.interviews.model import InterviewUnit
from mad_data.study_plan.plan import plan

#: the driver's own words split into Situation and Reasoning (the prompts use demos.frame = "framework")
DRIVER = DemosSection(frame="driver")
LABELS = tuple(c.label for c in CONDITIONS) + ("While driving",)
#: openings the issue found standing in for a situation
FILLER = re.compile(r"^(?:here|at that point|at this point|after overtaking|i remember|then|so|well|okay)\b", re.I)


def _problems(prompt: Path) -> list[str]:
    """Every demonstration in a prompt file whose Situation states no situation (fewer than five
    words beyond the condition label), opens with filler, or is repeated by its Reasoning."""
    found = []
    for item in extract(prompt.read_text(encoding="utf-8"), str(prompt)):
        situation, reasoning = item.unit.situation, item.unit.reasoning
        label = next((lab for lab in LABELS if situation.startswith(lab + ": ")), None)
        body = situation[len(label) + 2 :] if label else ""
        words = re.findall(r"[\w'-]+", body.lower())
        if len(words) < 5:
            found.append(f"{prompt.name}:{item.line}: no situation: {situation!r}")
        elif FILLER.match(body):
            found.append(f"{prompt.name}:{item.line}: filler-led: {situation!r}")
        elif " ".join(words) in " ".join(re.findall(r"[\w'-]+", reasoning.lower())):
            found.append(f"{prompt.name}:{item.line}: Reasoning repeats the Situation: {reasoning!r}")
        elif situation_problem(situation, reasoning, label):
            found.append(f"{prompt.name}:{item.line}: {situation_problem(situation, reasoning, label)}")
    return found


def _demonstration_count(folder: Path) -> int:
    return sum(len(extract(p.read_text(encoding="utf-8"))) for p in folder.glob("demonstration_*.txt"))


def _framework_problems(prompt: Path) -> list[str]:
    """Every demonstration of a prompt file not in the framework's words (demos.frame = framework):
    a Situation that is not the agent's state in at most 30 words, a Reasoning that is not whole
    sentences for the agent in at most 40, or one that repeats the Situation."""
    first_person = re.compile(r"\b(?:I|I'm|me|my|we|our)\b")
    found = []
    for item in extract(prompt.read_text(encoding="utf-8"), str(prompt)):
        situation, reasoning = item.unit.situation, item.unit.reasoning
        where = f"{prompt.name}:{item.line}"
        if not (situation.startswith("The agent car ") and situation.endswith(".")) or len(situation.split()) > 30:
            found.append(f"{where}: not the agent's state: {situation!r}")
        if not (reasoning[:1].isupper() and reasoning.endswith(".")) or len(reasoning.split()) > 40:
            found.append(f"{where}: not whole sentences within 40 words: {reasoning!r}")
        if first_person.search(reasoning) or FILLER.match(reasoning):
            found.append(f"{where}: not put for the agent: {reasoning!r}")
        if situation.rstrip(".") in reasoning:
            found.append(f"{where}: Reasoning repeats the Situation: {reasoning!r}")
    return found


def test_the_sample_prompt_files_state_every_situation():
    prompts = sorted((PROCESSED / "prompts").glob("*.txt"))
    assert len(prompts) == 6
    assert _demonstration_count(PROCESSED / "prompts") == 8
    assert [p for path in prompts for p in _framework_problems(path)] == []


def test_the_issue_s_sample_unit_gets_its_situation_and_a_reasoning_that_goes_on():
    units = pd.read_parquet(PROCESSED / "demonstrations" / "units.parquet").set_index("unit_id")
    unit = units.loc["interviews/D08.txt#L82.1"]
    # the driver's words keep the split's Situation (no "At that point") beside the rendering
    assert unit["situation_as_said"] == (
        "Accelerating on a straight road: I was picking up speed after the junction when the next light turned yellow."
    )
    assert unit["situation"] == "The agent car is accelerating on a straight road."
    assert unit["reasoning"] == (
        "It wasn't worth the risk; one more minute doesn't matter. The agent car eased off the throttle and rolled "
        "up to the line."
    )
    assert unit["action"] == "speed_down"


def test_no_sample_unit_keeps_a_filler_situation():
    units = pd.read_parquet(PROCESSED / "demonstrations" / "units.parquet")
    said = units["situation_as_said"].fillna(units["situation"])  # the driver's words, split
    bodies = said.str.split(": ", n=1).str[1].fillna("")
    assert not bodies.isin(["Here", "At that point", "After overtaking"]).any()
    assert not bodies.str.match(FILLER).any()
    rendered = units[units["situation_as_said"].notna()]
    assert rendered["situation"].str.startswith("The agent car ").all()
    thin = rendered["situation_problem"].fillna("").str.startswith("states only the manoeuvre")
    labelled = rendered[thin & (rendered["driver_label"] != "unlabelled") & rendered["candidate_rank"].notna()]
    assert len(labelled) and labelled["flags"].str.contains("situation: states only the manoeuvre").all()
    assert (len(units), len(rendered), int(thin.sum())) == (439, 321, 142)


@pytest.fixture(scope="module")
def spreadsheet_build(tmp_path_factory) -> Path:
    raw = tmp_path_factory.mktemp("sheet") / "raw"
    (raw / "interviews").mkdir(parents=True)
    shutil.copy(shared("driving-thinking", "driving-thinking.xlsx"), raw / "interviews" / "driving-thinking.xlsx")
    (raw / "mad-data.toml").write_text(
        '[study]\nname = "driving-thinking"\n\n[demos]\nframe = "driver"\n', encoding="utf-8"
    )
    given = {"D03": "risky", "D11": "risky", "D08": "cautious", "D20": "cautious"}
    rows = [f"D{n:02d},ordinary,{given.get(f'D{n:02d}', '')}" for n in range(1, 25)]
    (raw / "drivers.csv").write_text("driver_id,group,label\n" + "\n".join(rows) + "\n", encoding="utf-8")
    out = raw.parent / "processed"
    run_build(raw, out, plan)
    return out


def test_the_spreadsheet_build_states_situations_first(spreadsheet_build):
    """Candidates are ranked, not filtered (issue 22): a Situation that states nothing beyond its
    condition is chosen only once the style's candidates that state one are used up."""
    prompts = sorted((spreadsheet_build / "prompts").glob("*.txt"))
    assert len(prompts) == 6
    assert _demonstration_count(spreadsheet_build / "prompts") == 8
    units = pd.read_parquet(spreadsheet_build / "demonstrations" / "units.parquet")
    for style in ("cautious", "risky"):
        mine = units[(units["driver_label"] == style) & units["candidate_rank"].notna()]
        stated = int((~mine["flags"].fillna("").str.contains("situation:")).sum())
        problems = _problems(spreadsheet_build / "prompts" / f"demonstration_{style}.txt")
        assert len(problems) <= max(0, 4 - stated), (style, problems)


def test_the_spreadsheet_s_condition_plus_first_sentence_is_no_longer_a_situation(spreadsheet_build):
    units = pd.read_parquet(spreadsheet_build / "demonstrations" / "units.parquet")
    (index,) = units.index[units["unit_id"].str.endswith("driving-thinking.xlsx#Bilingual ver.!E17.1")]
    unit = units.loc[index]  # "Entering a service road: 1) Check …"
    assert unit["situation"] == "Entering the main road."
    assert unit["reasoning"].startswith("Entering a service road: 1) Check for approaching vehicles")
    assert unit["situation_problem"] == "the Situation states no situation beyond its condition (0 word(s))"
    assert unit["situation_source"] == "none"


def test_a_leading_clause_is_the_situation_and_the_rest_the_reasoning():
    split = split_situation(
        "If the vehicle ahead is slow and I wish to overtake, I first look to the left, gauge the speed, and then "
        "signal. If the lane is clear, I return to my lane after overtaking.",
        "en",
    )
    assert (split.situation, split.source) == ("If the vehicle ahead is slow and I wish to overtake", "clause")
    assert split.reasoning.startswith("I first look to the left, gauge the speed")


def test_an_inner_condition_stays_a_branch_in_the_reasoning():
    split = split_situation(
        "Continue moving while being ready to yield. If there are pedestrians crossing, it generally means coming "
        "to a stop.",
        "en",
    )
    assert split.situation == "If there are pedestrians crossing"
    assert (
        split.reasoning
        == "Continue moving while being ready to yield. In that case, it generally means coming to a stop."
    )


@pytest.mark.parametrize(
    "text",
    [
        "And I was approaching the U-turn opening in the left lane. You have to be slow to get round in one go.",
        "Here, I was approaching the U-turn opening in the left lane. You have to be slow to get round in one go.",
        "At that point, I was approaching the U-turn opening in the left lane. You have to be slow to get round.",
        "I remember I was approaching the U-turn opening in the left lane. You have to be slow to get round.",
    ],
)
def test_filler_openings_are_dropped(text):
    split = split_situation(text, "en")
    assert split.situation == "I was approaching the U-turn opening in the left lane."
    assert not split.reasoning.startswith(("Here", "At that point", "I remember", "I was approaching"))


def test_a_decision_is_not_a_situation():
    split = split_situation("I slowed down and let the bus go first. The road was wet.", "en")
    assert (split.situation, split.source) == ("", "none")
    assert split.reasoning == "I slowed down and let the bus go first. The road was wet."
    assert situation_problem("Turning at a junction.", split.reasoning, "Turning at a junction") == (
        "the Situation states no situation beyond its condition (0 word(s))"
    )


def test_problems_are_named():
    label = "Turning at a junction"
    assert situation_problem(f"{label}: At that point", "x", label).startswith("the Situation states no situation")
    assert situation_problem(f"{label}: Here, the light was red and a van was waiting.", "x", label) == (
        "the Situation opens with filler ('Here,')"
    )
    assert situation_problem(
        f"{label}: The light was red and a van was waiting.",
        "The light was red and a van was waiting. I stopped.",
        label,
    ) == ("the Reasoning repeats the Situation")
    assert situation_problem(f"{label}: The light was red and a van was waiting.", "I stopped.", label) is None


def _transcript_unit(text: str, question: str, condition: str | None) -> InterviewUnit:
    return InterviewUnit(
        unit_id="interviews/D99.txt#L9.1",
        driver_id="D99",
        condition=condition,
        language="en",
        text=text,
        text_en=text,
        source="interviews/D99.txt",
        line=9,
        span_start=0,
        span_end=len(text),
        question=question,
        alignment="english_only",
        index=1,
        marker="start",
    )


def test_a_unit_without_a_situation_takes_it_from_its_question():
    question = "And when you merged onto the highway behind the truck, what did you do?"
    assert situation_from_question(question, ("merge onto",)) == "I merged onto the highway behind the truck"
    scored = structure(_transcript_unit("I just put my foot down.", question, "entering_main_road"), DRIVER)
    assert scored.situation == "Entering the main road: I merged onto the highway behind the truck"
    assert scored.reasoning == "I just put my foot down."
    assert (scored.situation_source, scored.situation_problem) == ("question", None)


def test_the_question_s_verb_is_kept_in_the_first_person():
    question = "And when you're at an intersection without traffic lights, what do you do?"
    assert situation_from_question(question) == "I am at an intersection without traffic lights"
    assert situation_from_question("When you were behind the bus at the light, what did you do?") == (
        "I was behind the bus at the light"
    )


def test_a_question_that_only_names_the_condition_gives_no_situation():
    question = "The video has reached the part where you were entering the main road. What was going through your mind?"
    names = next(c.names for c in CONDITIONS if c.key == "entering_main_road")
    assert situation_from_question(question, names) == ""
    scored = structure(_transcript_unit("I just put my foot down.", question, "entering_main_road"), DRIVER)
    assert scored.situation == "Entering the main road."
    assert scored.situation_problem.startswith("the Situation states no situation")


def test_every_sample_unit_s_reasoning_is_its_text_less_its_situation():
    units, _ = read_interviews(RAW / "interviews")
    for unit in units:
        scored = structure(unit, DRIVER)
        if scored.situation_source != "sentences":
            continue
        body = scored.situation.split(": ", 1)[1]
        assert body not in scored.reasoning
        assert body.rstrip(".").lower() in " ".join(unit.text_en.split()).lower()
