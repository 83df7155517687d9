"""Issue 22 point 2: the Situation from facts with spans, the Reasoning as whole sentences."""

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action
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


def _facts(text, language="en", condition="turning"):
    return [(f.kind, f.quote, f.negated) for f in extract_facts(text, language, condition)[1:]]


def test_a_road_user_looked_for_assumed_or_hypothetical_is_no_fact():
    # a check or an assumption states neither presence nor absence; a hypothetical light no colour
    assert _facts("First check the right rearview mirror for pedestrians and vehicles. If clear, I proceed.") == []
    assert _facts("I merge, assuming no vehicles would come from the right.") == []
    assert _facts("I check the mirror to ensure no vehicles were behind me.") == []
    assert _facts("There's a risk that the motorcycle might start moving as the light turns green.") == []
    # a list the check goes on with after a comma is watched too
    assert _facts("I look in the mirror, checking the following vehicles, and then the oncoming traffic.") == []
    # the habit's own condition is a fact of the case it states
    assert _facts("If there are no vehicles, I merge.") == [("vehicle", "no vehicles", True)]


def test_a_fact_quotes_its_noun_phrase_and_places_are_not_road_users():
    assert _facts("I should stop and give way to non-motorized traffic.") == [
        ("non_motorised", "non-motorized traffic", False)
    ]
    assert _facts("I accelerate after passing the pedestrian crossing, using the non-motorized lane.") == []
    facts = extract_facts(TEXT, "en", "turning")
    assert [(f.kind, f.quote) for f in facts[1:]] == [
        ("pedestrian", "a pedestrian approaching from the right"),
        ("light", "light was green"),
    ]
    text = "I saw two pedestrians 4 meters away on the left, so I stopped."
    (fact,) = extract_facts(text, "en", "turning")[1:]
    assert (fact.quote, fact.distance, fact.side) == ("two pedestrians 4 meters away on the left", "4 meters", "left")
    assert check_facts(facts, TEXT, "turning") == [] and check_facts([fact], text, "turning") == []


def test_a_negated_presence_renders_as_absence():
    text = "There weren't any cars ahead, and the road was clear of pedestrians. I accelerate to pass."
    out = render(text, "en", "straight_accelerating", "speed_up")
    assert out.situation == (
        "The agent car is accelerating on a straight road, there are no vehicles ahead, and there are no pedestrians."
    )
    assert [f.negated for f in out.facts[1:]] == [True, True] and check_facts(
        out.facts, text, "straight_accelerating"
    ) == []
    assert _facts("I do not pass the vehicle ahead.") == [
        ("vehicle_ahead", "the vehicle ahead", False)
    ]  # a negated action
    zh = "路口没有任何行人，我确保后方没有车辆。我直接加速通过。"
    assert _facts(zh, "zh") == [("pedestrian", "没有任何行人", True)]
    assert render(zh, "zh", "crossing_intersection", "speed_up").situation == "智能车正在通过路口，没有行人。"


def test_the_reasoning_drops_a_connective_and_skips_a_sentence_whose_antecedent_was_cut():
    text = (
        "I check the mirror. In such cases, I refrain from overtaking. Also, I stop when there is a pedestrian ahead."
    )
    out = render(text, "en", "turning", "stop")
    assert out.reasoning == "The agent car stops when there is a pedestrian ahead."
    assert not whole_sentence("In such cases, the agent car refrains from overtaking.")
    assert not whole_sentence("They often rush to beat the light.")
    assert not whole_sentence("This is because the left side offers a broader view.")
    assert whole_sentence("This is because the left side offers a broader view.", alone=False)
    assert whole_sentence("It is important to edge the car out.")
    assert not whole_sentence("右侧有行人时这时我停下。".replace("右侧有行人时", ""), "zh")


def test_the_reasoning_is_the_agent_s_and_carries_the_action_not_an_observation_before_it():
    text = (
        "When turning right, I look to the left. However, I glance to the right to prevent a collision with "
        "bikes. While turning, I slightly engage the brake to prepare for anything, as a pedestrian is near."
    )
    out = render(text, "en", "turning", "speed_down")
    assert (
        out.reasoning
        == "While turning, the agent car slightly engages the brake to prepare for anything, as a pedestrian is near."
    )
    out = render(
        "There is a pedestrian on the right. My speed decreases as I believe it is safer.",
        "en",
        "turning",
        "speed_down",
    )
    assert out.reasoning == "The agent car's speed decreases as it believes it is safer."
    out = render(
        "For turning right, there is a cyclist on the right. If clear, proceed quickly.",
        "en",
        "turning",
        "normal_behavior",
    )
    assert (
        out.situation == "The agent car is preparing to turn right, and there is a non-motorised vehicle on the right."
    )
    # "If clear," needs the sentence that says what must be clear: not a Reasoning of its own
    assert out.reasoning == "" and out.problem.startswith("the sentence of the action is not a whole sentence")
    out = render(
        "For turning right, there is a cyclist on the right. If the lane is clear, proceed quickly.",
        "en",
        "turning",
        "normal_behavior",
    )
    assert out.reasoning == "If the lane is clear, the agent car should proceed quickly."
    zh = render("右转时右侧有行人。所以我停下等行人过去。", "zh", "turning", "stop")
    assert (zh.situation, zh.reasoning) == ("智能车准备右转，右侧有行人。", "智能车停下等行人过去。")


