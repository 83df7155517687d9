"""Options for reading interviews: which speaker is the interviewer, how text is cut into
decision processes, how a bilingual pair is aligned, and the readers' size limits.

:class:`InterviewOptions` is a superset of the ``[interviews]`` section (same ``folder`` key and
default), so it can take that section's place in ``mad-data.toml``; every key has a default.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class _Options(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SegmentationOptions(_Options):
    """Which marks end one decision process and start the next. A unit keeps its character span
    in the text it came from; the marks themselves are left out of the span."""

    #: ``//`` between two units
    slashes: bool = True
    #: an item number at the start of a line: ``1.``, ``1)``, ``1）``, ``1、``, ``(1)``, or a ``-`` bullet
    numbered_items: bool = True
    #: a ``【heading】``: starts a new unit; a heading alone on its line names the units below it
    headings: bool = True
    #: each line is a unit of its own (unless it continues the previous line, see below)
    line_breaks: bool = True
    #: also split at item numbers inside a line (``1）先看左边 2）然后看右边``); off by default,
    #: because such numbers usually list the steps of one decision process
    inline_numbers: bool = False
    #: a line that ends in a comma (``，``, ``,``, ``、``) or a next line that starts in lower case
    #: continues the unit: the translation and the spreadsheet both wrap sentences
    join_continuations: bool = True
    #: a cell or answer wrapped in one pair of double quotes (a spreadsheet export artefact) is
    #: read without them
    strip_wrapping_quotes: bool = True


class InterviewOptions(_Options):
    """How the interview folder is read (``[interviews]``)."""

    #: post-driving interviews: transcripts (``.txt``), the dataset's spreadsheet (``.xlsx``),
    #: units already in a table (``.jsonl``); other files are skipped with a warning
    folder: str = "interviews"
    #: ``auto``: in a transcript the interviewer is the speaker who asks (the larger share of
    #: turns with a question mark), decided per block of turns; or a speaker name such as
    #: ``"Speaker 1"`` for every transcript
    interviewer: str = "auto"
    #: ``block``: real transcripts are stitched from separately transcribed chunks whose speaker
    #: numbers can swap; each run of turns written with one marker style is decided on its own
    #: (too little evidence in a block falls back to the file); ``file``: one decision per file
    interviewer_scope: Literal["block", "file"] = "block"
    #: the driver id is the first match of this pattern in a transcript's or JSONL file's stem
    driver_id_pattern: str = r"[A-Za-z]\d+"
    #: a bilingual cell pair whose two sides cut into different numbers of units:
    #: ``keep_units`` keeps each side's units, unpaired and marked so; ``whole_cell`` keeps the
    #: pair as one unit
    unaligned: Literal["keep_units", "whole_cell"] = "keep_units"
    #: readers refuse larger files (bytes; for an xlsx, also the uncompressed size of its parts)
    max_file_bytes: int = Field(default=50_000_000, gt=0)
    #: and spreadsheets with more cells than this
    max_cells: int = Field(default=200_000, gt=0)
    segmentation: SegmentationOptions = SegmentationOptions()


def interview_options(config) -> InterviewOptions:
    """The interview options of a loaded config: ``config.interviews`` if it is already an
    :class:`InterviewOptions`, else one with that section's ``folder`` and defaults."""
    section = getattr(config, "interviews", None)
    if isinstance(section, InterviewOptions):
        return section
    if section is None:
        return InterviewOptions()
    data = section.model_dump() if hasattr(section, "model_dump") else dict(section)
    return InterviewOptions.model_validate(data)
