"""Conditions read honestly: a question about a moment the phrase table does not know gives its
answers no condition, with a warning naming them; the table is extendable from the config; the
lexicon reads an overtake on the left the way the docs say."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from mad_data.core.driving_conditions import CONDITIONS, condition_named, extra_phrases, parse_condition
from mad_data.core.options.interviews import InterviewOptions
from mad_data.demos.cues import map_action
from mad_data.interviews.transcript import read_transcript

TRANSCRIPT = """Speaker 1: Next, let's look at crossing the intersection. What did you do?
Speaker 2: The light was green and nothing was coming, so I went straight through.
Speaker 1: Why not slow down?
Speaker 2: There was no need.
Speaker 1: Now, when you went round the roundabout behind the bus, what did you do?
Speaker 2: I slowed down and let the bus go first.
Speaker 1: And when you merged onto the highway behind the truck, what did you do?
Speaker 2: I overtook it on the left without waiting.
"""


@pytest.fixture
def transcript(tmp_path):
    path = tmp_path / "D07.txt"
    path.write_text(TRANSCRIPT, encoding="utf-8")
    return path


def test_an_unknown_moment_is_none_with_a_warning_never_inherited(transcript):
    units, warnings = read_transcript(transcript)
    assert [(u.unit_id, u.condition) for u in units] == [
        ("D07.txt#L2.1", "crossing_intersection"),
        ("D07.txt#L4.1", "crossing_intersection"),  # a follow-up keeps the condition
        ("D07.txt#L6.1", None),  # the roundabout: not crossing_intersection
        ("D07.txt#L8.1", "entering_main_road"),  # "merged onto" is in the table
    ]
    assert warnings == [
        "D07.txt:5: the question 'Now, when you went round the roundabout behind the bus, what did you do?' names "
        "no driving condition the phrase table knows: D07.txt#L6.1 get none, not the previous question's (add the "
        "phrase to interviews.condition_phrases)"
    ]


def test_the_phrase_table_is_extended_from_the_config(transcript):
    options = InterviewOptions(condition_phrases={"crossing_intersection": ["roundabout"], "u_turn": ["调个头"]})
    units, warnings = read_transcript(transcript, options)
    assert [u.condition for u in units] == [
        "crossing_intersection",
        "crossing_intersection",
        "crossing_intersection",
        "entering_main_road",
    ]
    assert warnings == []
    extra = extra_phrases(options.condition_phrases)
    assert condition_named("我在那里调个头", extra) == "u_turn"
    assert condition_named("我在那里调个头") is None
    assert parse_condition("Roundabout", extra) == "crossing_intersection" and parse_condition("Roundabout") is None


def test_a_phrase_for_an_unknown_condition_is_refused():
    with pytest.raises(ValidationError, match="unknown driving condition 'roundabout'"):
        InterviewOptions(condition_phrases={"roundabout": ["roundabout"]})
    with pytest.raises(ValidationError, match="a phrase must be 1-100 characters"):
        InterviewOptions(condition_phrases={"u_turn": [" "]})


def test_follow_up_questions_keep_the_condition_and_a_closing_remark_ends_it(tmp_path):
    path = tmp_path / "D08.txt"
    path.write_text(
        "Speaker 1: This is you making a U-turn. What did you do?\nSpeaker 2: I waited for a gap.\n"
        "Speaker 1: What about motorized vehicles?\nSpeaker 2: I let them pass.\n"
        "Speaker 1: Thanks, that's all.\nSpeaker 2: You're welcome.\n",
        encoding="utf-8",
    )
    units, warnings = read_transcript(path)
    assert [u.condition for u in units] == ["u_turn", "u_turn", None] and warnings == []


def test_every_documented_phrase_is_in_the_table():
    """docs/demonstrations.md lists the phrase table; each listed phrase names its condition."""
    from pathlib import Path

    docs = (Path(__file__).parents[1] / "docs" / "demonstrations.md").read_text(encoding="utf-8")
    for condition in CONDITIONS:
        row = next(line for line in docs.splitlines() if line.startswith(f"| `{condition.key}` |"))
        for name in (*condition.names, *condition.names_zh):
            assert f"`{name}`" in row, (condition.key, name)
            assert condition_named(name) == condition.key


@pytest.mark.parametrize(
    "text, action",
    [
        ("I overtook it on the left without waiting.", "lane_changing_left"),
        ("I overtake on the left.", "lane_changing_left"),
        ("I overtook the bus from the right.", "lane_changing_right"),
    ],
)
def test_overtaking_on_a_side_maps_to_that_side(text, action):
    assert map_action(text).action == action