HELD = "I held the same speed and didn't touch the brake."
AGENT_HELD = "The agent car held the same speed and didn't touch the brake."


def test_the_sample_s_motive_stays_with_its_action():
    # the bundled sample's units (raw/interviews/D17, D11, D02): the motive before the action was lost
    text = (
        "A couple of pedestrians were walking towards the corner, still a few metres away. They were far enough "
        "away that I could get round before they reached my side. " + HELD
    )
    out = render(text, "en", "turning", "maintain_speed")
    assert out.situation == "The agent car is preparing to turn, and there are pedestrians."
    assert out.reasoning == (
        "The pedestrians were far enough away that the agent car could get round before they reached its side. "
        + AGENT_HELD
    )
    text = (
        "At the end of the slip road a car was coming up in the lane I wanted. I judged I was ahead of it and "
        "didn't want to stop at the end. " + HELD
    )
    assert render(text, "en", "entering_main_road", "maintain_speed").reasoning == (
        "The agent car judged it was ahead of it and didn't want to stop at the end. " + AGENT_HELD
    )
    text = (
        "Here, I was picking up speed after the junction when the next light turned yellow. It wasn't worth the "
        "risk; one more minute doesn't matter. I eased off the throttle and rolled up to the line."
    )
    assert render(text, "en", "straight_accelerating", "speed_down").reasoning == (
        "It wasn't worth the risk; one more minute doesn't matter. "
        "The agent car eased off the throttle and rolled up to the line."
    )


def test_a_reason_right_before_or_after_the_action_is_kept_in_text_order_within_40_words():
    out = render("I judged the gap was big enough. " + HELD, "en", "turning", "maintain_speed")
    assert out.reasoning == "The agent car judged the gap was big enough. " + AGENT_HELD
    out = render(
        "The light ahead turned yellow. I eased off the throttle. I didn't want to risk running the red.",
        "en",
        "straight_accelerating",
        "speed_down",
    )
    assert out.reasoning == "The agent car eased off the throttle. The agent car didn't want to risk running the red."
    out = render("I thought it was safe. " + HELD + " I wanted to keep moving.", "en", "turning", "maintain_speed")
    assert out.reasoning == (
        "The agent car thought it was safe. " + AGENT_HELD + " The agent car wanted to keep moving."
    )
    # a habit of looking with its own purpose is not the action's motive; a reason over the limit is left out
    out = render("I glance to the right to avoid a collision with bikes. " + HELD, "en", "turning", "maintain_speed")
    assert out.reasoning == AGENT_HELD
    long = (
        "I judged, after a long look at the whole junction and at everything that was moving around it on both "
        "sides, that the gap in front of me was just about big enough for the car. "
    )
    out = render(long + HELD, "en", "turning", "maintain_speed")
    assert out.reasoning == AGENT_HELD and words(out.reasoning) <= 40


def test_an_opening_pronoun_is_put_as_the_road_user_the_situation_states():
    out = render(
        "The car in front of me in the U-turn lane kept hesitating. It was so slow that I wanted to go round it. "
        "I gave it plenty of throttle.",
        "en",
        "u_turn",
        "speed_up",
    )
    assert out.situation == "The agent car is preparing to make a U-turn, and there is a vehicle ahead."
    assert out.reasoning == (
        "The vehicle ahead was so slow that the agent car wanted to go round it. The agent car gave it plenty of "
        "throttle."
    )
    out = render(
        "A pedestrian was waiting at the corner. So she was far enough away that I could get round. " + HELD,
        "en",
        "turning",
        "maintain_speed",
    )
    assert out.reasoning == ("The pedestrian was far enough away that the agent car could get round. " + AGENT_HELD)
    assert whole_sentence("It wasn't worth the risk; one more minute doesn't matter.")


def test_a_pronoun_that_stands_for_no_stated_road_user_is_still_skipped():
    they = " They were far enough away that I could get round. " + HELD
    # a road user looked for, absent, of another case (not in the Situation) or of the wrong number
    for before in (
        "I checked the mirror for pedestrians.",
        "There were no pedestrians at the corner.",
        "When pedestrians are at the corner, I wait.",
        "A car was coming from the left.",
    ):
        out = render(before + they, "en", "turning", "maintain_speed")
        assert out.reasoning == AGENT_HELD, before
        assert "I " not in out.reasoning and "my " not in out.reasoning


