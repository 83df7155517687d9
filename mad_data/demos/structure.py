"""A unit read from an interview → a Situation / Reasoning / Action memory unit, scored.

*Situation*: the driving condition and the circumstances the text names before the driver acts;
*Reasoning*: the rest of the decision process, in the driver's words; *Action*: one of the
framework's atomic actions by the cue lexicon (:mod:`mad_data.demos.cues`), with a confidence,
or ``unmapped`` with the reason; and a style-cue score in [-1, 1], cautious cues against risky
ones.
"""

from __future__ import annotations

import re

from mad_data.demos.cues import find_cues, map_action, style_score
from mad_data.demos.lexicon import ACTIONS, UNMAPPED, lexicon
from mad_data.demos.options import DemosSection
from mad_data.demos.records import ScoredUnit
from mad_data.interviews.conditions import BY_KEY
from mad_data.interviews.model import InterviewUnit

_SENTENCE = {"en": re.compile(r"(?<=[.!?;])\s+|\n+"), "zh": re.compile(r"(?<=[。！？；;!?])|\n+")}
_CIRCUMSTANCE = re.compile(
    r"^(?:when|if|upon|before|after|at|on|in|while|during|for|approaching|as|once|turning|"
    r"making|entering|changing|crossing|here|at that point)\b[^,:;]*[,:]",
    re.IGNORECASE,
)
_CIRCUMSTANCE_ZH = re.compile(r"^[^，。；：,:;]{1,30}(?:的时候|时|前|后|之前|之后|路口|：|:)[，,：:]?")


def _flat(text: str, language: str) -> str:
    if language == "zh":
        text = re.sub(r"\s*\n\s*", "", text)
    return " ".join(text.split())


def _sentences(text: str, language: str) -> list[str]:
    return [s.strip() for s in _SENTENCE[language].split(text) if s and s.strip()]


def condition_label(condition: str | None, language: str = "en") -> str:
    if condition is None:
        return "While driving" if language == "en" else "行驶中"
    found = BY_KEY[condition]
    return found.label if language == "en" else found.names_zh[0]


def situation_and_reasoning(
    text: str, condition: str | None, language: str, action: str, options: DemosSection | None = None
) -> tuple[str, str]:
    """Situation: the condition, then the circumstances named before the driver acts — the
    sentences before the first one with an action cue (at most ``situation_sentences``), or a
    leading "When …," clause; Reasoning: the rest of the text (all of it in the second case)."""
    options = options or DemosSection()
    flat = _flat(text, language)
    label = condition_label(condition, language)
    colon = ": " if language == "en" else "："
    sentences = _sentences(flat, language)
    lead: list[str] = []
    if action != UNMAPPED and options.situation_sentences and len(sentences) > 1:
        table = [(c, p) for c, p in lexicon().action_table if c.label in ACTIONS]
        for sentence in sentences[:-1]:
            if len(lead) >= options.situation_sentences:
                break
            hits = find_cues(sentence, language, table, options)
            if any(h.weight >= 0.5 for h in hits):
                break
            lead.append(sentence)
    if lead:
        rest = sentences[len(lead) :]
        joiner = " " if language == "en" else ""
        return f"{label}{colon}{joiner.join(lead)}", joiner.join(rest)
    pattern = _CIRCUMSTANCE if language == "en" else _CIRCUMSTANCE_ZH
    match = pattern.match(flat)
    if match and match.end() < len(flat):
        circumstance = flat[: match.end()].rstrip(",:，：").strip()
        return f"{label}{colon}{circumstance}", flat
    return label + ("." if language == "en" else "。"), flat


def structure(unit: InterviewUnit, options: DemosSection | None = None, driver_label: str = "unlabelled") -> ScoredUnit:
    """Situation / Reasoning / Action, confidence and style-cue score of one unit."""
    options = options or DemosSection()
    english = unit.text_en
    chinese = unit.text_zh
    mapping = map_action(english, chinese, options, unit.condition)
    cues = style_score(english, chinese, options)
    language = options.language if (english if options.language == "en" else chinese) else unit.language
    text = (english if language == "en" else chinese) or unit.text
    situation, reasoning = situation_and_reasoning(text, unit.condition, language, mapping.action, options)
    return ScoredUnit(
        unit=unit,
        driver_label=driver_label,
        situation=situation,
        reasoning=reasoning or situation,
        action=mapping.action,
        action_confidence=mapping.confidence,
        unmapped_reason=mapping.reason,
        action_cues=mapping.cues,
        style_score=cues.score,
        risky_cues=cues.risky,
        cautious_cues=cues.cautious,
        style_cues=cues.cues,
    )
