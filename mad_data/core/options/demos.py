"""``[demos]``: how interview units become demonstrations and which are chosen."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from mad_data.core.bounded import BoundedModel
from mad_data.core.options import OptionsModel


class LlmSection(OptionsModel):
    """``[demos.llm]``: an OpenAI-compatible chat endpoint that may render a chosen demonstration's
    Situation and Reasoning in the agent's words and propose its Action. Off by default. Every answer
    is cached (``cache``) so a rebuild is offline and byte-identical; an answer whose Situation states
    a fact the unit does not, or that is not the JSON asked for, falls back to the rules with the reason
    (docs/demonstrations.md)."""

    enabled: bool = Field(default=False, description="ask the model; false: the rules alone")
    base_url: str | None = Field(
        default=None,
        description="the endpoint's base URL (``https://api.openai.com/v1``); ``/chat/completions`` is appended",
    )
    model: str | None = Field(default=None, description="the model name sent with every request")
    api_key_env: str | None = Field(
        default=None,
        description=(
            "the environment variable holding the API key (``OPENAI_API_KEY``), sent as a bearer token; "
            "none: no key (a local server). The key itself never goes into the config"
        ),
    )
    timeout_s: float = Field(default=60.0, gt=0, le=600, description="seconds to wait for an answer")
    max_tokens: int = Field(default=400, ge=16, le=16384, description="the longest answer asked for, in tokens")
    temperature: float = Field(default=0.0, ge=0, le=2, description="sampling temperature (0: the most repeatable)")
    cache: str = Field(
        default=".mad-data-cache/llm",
        description=(
            "folder of the cached answers, relative to the raw folder (one ``<sha256>.json`` per answer, "
            "keyed by model + prompt + unit); the first build with the model writes it, later builds read it"
        ),
    )

    @field_validator("base_url")
    @classmethod
    def _url(cls, value: str | None) -> str | None:
        if value is not None and not value.startswith(("http://", "https://")):
            raise ValueError(f"{value!r} is not an http:// or https:// URL")
        return value

    @model_validator(mode="after")
    def _complete(self) -> LlmSection:
        if self.enabled:
            missing = [name for name in ("base_url", "model") if not getattr(self, name)]
            if missing:
                raise ValueError(f"{' and '.join(missing)} required when enabled = true")
        return self


class DemosSection(OptionsModel, BoundedModel):
    """``[demos]``: how units become demonstrations and which are chosen."""

    #: ``[demos.llm]`` at its defaults (off) stays out of the stage digest: adding the backend
    #: reruns no earlier build's demonstrations stage
    limit_fields: ClassVar[tuple[str, ...]] = ("llm",)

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
        default=0.5,
        ge=0,
        le=1,
        description=(
            "a unit whose action confidence is below this stays a candidate, flagged, ranked after the units"
            " without a flag"
        ),
    )
    style_cue: Literal["toward", "not_against", "any"] = Field(
        default="not_against",
        description=(
            "which style-cue scores are of the style (the others are out): ``not_against``: all but those"
            " pointing to the other style (a neutral one is a candidate flagged ``no style cue``);"
            " ``toward``: only scores pointing to the style (> 0 for risky, < 0 for cautious); ``any``"
        ),
    )
    allow_fewer: bool = Field(
        default=False,
        description=(
            "when the labelled drivers' units hold fewer acceptable candidates than ``k_<style>``: false: the"
            " build stops naming the drivers and what is missing; true: it writes the shorter prompts, with"
            " the warning in each demonstration's ``provenance.shortfall``"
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
        default="framework",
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

    llm: LlmSection = Field(default=LlmSection(), description="the optional model backend, see ``[demos.llm]``")

    def k(self, style: str) -> int:
        return self.k_cautious if style == "cautious" else self.k_risky


def demos_options(config: Any) -> DemosSection:
    """``config.demos`` if the config has that section, else the defaults."""
    section = getattr(config, "demos", None)
    return section if isinstance(section, DemosSection) else DemosSection()