def test_a_part_after_a_semicolon_is_joined_as_english_not_as_a_heading_or_a_fragment():
    out = render(
        "I didn't yield because the oncoming vehicle indicated a right turn; for left turns: I first look left, "
        "then right.",
        "en",
        "crossing_intersection",
        "normal_behavior",
    )
    assert out.reasoning == (
        "The agent car didn't yield because the oncoming vehicle indicated a right turn; for left turns, the agent car "
        "first looks left, then right."
    )
    out = render(
        "I assess whether a U-turn can be done in one move; if so, I stick closer to the right; aiming to complete "
        "the U-turn in one action.",
        "en",
        "u_turn",
        "normal_behavior",
    )
    # the closing aim of several cases is not hung on the last one
    assert out.reasoning.endswith("; if so, the agent car sticks closer to the right.")


def test_an_also_that_adds_to_a_sentence_cut_away_goes():
    out = render(
        "I watch the mirrors. My speed also decreases as I believe there's little difference between the turns.",
        "en",
        "crossing_intersection",
        "speed_down",
    )
    assert out.reasoning == (
        "The agent car's speed decreases as it believes there's little difference between the turns."
    )


def test_fragments_dangling_participles_and_the_driver_s_body_are_not_sentences_of_the_agent():
    assert not whole_sentence("Roughly 40/50 km/h.")
    assert not whole_sentence("Speed is reduced before the turn, accelerating only after the crossing.")
    assert not whole_sentence("The agent car tilts the driver's head to look further.")
    assert whole_sentence("The agent car gave it plenty of throttle.")
    assert whole_sentence("Speed is reduced before the turn, and the agent car accelerates after the crossing.")
    out = render("Speed habit: roughly 40/50 km/h,", "en", "driving_straight", "maintain_speed")
    assert out.reasoning == "" and out.problem


def test_a_subject_pronoun_after_the_agent_car_is_put_as_the_road_user_it_stands_for():
    out = render(
        "The car in front of me in the U-turn lane kept hesitating. I was getting impatient and wanted to go the "
        "moment it did. I gave it plenty of throttle.",
        "en",
        "u_turn",
        "speed_up",
    )
    assert out.reasoning == (
        "The agent car was getting impatient and wanted to go the moment the vehicle ahead did. The agent car gave it "
        "plenty of throttle."
    )
    out = render(
        "A car ahead was going noticeably slower than everyone else. Sitting behind a slow car makes me impatient. "
        "So I pulled out to the left.",
        "en",
        "driving_straight",
        "lane_changing_left",
    )
    assert (
        out.reasoning
        == "Sitting behind a slow car makes the agent car impatient. So the agent car pulled out to the left."
    )


def test_what_the_second_reader_found_is_not_rendered_again():
    # another approach's light is not the agent's own
    out = render(
        "Upon noticing a red light to the left while planning a right turn, I stop to let the non-motorized "
        "vehicles proceed.",
        "en",
        "turning",
        "stop",
    )
    assert "red" not in out.situation
    assert render("When the light is red, I stop behind the line.", "en", "turning", "stop").situation == (
        "The agent car is preparing to turn, and the traffic light is red."
    )
    # the one overtaking is not the clause's subject
    assert not whole_sentence("When overtaking, hesitation is not an option; it's crucial to press the accelerator.")
    assert whole_sentence("When approaching an intersection, the agent car always presses the brake.")
    # the driver's own vehicle is the agent car
    out = render(
        "When overtaking from the left, I partially edge out the vehicle to assess whether it has the conditions for "
        "overtaking.",
        "en",
        "lane_change_overtake",
        "lane_changing_left",
    )
    assert out.reasoning == (
        "When overtaking from the left, the agent car partially edges out to assess whether it has the conditions "
        "for overtaking."
    )


def test_what_the_third_reader_found_is_not_rendered_again():
    assert not whole_sentence("During heavy traffic, turns must be made slowly to edge forward and avoid bikes.")
    assert whole_sentence("During heavy traffic, the agent car is forced to edge forward slowly.")
    said = "I assess whether a U-turn can be done in one move; if so, I slow down, if not, I don't."
    out = render(said, "en", "u_turn", map_action(said, None, DemosSection(), "u_turn").action)
    assert out.reasoning.endswith("if so, the agent car slows down; if not, it doesn't.")


def test_what_the_fifth_reading_found_is_not_rendered_again():
    assert not whole_sentence("The agent car should keep your foot on the brake, and gently press the gas.")
    assert whole_sentence('The agent car waves: "You go first."')
    out = render("If the inner lane is clear, I proceed there.", "en", "u_turn", "normal_behavior")
    assert out.reasoning in ("", "If the inner lane is clear, the agent car proceeds there.")
    from mad_data.demos.frame import agent_frame

    assert agent_frame("If the inner lane is clear, I proceed there.") == (
        "If the inner lane is clear, the agent car proceeds there."
    )
