"""The records of the demonstrations stage: a scored unit (a row of ``units.parquet``), a
demonstration (a line of ``<style>.jsonl``) and its provenance, and a curation file's line."""

from __future__ import annotations

import json
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from mad_data.core.records import Action, MemoryUnit, Provenance
from mad_data.interviews.model import InterviewUnit


class ScoredUnit(BaseModel):
    """One row of ``processed/demonstrations/units.parquet``: a unit read from an interview,
    structured and scored."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    unit: InterviewUnit
    driver_label: Literal["cautious", "risky", "unlabelled"] = "unlabelled"
    situation: str
    reasoning: str
    situation_source: Literal["heading", "clause", "sentences", "question", "none", "curation"] = Field(
        default="sentences", description="where the Situation's circumstances came from"
    )
    situation_problem: str | None = Field(
        default=None, description="why the Situation states no situation (such a unit is not chosen)"
    )
    situation_as_said: str | None = Field(default=None, description="demos.frame = agent: the driver's own Situation")
    reasoning_as_said: str | None = Field(default=None, description="demos.frame = agent: the driver's own Reasoning")
    facts: tuple[dict, ...] = Field(
        default=(),
        description="demos.frame = framework: the facts the Situation states, each with its quote and span in the text",
    )
    facts_problem: str | None = Field(
        default=None,
        description="demos.frame = framework: why the unit's facts or motive cannot be stated (such a unit is out)",
    )
    action: str = Field(description="an atomic action or 'unmapped'")
    action_confidence: float
    unmapped_reason: str | None = None
    action_cues: tuple[str, ...] = ()
    style_score: float
    risky_cues: float
    cautious_cues: float
    style_cues: tuple[str, ...] = ()
    curation: str | None = None  # what the curation file did to it


class PromptUnit(MemoryUnit):
    """A memory unit that renders itself as the framework's prompt files write one."""

    def to_prompt_json(self) -> str:
        """``{"Situation": "...", "Reasoning": "...", "Action": "..."}`` — the key order, separators and
        raw UTF-8 of the framework's prompt files (``json.dumps`` defaults otherwise)."""
        return prompt_json(self)


def prompt_json(unit: MemoryUnit) -> str:
    return json.dumps(
        {"Situation": unit.situation, "Reasoning": unit.reasoning, "Action": unit.action.value}, ensure_ascii=False
    )


class LlmProvenance(BaseModel):
    """``[demos.llm]``: which model was asked, with which prompt, and whether its answer was used."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: str
    prompt_sha256: str = Field(description="sha256 of the instructions sent (mad_data/demos/llm.py)")
    answer: str = Field(description="the cache key of the answer: sha256 of model + prompt + unit")
    fallback: str | None = Field(default=None, description="why the answer was not used (the rules' rendering is)")
    rules_action: str | None = Field(default=None, description="the rules' Action, where the model proposed another")


class DemoProvenance(Provenance):
    """Where a demonstration came from: file, sheet and cell or line, character span, driver,
    condition, and what curation did."""

    unit_id: str
    span_start: int = Field(ge=0, description="character offset of the unit's first character")
    span_end: int = Field(ge=0)
    driver_id: str
    condition: str | None
    zh_cell: str | None = None
    zh_line: int | None = None
    zh_span_start: int | None = None
    zh_span_end: int | None = None
    curation: str | None = Field(default=None, description="pinned / rewritten by the curation file, with its line")
    llm: LlmProvenance | None = Field(default=None, description="demos.llm: the model that rendered it, or why not")
    style_evidence: tuple[dict, ...] = Field(
        default=(),
        description=(
            "the cues of the demonstration's style its text states (a negated cue is none), each "
            "{cue, language, start, end}; empty: chosen on the driver's label alone"
        ),
    )
    shortfall: str | None = Field(
        default=None,
        description="demos.allow_fewer: this style got fewer than demos.k_<style>; which drivers, and what was missing",
    )


class Demonstration(PromptUnit):
    """One line of ``processed/demonstrations/<style>.jsonl``."""

    style: Literal["cautious", "risky"]
    rank: int = Field(ge=1, description="order in the prompt")
    driver_id: str
    condition: str | None
    condition_label: str
    action_confidence: float
    style_score: float
    chosen_by: Literal["automatic", "pinned"]
    selection: str = Field(description="the [demos] choice that produced it")
    text: str = Field(description="the decision process as the interview states it")
    text_zh: str | None = None
    situation_as_said: str | None = Field(
        default=None, description="demos.frame = agent: the Situation in the driver's words, before the rewrite"
    )
    reasoning_as_said: str | None = Field(
        default=None, description="demos.frame = agent: the Reasoning in the driver's words, before the rewrite"
    )
    facts: tuple[dict, ...] = Field(
        default=(), description="demos.frame = framework: the facts the Situation states, with their source spans"
    )
    provenance: DemoProvenance

    def to_jsonl(self) -> str:
        return json.dumps(self.model_dump(mode="json", by_alias=True), ensure_ascii=False)


class CurationEntry(BaseModel):
    """One line of a curation file."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    unit: str = Field(description="unit_id as in units.parquet")
    op: Literal["pin", "drop", "rewrite"]
    style: Literal["cautious", "risky"] | None = Field(default=None, description="pin: the style it demonstrates")
    situation: str | None = Field(default=None, alias="Situation", min_length=1)
    reasoning: str | None = Field(default=None, alias="Reasoning", min_length=1)
    action: Action | None = Field(default=None, alias="Action")
    note: str | None = None
