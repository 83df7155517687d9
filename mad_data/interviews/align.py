"""Pairing a Chinese passage with its English translation, unit by unit.

Both sides are cut with the same rules. When they give the same number of units, the i-th
English unit is the translation of the i-th Chinese unit (``aligned``). When they do not — the
translator merged two units, dropped a ``//``, or turned headings into plain lines — nothing is
guessed: the pair is reported ``unaligned`` with both counts, and
``InterviewOptions.unaligned`` says whether each side keeps its own units or the pair stays one
``whole_cell`` unit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from mad_data.core.options.interviews import InterviewOptions
from mad_data.interviews.segment import LineIndex, Segment, content_bounds, segment


@dataclass(frozen=True)
class Side:
    """One language's passage: the source text it lies in and the passage's bounds there."""

    text: str
    start: int = 0
    end: int | None = None
    first_line: int = 1
    lines: LineIndex | None = None  # of ``text``: lines found by bisecting, not by counting


@dataclass(frozen=True)
class Pair:
    en: Segment | None
    zh: Segment | None
    alignment: str


def _whole(side: Side, options: InterviewOptions) -> Segment | None:
    end = len(side.text) if side.end is None else side.end
    s, e = content_bounds(side.text, side.start, end, options.segmentation.strip_wrapping_quotes)
    if s >= e:
        return None
    line = side.first_line + (side.lines.line(s) - 1 if side.lines else side.text.count("\n", 0, s))
    return Segment(side.text[s:e], s, e, line, 1, "start")


def _cut(side: Side | None, options: InterviewOptions) -> list[Segment]:
    if side is None:
        return []
    return segment(
        side.text, options.segmentation, start=side.start, end=side.end, first_line=side.first_line, lines=side.lines
    )


def _heading_like(unit: Segment) -> bool:
    text = unit.text.strip()
    return unit.marker in ("start", "line") and len(text.split()) <= 8 and text[-1:] not in ".。;；:：!！?？,，)）\"'"


def _english_headings(zh_units: list[Segment], en_units: list[Segment]) -> list[Segment] | None:
    """The English units with heading-like lines made headings, if that matches the Chinese
    headings one for one (translations drop the 【】 brackets)."""
    zh_headings = len({u.heading for u in zh_units if u.heading})
    marks = [_heading_like(u) for u in en_units]
    if not zh_headings or sum(marks) != zh_headings or len(en_units) - zh_headings != len(zh_units):
        return None
    out: list[Segment] = []
    heading = None
    for unit, is_heading in zip(en_units, marks, strict=True):
        if is_heading:
            heading = unit.text.strip()
        else:
            out.append(replace(unit, heading=heading, index=len(out) + 1))
    return out


def pair(zh: Side | None, en: Side | None, options: InterviewOptions) -> list[Pair]:
    """The units of a passage and its translation, paired where the structure allows.

    Tried in order: the configured rules; the same with ``join_continuations`` flipped (the two
    sides wrap lines differently); English lines that look like headings taken as the Chinese
    side's 【headings】. The first that gives both sides the same number of units pairs them."""
    zh_units, en_units = _cut(zh, options), _cut(en, options)
    if zh is not None and en is not None and zh_units and en_units:  # units: both sides given
        if len(zh_units) == len(en_units):
            return [Pair(e, z, "aligned") for e, z in zip(en_units, zh_units, strict=True)]
        flipped = options.model_copy(
            update={
                "segmentation": options.segmentation.model_copy(
                    update={"join_continuations": not options.segmentation.join_continuations}
                )
            }
        )
        zh_other, en_other = _cut(zh, flipped), _cut(en, flipped)
        if len(zh_other) == len(en_other):
            how = "without" if options.segmentation.join_continuations else "with"
            return [
                Pair(e, z, f"aligned ({how} joining continued lines)") for e, z in zip(en_other, zh_other, strict=True)
            ]
        headed = _english_headings(zh_units, en_units)
        if headed is not None:
            return [
                Pair(e, z, "aligned (English heading lines read as headings)")
                for e, z in zip(headed, zh_units, strict=True)
            ]
        why = f"{len(zh_units)} Chinese unit(s), {len(en_units)} English unit(s)"
        if options.unaligned == "whole_cell":
            return [Pair(_whole(en, options), _whole(zh, options), f"whole_cell: {why}")]
        return [Pair(e, None, f"unaligned: {why}") for e in en_units] + [
            Pair(None, z, f"unaligned: {why}") for z in zh_units
        ]
    if en_units:
        return [Pair(e, None, "english_only") for e in en_units]
    return [Pair(None, z, "chinese_only") for z in zh_units]
