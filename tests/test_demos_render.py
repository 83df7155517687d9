"""Issue 22 point 2: the Situation from facts with spans, the Reasoning as whole sentences."""

from mad_data.demos.facts import Fact, check_facts, extract_facts
from mad_data.demos.render import render, whole_sentence, words

TEXT = "There was a pedestrian approaching from the right, 4 meters away, and the light was green. I stopped because he was close."


def test_situation_states_only_facts_of_the_text():
    out = render(TEXT, "en", "turning", "stop")
    assert out.situation == (
        "The agent car is preparing to turn, there is a pedestrian approaching on the right, and the traffic light is green."
    )
    assert out.reasoning == "The agent car stopped because he was close."
    assert out.problem is None
    assert check_facts(out.facts, TEXT, "turning") == []
    assert words(out.situation) <= 30 and words(out.reasoning) <= 40


def test_a_fact_absent_from_the_text_is_a_problem():
    fake = Fact("light", "the light was green", 70, 89, colour="red")
    assert check_facts([fake], TEXT, "turning") == ["fact 1 (light): colour 'red' not in 'the light was green'"]
    absent = Fact("vehicle_behind", "a following car", 0, 15)
    assert check_facts([absent], TEXT, "turning") == ["fact 1 (vehicle_behind): 'a following car' is not in the source"]


def test_a_cut_clause_is_not_a_whole_sentence():
    assert not whole_sentence("in that case, I directly enter signaling.")
    assert whole_sentence("The agent car stopped because he was close.")


def test_chinese_facts_carry_their_spans():
    text = "右转时右侧有行人过来，前方是红灯。我停下等行人过去。"
    facts = extract_facts(text, "zh", "turning")
    assert [(f.kind, f.side) for f in facts[:2]] == [("manoeuvre", "right"), ("pedestrian", "right")]
    assert text[facts[1].start : facts[1].end] == facts[1].quote
    assert check_facts(facts, text, "turning", "zh") == []
