"""MDSI key validation, scoring by hand-checkable arithmetic, and answer checks."""

import pytest

from conftest import RAW
from mad_data.core.errors import InputError
from mad_data.survey.mdsi import canonical_factor, read_answers, read_key, score_driver


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


KEY = """item,factor,reverse
A1,risky,0
A2,risky,0
A3,high-velocity,1
A4,high-velocity,0
B1,patient,0
B2,patient,1
B3,careful,0
B4,careful,0
C1,anxious,0
"""


def test_scores_are_means_after_reverse_keying(tmp_path):
    key = read_key(write(tmp_path, "key.csv", KEY))
    assert key.structure == "8-factor"
    row = {"A1": 6, "A2": 5, "A3": 1, "A4": 4, "B1": 2, "B2": 5, "B3": 1, "B4": 2, "C1": 3}
    scores = score_driver("D01", row, key, min_answered=0.75)
    # risky (6+5)/2 = 5.5; high-velocity ((7-1)+4)/2 = 5.0; patient (2+(7-5))/2 = 2.0; careful 1.5
    assert scores.factors == {"anxious": 3.0, "risky": 5.5, "high-velocity": 5.0, "patient": 2.0, "careful": 1.5}
    assert (scores.risky, scores.cautious, scores.style) == (5.25, 1.75, "risky")
    assert scores.warnings == []


def test_threshold_and_dominant_rules(tmp_path):
    key = read_key(write(tmp_path, "key.csv", KEY))
    middling = {"A1": 3, "A2": 4, "A3": 4, "A4": 3, "B1": 4, "B2": 4, "B3": 4, "B4": 4, "C1": 6}
    # risky (3.5 + 3.0) / 2 = 3.25; cautious (patient (4 + 3) / 2 + careful 4.0) / 2 = 3.75
    assert score_driver("D", middling, key, 0.75).style == "none"
    assert score_driver("D", middling, key, 0.75, threshold=3.5).style == "cautious"
    assert score_driver("D", middling, key, 0.75, rule="dominant").style == "none"  # anxious is highest
    careful = dict(middling, C1=1, B3=6)
    assert score_driver("D", careful, key, 0.75, rule="dominant").style == "cautious"


def test_factor_with_too_few_answers_is_missing_with_a_warning(tmp_path):
    key = read_key(write(tmp_path, "key.csv", KEY))
    row = {"A1": 6, "A2": None, "A3": 1, "A4": 4, "B1": 2, "B2": 5, "B3": 1, "B4": 2, "C1": None}
    scores = score_driver("D07", row, key, min_answered=0.75)
    assert scores.factors["risky"] is None and scores.factors["anxious"] is None
    assert scores.risky is None and scores.cautious == 1.75 and scores.style == "none"
    assert scores.warnings == [
        "driver D07: MDSI factor anxious has 0 of 1 items answered (needs 1); factor missing",
        "driver D07: MDSI factor risky has 1 of 2 items answered (needs 2); factor missing",
    ]
    assert score_driver("D07", row, key, min_answered=0.5).factors["risky"] == 6.0


def test_four_factor_key(tmp_path):
    key = read_key(
        write(
            tmp_path,
            "key.csv",
            "item,factor,reverse\nq1,Reckless and careless,0\nq2,reckless_careless,0\n"
            "q3,Patient and careful,0\nq4,Angry and hostile,0\nq5,anxious,1\n",
        )
    )
    assert key.structure == "4-factor"
    assert key.factors() == ("reckless-careless", "anxious", "angry-hostile", "patient-careful")
    scores = score_driver("D", {"q1": 2, "q2": 1, "q3": 6, "q4": 3, "q5": 6}, key, 1.0)
    assert (scores.risky, scores.cautious, scores.style) == (1.5, 6.0, "cautious")
    assert scores.factors["anxious"] == 1.0


@pytest.mark.parametrize(
    "text,line,field,message",
    [
        ("item,factor,reverse\nA1,risky,0\nA1,careful,0\n", 3, "item", "item A1 is already in factor risky (line 2)"),
        ("item,factor,reverse\nA1,risky,0\nA2,speedy,0\n", 3, "factor", "unknown factor 'speedy'"),
        ("item,factor,reverse\nA1,risky,maybe\n", 2, "reverse", "reverse must be 0 or 1"),
        ("item,factor,reverse\nA1,risky,0\nA2,patient-careful,0\n", None, None, "mixes 8-factor (risky) and 4-factor"),
        ("item,factor,reverse\nA1,anxious,0\n", None, None, "no item of risky or high-velocity"),
        ("question,factor\nA1,risky\n", 1, None, "header must be item,factor,reverse"),
    ],
)
def test_bad_keys(tmp_path, text, line, field, message):
    with pytest.raises(InputError) as caught:
        read_key(write(tmp_path, "key.csv", text))
    assert (caught.value.line, caught.value.field) == (line, field)
    assert message in caught.value.message


@pytest.mark.parametrize(
    "text,line,field,message",
    [
        ("driver_id,A1,A2\nD01,3,7\n", 2, "A2", "driver D01: answer '7' is not an integer 1–6"),
        ("driver_id,A1,A2\nD01,3,2.5\n", 2, "A2", "answer '2.5' is not an integer 1–6"),
        ("driver_id,A1,A2,Z9\nD01,3,2,1\n", 1, "Z9", "item 'Z9' is not in the MDSI key"),
        ("driver_id,A1,A2\nD01,3,2\nD01,1,1\n", 3, "driver_id", "driver D01 already answered on line 2"),
        ("driver_id,A1\nD01,3\n", 1, None, "no column for key item(s) ['A2']"),
        ("driver_id,A1,A2\nD01,3\n", 2, None, "2 cells, expected 3"),
    ],
)
def test_bad_answers(tmp_path, text, line, field, message):
    key = read_key(write(tmp_path, "key.csv", "item,factor,reverse\nA1,risky,0\nA2,careful,0\n"))
    with pytest.raises(InputError) as caught:
        read_answers(write(tmp_path, "answers.csv", text), key)
    assert (caught.value.line, caught.value.field) == (line, field)
    assert message in caught.value.message


def test_factor_names_are_normalised():
    assert canonical_factor("High velocity") == "high-velocity"
    assert canonical_factor("distress_reduction") == "distress-reduction"
    assert canonical_factor("Angry and Hostile") == "angry-hostile"


def test_sample_key_and_answers():
    key = read_key(RAW / "mdsi" / "key.csv")
    answers = read_answers(RAW / "mdsi" / "answers.csv", key)
    assert key.structure == "8-factor" and len(key.items) == 44
    assert sorted(answers.rows) == [f"D{n:02d}" for n in range(1, 25)]
    styles = {d: score_driver(d, row, key, 0.75).style for d, row in answers.rows.items()}
    assert sorted(d for d, s in styles.items() if s == "risky") == ["D03", "D05", "D11", "D17", "D22"]
    assert sorted(d for d, s in styles.items() if s == "cautious") == ["D08", "D14", "D20"]
