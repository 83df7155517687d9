"""A unit read from an interview → a Situation / Reasoning / Action memory unit, scored.

*Situation*: the driving condition and the circumstances the text states
(:mod:`mad_data.demos.situation`); *Reasoning*: the rest of the decision process, in the driver's
words, never repeating the Situation; *Action*: one of the
framework's atomic actions by the cue lexicon (:mod:`mad_data.demos.cues`), with a confidence,
or ``unmapped`` with the reason; and a style-cue score in [-1, 1], cautious cues against risky
ones.
"""

from __future__ import annotations

import re

from mad_data.core.driving_conditions import BY_KEY
from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action, style_score
from mad_data.demos.frame import agent_frame, agent_situation
from mad_data.demos.records import ScoredUnit
from mad_data.demos.render import render
from mad_data.demos.situation import situation_from_question, situation_problem, split_situation
from mad_data.interviews.model import InterviewUnit


def condition_label(condition: str | None, language: str = "en") -> str:
    if condition is None:
        return "While driving" if language == "en" else "行驶中"
    found = BY_KEY[condition]
    return found.label if language == "en" else found.names_zh[0]


def _flat(text: str, language: str) -> str:
    if language == "zh":
        text = re.sub(r"\s*\n\s*", "", text)
    return " ".join(text.split())


def situation_and_reasoning(
    text: str,
    condition: str | None,
    language: str,
    options: DemosSection | None = None,
    question: str | None = None,
) -> tuple[str, str, str]:
    """Situation (the condition label, then the circumstances), Reasoning (the rest of the text)
    and where the circumstances came from (:func:`mad_data.demos.situation.split_situation`);
    a unit whose text states none takes them from its question, if that describes the moment,
    else its Situation is the condition label alone and the source ``none``."""
    options = options or DemosSection()
    flat = _flat(text, language)
    label = condition_label(condition, language)
    colon = ": " if language == "en" else "："
    split = split_situation(flat, language, options)
    if split.source != "none":
        return f"{label}{colon}{split.situation}", split.reasoning, split.source
    names = BY_KEY[condition].names if condition in BY_KEY else ()
    asked = situation_from_question(question, names) if language == "en" else ""
    if asked:
        return f"{label}{colon}{asked}", split.reasoning, "question"
    return label + ("." if language == "en" else "。"), split.reasoning, "none"


def structure(unit: InterviewUnit, options: DemosSection | None = None, driver_label: str = "unlabelled") -> ScoredUnit:
    """Situation / Reasoning / Action, confidence and style-cue score of one unit."""
    options = options or DemosSection()
    english = unit.text_en
    chinese = unit.text_zh
    mapping = map_action(english, chinese, options, unit.condition)
    cues = style_score(english, chinese, options)
    language = options.language if (english if options.language == "en" else chinese) else unit.language
    text = (english if language == "en" else chinese) or unit.text
    situation, reasoning, source = situation_and_reasoning(text, unit.condition, language, options, unit.question)
    label = condition_label(unit.condition, language)
    problem = situation_problem(situation, reasoning, label, language)
    said: tuple[str | None, str | None] = (None, None)
    facts: tuple[dict, ...] = ()
    facts_problem = None
    if options.frame == "agent" and language == "en":
        said = (situation, reasoning)
        situation, reasoning = agent_situation(situation, label), agent_frame(reasoning)
    elif options.frame == "framework" and mapping.action != "unmapped":
        said = (situation, reasoning)
        rendered = render(text, language, unit.condition, mapping.action, options)
        situation, reasoning, facts_problem = rendered.situation, rendered.reasoning, rendered.problem
        facts = tuple(f.as_record() for f in rendered.facts)
        if facts_problem:  # nothing rendered to show: the row keeps the driver's words, the unit is out
            situation, reasoning = said[0], said[1]
        # the rendered Situation states its facts: the split's verdict no longer applies, a bare one is flagged
        problem = facts_problem or rendered.thin
    return ScoredUnit(
        unit=unit,
        driver_label=driver_label,
        situation=situation,
        reasoning=reasoning,
        situation_source=source,
        situation_problem=problem,
        situation_as_said=said[0],
        reasoning_as_said=said[1],
        facts=facts,
        facts_problem=facts_problem,
        action=mapping.action,
        action_confidence=mapping.confidence,
        unmapped_reason=mapping.reason,
        action_cues=mapping.cues,
        style_score=cues.score,
        risky_cues=cues.risky,
        cautious_cues=cues.cautious,
        style_cues=cues.cues,
    )
