"""Issue 22, point 3: who acts, negation scope, one decisive act, habits stated conditionally,
"should … but" and Chinese read as words. Each sentence is written for the test (not from the data)."""

from __future__ import annotations

import pytest

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action, style_score
from mad_data.demos.segment import zh_words


@pytest.mark.parametrize(
    "en, zh, action",
    [
        # the acting subject: a road user's stop is not the driver's
        (None, "路边停下的车很多，我就正常开过去。", "normal_behavior"),
        ("The stopped cars on the shoulder do not bother me; I carry on normally.", None, "normal_behavior"),
        # negation scope
        ("I avoid overtaking here as changing lanes can cause a crash.", None, "normal_behavior"),
        ("On this bend I don't shift to the left, I slow down.", None, "speed_down"),
        ("I wouldn\u2019t accelerate there; I would go through slowly.", None, "speed_down"),
        (None, "这里我不往左变道，我减速。", "speed_down"),
        # one decisive act: side remarks do not outvote the main clause
        ("I braked, checked the mirror, braked again and moved to the left.", None, "lane_changing_left"),
        ("The lorry in front was braking and slowing down, so I moved into the left lane.", None, "lane_changing_left"),
        # conditionals and hedges that state the habit
        ("If the road is empty I may overtake from the right.", None, "lane_changing_right"),
        (None, "如果路上没车，我可能会加速。", "speed_up"),
        # should … but: the act after "but" is what the driver does
        ("I should stop and give way here, but I keep the brake partly engaged and roll on.", None, "speed_down"),
        (None, "按理说应该停车让行，但是我一般轻踩刹车减速。", "speed_down"),
        # Chinese read as words
        (None, "快到路口的时候我保持车速。", "maintain_speed"),
        (None, "车速近似停下，再慢慢起步。", "speed_down"),
        (None, "前面有车挡着，我向右借道。", "lane_changing_right"),
    ],
)
def test_the_decisive_action(en, zh, action):
    assert map_action(en, zh).action == action


@pytest.mark.parametrize(
    "en, action",
    [
        # the main clause of a sentence that only looks: the condition or time clause sets the scene
        ("Before making a turn, I always check the side mirrors.", "unmapped"),
        ("If I brake hard, I check the mirror out of habit.", "unmapped"),
        ("I watched to see if the cyclist showed any signs of yielding.", "unmapped"),
        # an infinitive of purpose is what the act is for, not a second act
        ("I slow down a little to let the scooter pass first.", "speed_down"),
        ("I steer right to complete the U-turn in one go.", "normal_behavior"),
        # a complement is the act itself, not its purpose
        ("I try to slow down before the bend.", "speed_down"),
        # "but today" states what the driver did against the hypothetical before it
        ("I would have overtaken it in my own car. But today I let the bus go first.", "stop"),
        ("On my own I'd pass it. But this time I didn't change lanes.", "normal_behavior"),
        # a habit adverb opening a hypothetical is not "drive normally"
        ("Normally, I would have overtaken him directly.", "unmapped"),
        # alternatives and branches: the first stated is the habit
        ("I either drive over them or slow down.", "normal_behavior"),
        ("If they stand still, I would go. If they keep walking, I would stop.", "normal_behavior"),
        # an irrealis condition is not what the driver does
        ("If I had passengers I would wait. Today I had to be quicker.", "speed_up"),
        # a question is not a habit
        ("How about overtaking? I slow down behind it.", "speed_down"),
        # lane direction: the lane borrowed names the side
        ("I borrow the lane on the right to get round the parked van.", "lane_changing_right"),
        ("Its brake lights came on, so I moved into the left lane.", "lane_changing_left"),
    ],
)
def test_the_english_clause_structure(en, action):
    assert map_action(en).action == action


def test_a_stated_habit_clears_the_confidence_floor():
    mapped = map_action("If the road is empty I may overtake from the right.")
    # a habit stated only under a condition is less certain than a plain act, but still chosen
    assert (mapped.action, mapped.confidence) == ("lane_changing_right", 0.6)
    assert mapped.confidence >= DemosSection().min_confidence
    before = "If the road is empty I may overtake from the right. Otherwise I stop and wait."
    assert map_action(before).action == "stop"  # a plain act beside it keeps the condition's discount


def test_chinese_is_segmented_into_words():
    assert [w for w, _, _ in zh_words("快到了我慢踩油门")][:2] == ["快到", "了"]
    assert "慢踩" in [w for w, _, _ in zh_words("快到了我慢踩油门")]
    # 快 of 快到 is not "fast", 慢 of 慢踩 not "slow": no style cue in either
    assert style_score(None, "快到了").cues == ()
    assert style_score(None, "我慢踩油门").cues == ()


@pytest.mark.parametrize(
    "en, zh, risky, cautious, cues",
    [
        # a negated risky cue is no evidence: "don't cut in" is not risky
        (None, "我不直接往里切，排队等着。", 0.0, 0.5, ("cautious: 等着",)),
        ("I don't cut in; I wait in the queue.", None, 0.0, 0.5, ("cautious: wait",)),
        # the cue itself, in either language, is quoted
        (None, "我会往里切，抢在它前面。", 1.6, 0.0, ("risky: 往里切", "risky: 抢")),
        (
            "I never tailgate and I keep a safe distance.",
            None,
            0.0,
            1.6,
            ("cautious: never tailgate", "cautious: keep a safe distance"),
        ),
    ],
)
def test_style_evidence_has_no_negated_cue(en, zh, risky, cautious, cues):
    score = style_score(en, zh)
    assert (score.risky, score.cautious, score.cues) == (risky, cautious, cues)


def test_negated_cues_are_kept_as_notes_but_weigh_nothing():
    mapped = map_action("I didn't shift to the left.")
    assert mapped.action == "unmapped"
    assert "lane_changing_left: shift to the left (negated)" in mapped.cues


@pytest.mark.parametrize(
    "en, zh, action, confidence",
    [
        # a plain act, one action: certain
        ("I slow down before the crossing.", None, "speed_down", 1.0),
        # the English and the Chinese original point to different actions
        ("I slow down before the crossing.", "我在路口前加速。", "speed_down", 0.35),
        # only a weak cue
        ("I go a bit faster there.", None, "speed_up", 0.4),
        # the act only under a condition
        ("If the light is green I accelerate.", None, "speed_up", 0.6),
    ],
)
def test_the_confidence_is_lower_for_ambiguous_mappings(en, zh, action, confidence):
    mapped = map_action(en, zh)
    assert (mapped.action, mapped.confidence) == (action, confidence)
    assert (mapped.confidence >= DemosSection().min_confidence) == (confidence >= 0.5)
