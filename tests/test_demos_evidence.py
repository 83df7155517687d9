"""A demonstration's style evidence: its own style's cues quoted from its text, none from a negated cue."""

from __future__ import annotations

from mad_data.demos.evidence import style_evidence
from mad_data.interviews.model import InterviewUnit


def _unit(text_en: str | None, text_zh: str | None = None) -> InterviewUnit:
    text = text_en or text_zh
    return InterviewUnit(
        unit_id="interviews/D98.txt#L4.1",
        driver_id="D98",
        condition="turning",
        language="en" if text_en else "zh",
        text=text,
        text_en=text_en,
        text_zh=text_zh,
        source="interviews/D98.txt",
        line=4,
        span_start=0,
        span_end=len(text),
        alignment="english_only" if text_en else "chinese_only",
        index=1,
        marker="start",
    )


def test_the_cue_is_quoted_as_written_with_its_span():
    text = "The lights changed and I Put My Foot Down to get across."
    (found,) = style_evidence(_unit(text), "risky")
    assert found == {"cue": "Put My Foot Down", "language": "en", "start": 25, "end": 41}
    assert text[found["start"] : found["end"]] == found["cue"]
    assert style_evidence(_unit(text), "cautious") == ()


def test_a_negated_cue_is_no_evidence_in_either_language():
    assert style_evidence(_unit(None, "我不直接往里切，等他过去。"), "risky") == ()
    assert style_evidence(_unit(None, "看准了就往里切。"), "risky") == (
        {"cue": "往里切", "language": "zh", "start": 4, "end": 7},
    )
