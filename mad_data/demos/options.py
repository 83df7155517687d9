"""``[demos]``: how interview units become demonstrations and which are chosen."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mad_data.core.options import OptionsModel


class DemosSection(OptionsModel):
    """``[demos]``: how units become demonstrations and which are chosen."""

    k_cautious: int = Field(
        default=4,
        ge=0,
        le=100,
        description="demonstrations per style (the framework's prompt files hold four; its short-term memory four)",
    )
    k_risky: int = Field(
        default=4, ge=0, le=100, description="demonstrations of the risky style (``k_cautious``: of the cautious)"
    )
    per_condition: Literal["round_robin", "best"] = Field(
        default="round_robin",
        description=(
            "``round_robin``: walk the conditions in interview order, taking the best remaining unit of each"
            " in turn, so the demonstrations cover different situations; ``best``: the k best units whatever"
            " their condition"
        ),
    )
    conditions: tuple[str, ...] = Field(
        default=(), strict=False, description="conditions to choose from (keys such as ``u_turn``); empty: all seven"
    )
    max_per_condition: int | None = Field(
        default=None, ge=1, description="at most this many demonstrations per condition and style; none: no limit"
    )
    max_per_driver: int | None = Field(
        default=None, ge=1, description="at most this many demonstrations per driver and style; none: no limit"
    )
    min_confidence: float = Field(
        default=0.5, ge=0, le=1, description="units whose action confidence is below this are not chosen automatically"
    )
    style_cue: Literal["toward", "not_against", "any"] = Field(
        default="toward",
        description=(
            "which style-cue scores may be chosen automatically: ``toward``: only units whose score points "
            "to the style (> 0 for risky, < 0 for cautious: a risky driver's careful or neutral moment is "
            "not a risky demonstration); ``not_against``: also neutral ones (score 0); ``any``"
        ),
    )
    sheets: tuple[str, ...] = Field(
        default=("Bilingual ver.",),
        strict=False,
        description=(
            "spreadsheet sheets demonstrations are chosen from (all sheets are read and kept in "
            "units.parquet); the bilingual sheet is the one with English text"
        ),
    )
    language: Literal["en", "zh"] = Field(
        default="en",
        description=(
            "language of the demonstrations' Situation and Reasoning: ``en`` (units without English are not "
            "chosen) or ``zh``"
        ),
    )
    curation: str | None = Field(
        default=None,
        description=(
            "the curation file (JSONL, relative to the raw folder), see docs/demonstrations.md; none: no curation"
        ),
    )
    driver_template: str | None = Field(
        default=None,
        description=(
            "a driver prompt / coach prompt template of your own (relative to the raw folder); none: the built-in ones"
        ),
    )
    coach_template: str | None = Field(
        default=None,
        description="a coach prompt template of your own (relative to the raw folder); none: the built-in one",
    )
    min_action_score: float = Field(
        default=0.5,
        ge=0,
        description="a unit whose best action score is below this is ``unmapped`` (see docs/demonstrations.md)",
    )
    conditional_weight: float = Field(
        default=0.5, ge=0, le=1, description="a cue's weight is multiplied by this in an ``if`` / ``如果`` clause"
    )
    motive_weight: float = Field(
        default=0.3,
        ge=0,
        le=1,
        description="and by this in a motive or counterfactual that was not acted on (``didn't want to brake``)",
    )
    other_subject_weight: float = Field(
        default=0.2,
        ge=0,
        le=1,
        description="and by this when another road user is the subject (``the car ahead kept braking``) or the "
        "clause is about the steering wheel",
    )
    hedge_weight: float = Field(
        default=0.6, ge=0, le=1, description="and by this in a hedged clause (``might``, ``可能``)"
    )
    sequel_weight: float = Field(
        default=0.5,
        ge=0,
        le=1,
        description=(
            "and by this in a clause about what follows the manoeuvre (``then accelerating after entering the "
            "main road``, ``出弯后给油``), which gets no conclusion boost; 1: off"
        ),
    )
    conclusion_weight: float = Field(
        default=1.5,
        ge=1,
        description='a cue after "so", "then", "所以", "然后" states the decision: its weight is multiplied by this',
    )
    condition_prior: float = Field(
        default=0.5,
        ge=0,
        description=(
            "added to the action a condition usually asks for (driving straight at a steady speed → "
            "maintain_speed, accelerating on a straight road → speed_up, changing lanes to overtake → "
            "lane_changing_left), when the text has any action cue at all"
        ),
    )
    frame: Literal["framework", "driver", "agent"] = Field(
        default="driver",
        description=(
            "``framework``: the Situation rendered by rule in the framework's state vocabulary from facts read "
            "from the unit, each with its source span, within 30 words, and the Reasoning as whole sentences of "
            "the driver's motive put for the agent, within 40 (docs/demonstrations.md); ``driver``: both in the "
            "driver's words (first person); ``agent``: English ones rewritten by rule into the framework's "
            'third-person frame ("the agent car slowed down"); with ``framework`` and ``agent`` the driver\'s '
            "words are kept as ``situation_as_said`` / ``reasoning_as_said``"
        ),
    )
    situation_sentences: int = Field(
        default=1, ge=0, le=5, description="at most this many sentences of circumstances open the Situation"
    )

    def k(self, style: str) -> int:
        return self.k_cautious if style == "cautious" else self.k_risky


def demos_options(config) -> DemosSection:
    """``config.demos`` if the config has that section, else the defaults."""
    section = getattr(config, "demos", None)
    return section if isinstance(section, DemosSection) else DemosSection()
