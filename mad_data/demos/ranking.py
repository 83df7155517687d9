"""Ranking the candidates of a style: a unit of a labelled driver is *out* only when it cannot be a
demonstration of that style at all — unmapped, of the wrong style, or with no fact its Situation
could state; every other unit is a candidate, ranked by its quality (action confidence, style
evidence, how much of the scene its Situation states, length), with what makes it weaker kept as
flags. What used to be hard filters (the confidence floor, a neutral style score, the
stated-situation rule) only order the candidates now: a study whose labelled drivers said enough
fills its prompts, the best first, and a researcher sees every flag in the review file."""

from __future__ import annotations

import re
from dataclasses import dataclass

from mad_data.core.options.demos import DemosSection
from mad_data.demos.lexicon import UNMAPPED
from mad_data.demos.records import ScoredUnit

#: the framework's prompts ask for Situations of at most 30 words and Reasonings of about 40
MAX_SITUATION_WORDS = 30
MAX_REASONING_WORDS = 40
#: a Reasoning shorter than this says too little of the motive to teach it
MIN_REASONING_WORDS = 8
#: a Situation stating this many words of scene beyond its condition counts as full
FULL_SCENE_WORDS = 12
#: demos.frame = "framework": a Situation stating this many facts beyond the manoeuvre counts as full
FULL_SCENE_FACTS = 2
NO_STYLE_CUE = "no style cue"
SITUATION_FLAG = "situation: "
#: weights of the quality score (sum 1): the action must be right first, then the style must show
WEIGHTS = {"confidence": 0.35, "style": 0.25, "scene": 0.25, "length": 0.15}


@dataclass(frozen=True)
class Ranked:
    """One unit judged as a candidate of ``style``: ``out`` says why it cannot be one (then the
    rest is not used), else ``quality`` in [0, 1] and the ``flags`` that weaken it."""

    scored: ScoredUnit
    style: str
    out: str | None
    quality: float = 0.0
    flags: tuple[str, ...] = ()

    @property
    def tier(self) -> tuple[bool, bool, int]:
        """A unit without style evidence after every unit with some (a demonstration of a style
        should show it), then one whose Situation states no scene after those that state one,
        then fewer flags first."""
        unstated = any(flag.startswith(SITUATION_FLAG) for flag in self.flags)
        return (NO_STYLE_CUE in self.flags, unstated, len(self.flags))

    @property
    def key(self) -> tuple:
        """Sort key, best first: the tier, then quality, then unit id (no ties)."""
        return (*self.tier, -self.quality, self.scored.unit.unit_id)


def _words(text: str) -> int:
    """Words of English, characters of Chinese (a Chinese character reads as about one word)."""
    return len(re.findall(r"[A-Za-z0-9][\w'/-]*", text)) + len(re.findall(r"[\u4e00-\u9fff]", text))


def toward(scored: ScoredUnit, style: str) -> float:
    """The style-cue score turned towards ``style``: > 0 the unit sounds of that style."""
    return scored.style_score if style == "risky" else -scored.style_score


def out_of_scope(scored: ScoredUnit, options: DemosSection) -> str | None:
    """Why a unit is not looked at for demonstrations at all (the study's own choice of sheets,
    conditions and language), or None."""
    unit = scored.unit
    if unit.sheet is not None and unit.sheet not in options.sheets:
        return f"sheet {unit.sheet!r} is not in demos.sheets"
    if options.conditions and unit.condition is not None and unit.condition not in options.conditions:
        return "condition not in demos.conditions"
    if (unit.text_en if options.language == "en" else unit.text_zh) is None:
        return f"no {options.language} text"
    return None


def _wrong_style(scored: ScoredUnit, style: str, options: DemosSection) -> str | None:
    score = toward(scored, style)
    if (options.style_cue == "toward" and score <= 0) or (options.style_cue == "not_against" and score < 0):
        return (
            f"wrong style: style-cue score {scored.style_score:+.3f} does not point to {style}"
            f" (demos.style_cue = {options.style_cue})"
        )
    return None


def _scene(scored: ScoredUnit) -> float:
    """How much of the scene the Situation states, in [0, 1]: under ``demos.frame = "framework"`` the
    facts beyond the manoeuvre (two make a full scene), else the words after the condition label."""
    if scored.situation_problem:
        return 0.0
    if scored.facts:
        return min(1.0, (len(scored.facts) - 1) / FULL_SCENE_FACTS)
    return min(1.0, _scene_words(scored) / FULL_SCENE_WORDS)


def _scene_words(scored: ScoredUnit) -> int:
    """Words of the Situation beyond its condition label (``Turning at a junction: ...``)."""
    situation = scored.situation
    for separator in (": ", "："):
        if separator in situation:
            return _words(situation.split(separator, 1)[1])
    return 0


def _length_fit(words: int) -> float:
    if words < MIN_REASONING_WORDS:
        return words / MIN_REASONING_WORDS
    if words <= MAX_REASONING_WORDS:
        return 1.0
    return max(0.0, 1 - (words - MAX_REASONING_WORDS) / MAX_REASONING_WORDS)


def assess(scored: ScoredUnit, style: str, options: DemosSection) -> Ranked:
    """``scored`` as a candidate of ``style`` (see the module docstring)."""
    if scored.action == UNMAPPED:
        return Ranked(scored, style, f"unmapped: {scored.unmapped_reason}")
    if scored.unit.condition is None or not scored.situation.strip():
        return Ranked(scored, style, "facts cannot be stated: no driving condition")
    if scored.facts_problem:  # demos.frame = framework: nothing true to render, never the driver's words instead
        return Ranked(scored, style, scored.facts_problem)
    wrong = _wrong_style(scored, style, options)
    if wrong:
        return Ranked(scored, style, wrong)
    flags = []
    if scored.action_confidence < options.min_confidence:
        flags.append(f"confidence {scored.action_confidence:.2f} < demos.min_confidence {options.min_confidence}")
    evidence = toward(scored, style)
    if evidence <= 0:
        flags.append(NO_STYLE_CUE)
    if scored.situation_problem:
        flags.append(f"{SITUATION_FLAG}{scored.situation_problem}")
    situation_words, reasoning_words = _words(scored.situation), _words(scored.reasoning)
    if situation_words > MAX_SITUATION_WORDS:
        flags.append(f"Situation {situation_words} words > {MAX_SITUATION_WORDS}")
    if reasoning_words > MAX_REASONING_WORDS:
        flags.append(f"Reasoning {reasoning_words} words > {MAX_REASONING_WORDS}")
    elif reasoning_words < MIN_REASONING_WORDS:
        flags.append(f"Reasoning {reasoning_words} words < {MIN_REASONING_WORDS}")
    parts = {
        "confidence": scored.action_confidence,
        "style": min(1.0, max(0.0, evidence)),
        "scene": _scene(scored),
        "length": _length_fit(reasoning_words),
    }
    quality = round(sum(WEIGHTS[name] * value for name, value in parts.items()), 4)
    return Ranked(scored, style, None, quality, tuple(flags))
