"""The record every interview reader produces: one decision process of one driver, where it
came from (file, sheet and cell or line, character span), and its translation where there is one."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class InterviewUnit(BaseModel):
    """One decision process as an interview states it, before it is structured."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    unit_id: str = Field(description="stable id: <source>#<sheet!cell or Lline>.<index>")
    driver_id: str
    group: Literal["ordinary", "professional"] | None = Field(default=None, description="driver type, where stated")
    condition: str | None = Field(
        description="driving condition key (mad_data.core.driving_conditions), None if unknown"
    )
    language: Literal["en", "zh"] = Field(description="language of `text`")
    text: str = Field(min_length=1, description="exactly source[span_start:span_end]")
    text_en: str | None = None
    text_zh: str | None = None
    alignment: str = Field(description="aligned | english_only | chinese_only | unaligned: <why> | whole_cell: <why>")
    source: str = Field(description="file, relative to the raw folder")
    sheet: str | None = None
    cell: str | None = Field(default=None, description="cell of `text` (spreadsheets)")
    line: int | None = Field(default=None, description="1-based line of span_start (text files)")
    span_start: int = Field(ge=0, description="character offset in the cell text or the file text")
    span_end: int = Field(ge=0)
    zh_cell: str | None = Field(default=None, description="cell of the aligned Chinese unit")
    zh_line: int | None = Field(default=None, description="line of the aligned Chinese unit")
    zh_span_start: int | None = None
    zh_span_end: int | None = None
    index: int = Field(ge=1, description="position of the unit in its cell or line")
    marker: str = Field(description="what opened the unit: start, //, number, heading, line, record")
    heading: str | None = Field(default=None, description="the 【heading】 the unit is under")
    question: str | None = Field(default=None, description="transcripts: the interviewer turn that prompted it")
    question_line: int | None = None
    speaker: str | None = Field(default=None, description="transcripts: the interviewee's speaker label")
