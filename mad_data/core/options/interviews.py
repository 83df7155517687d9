"""Options for reading interviews: which speaker is the interviewer, how text is cut into
decision processes, how a bilingual pair is aligned, and the readers' size limits.

:class:`InterviewOptions` is a superset of the ``[interviews]`` section (same ``folder`` key and
default), so it can take that section's place in ``mad-data.toml``; every key has a default.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, Strict, field_validator

from mad_data.core.bounded import BoundedModel
from mad_data.core.options import OptionsModel

try:  # Python 3.11+
    import re._parser as _sre_parse
except ImportError:  # pragma: no cover - 3.10
    import sre_parse as _sre_parse  # type: ignore[no-redef,unused-ignore]

#: a file name stem longer than this is cut before the driver id pattern is searched in it
MAX_STEM_CHARS = 255


def _nested_repeat(items: Any, inside: bool = False) -> str | None:
    """The first repeat (``+``, ``*``, ``{m,n}``) or alternation inside a repeated group, which can
    backtrack exponentially (``(a+)+b``, ``(a*)*``, ``(a|a)*``); None if there is none."""
    for op, arg in items:
        name = str(op)
        if name in ("MAX_REPEAT", "MIN_REPEAT", "POSSESSIVE_REPEAT"):
            low, high, body = arg
            if inside and high != low:
                return "a repeat inside a repeated group"
            found = _nested_repeat(body, inside or high > 1)
            if found:
                return found
        elif name == "BRANCH":
            if inside:
                return "an alternation inside a repeated group"
            for branch in arg[1]:
                found = _nested_repeat(branch, inside)
                if found:
                    return found
        elif name == "SUBPATTERN":
            found = _nested_repeat(arg[-1], inside)
            if found:
                return found
        elif name in ("ASSERT", "ASSERT_NOT"):
            found = _nested_repeat(arg[1], inside)
            if found:
                return found
    return None


def check_pattern(pattern: str) -> str:
    """``pattern`` if it compiles and cannot backtrack exponentially, else a ValueError saying why."""
    try:
        re.compile(pattern)
    except re.error as exc:
        raise ValueError(f"not a valid regular expression: {exc}") from None
    nested = _nested_repeat(_sre_parse.parse(pattern))
    if nested:
        raise ValueError(
            f"{pattern!r} has {nested} (such as (a+)+ or (a|b)*), which can take exponential time; "
            "write it without nesting, e.g. [A-Za-z]\\d+"
        )
    return pattern


class _Options(OptionsModel):
    pass


class SegmentationOptions(_Options):
    """Which marks end one decision process and start the next. A unit keeps its character span
    in the text it came from; the marks themselves are left out of the span."""

    slashes: bool = Field(default=True, description="``//`` between two units")
    numbered_items: bool = Field(
        default=True,
        description=(
            "an item number at the start of a line: ``1.``, ``1)``, ``1）``, ``1、``, ``(1)``, or a ``-`` bullet"
        ),
    )
    headings: bool = Field(
        default=True,
        description="a ``【heading】``: starts a new unit; a heading alone on its line names the units below it",
    )
    line_breaks: bool = Field(
        default=True, description="each line is a unit of its own (unless it continues the previous line, see below)"
    )
    inline_numbers: bool = Field(
        default=False,
        description=(
            "also split at item numbers inside a line (``1）先看左边 2）然后看右边``); off by default, because such "
            "numbers usually list the steps of one decision process"
        ),
    )
    join_continuations: bool = Field(
        default=True,
        description=(
            "a line that ends in a comma (``，``, ``,``, ``、``) or a next line that starts in lower case "
            "continues the unit: the translation and the spreadsheet both wrap sentences"
        ),
    )
    strip_wrapping_quotes: bool = Field(
        default=True,
        description=(
            "a cell or answer wrapped in one pair of double quotes (a spreadsheet export artefact) is read without them"
        ),
    )


class InterviewOptions(_Options, BoundedModel):
    """How the interview folder is read (``[interviews]``)."""

    #: limits added after the first release: a limit only refuses an input, it never changes what
    #: is read, so at its default it is left out of the dump (and of the stage digests)
    limit_fields: ClassVar[tuple[str, ...]] = ("max_cell_chars", "max_units")

    folder: str = Field(
        default="interviews",
        description=(
            "post-driving interviews: transcripts (``.txt``), the dataset's spreadsheet (``.xlsx``), units "
            "already in a table (``.jsonl``); other files are skipped with a warning"
        ),
    )
    interviewer: str = Field(
        default="auto",
        description=(
            "``auto``: in a transcript the interviewer is the speaker who asks (the larger share of turns "
            'with a question mark), decided per block of turns; or a speaker name such as ``"Speaker 1"`` '
            "for every transcript"
        ),
    )
    interviewer_scope: Literal["block", "file"] = Field(
        default="block",
        description=(
            "``block``: real transcripts are stitched from separately transcribed chunks whose speaker "
            "numbers can swap; each run of turns written with one marker style is decided on its own (too "
            "little evidence in a block falls back to the file); ``file``: one decision per file"
        ),
    )
    driver_id_pattern: str = Field(
        default=r"[A-Za-z]\d+",
        description="the driver id is the first match of this pattern in a transcript's or JSONL file's stem",
    )
    unaligned: Literal["keep_units", "whole_cell"] = Field(
        default="keep_units",
        description=(
            "a bilingual cell pair whose two sides cut into different numbers of units: ``keep_units`` keeps"
            " each side's units, unpaired and marked so; ``whole_cell`` keeps the pair as one unit"
        ),
    )
    max_file_bytes: int = Field(
        default=50_000_000,
        gt=0,
        description="readers refuse larger files (bytes; for an xlsx, also the uncompressed size of its parts)",
    )
    max_cells: int = Field(
        default=200_000,
        gt=0,
        description="and spreadsheet sheets with more cells than this (an empty row counts as one cell)",
    )
    max_cell_chars: int = Field(
        default=32_767,
        gt=0,
        description="and spreadsheet cells longer than this (characters; Excel's own limit is 32,767)",
    )
    max_units: int = Field(
        default=100_000,
        gt=0,
        description=(
            "and a file or folder that cuts into more decision processes than this (each one costs a few "
            "kilobytes in memory, more in the later stages)"
        ),
    )
    segmentation: SegmentationOptions = Field(
        default=SegmentationOptions(), description="which marks cut a text into decision processes"
    )
    condition_phrases: dict[str, Annotated[tuple[str, ...], Strict(False)]] = Field(
        default_factory=dict,
        description=(
            "phrases that name a driving condition, added to the built-in table (docs/demonstrations.md), by "
            'condition key: ``{entering_main_road = ["merged onto the highway"], u_turn = ["调个头"]}``; English '
            "phrases match case-insensitively on word boundaries, Chinese ones anywhere"
        ),
    )

    @field_validator("condition_phrases")
    @classmethod
    def _known_conditions(cls, value: dict[str, tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
        from mad_data.core.driving_conditions import KEYS

        for key, phrases in value.items():
            if key not in KEYS:
                raise ValueError(f"unknown driving condition {key!r}; expected one of {list(KEYS)}")
            for phrase in phrases:
                if not phrase.strip() or len(phrase) > 100:
                    raise ValueError(f"{key}: a phrase must be 1-100 characters, got {phrase!r}")
        return value

    @field_validator("driver_id_pattern")
    @classmethod
    def _safe_pattern(cls, value: str) -> str:
        return check_pattern(value)


def interview_options(config: Any) -> InterviewOptions:
    """The interview options of a loaded config: ``config.interviews`` if it is already an
    :class:`InterviewOptions`, else one with that section's ``folder`` and defaults."""
    section = getattr(config, "interviews", None)
    if isinstance(section, InterviewOptions):
        return section
    if section is None:
        return InterviewOptions()
    data = section.model_dump() if hasattr(section, "model_dump") else dict(section)
    return InterviewOptions.model_validate(data)
