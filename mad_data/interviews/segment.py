"""Cutting a passage of interview text into decision processes, each with its character span.

A passage is one spreadsheet cell or one interviewee turn. Units are delimited by ``//``,
item numbers at the start of a line (``1.``, ``1)``, ``1）``, ``1、``, ``(1)``, ``-``),
``【…】`` headings and line breaks (see :class:`~mad_data.core.options.interviews.SegmentationOptions`).
A unit's text is exactly ``source[start:end]``: markers and surrounding white space are outside
the span, nothing inside it is changed.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from dataclasses import dataclass

from mad_data.core.options.interviews import SegmentationOptions

_NUMBER = re.compile(r"(?:[(（]\s*\d{1,2}\s*[)）]|\d{1,2}\s*(?:[.．](?!\d)|、|[)）])|[-•·●▪](?=\s|\S))[ \t\u3000]*")
_INLINE_NUMBER = re.compile(r"(?<=[\s，,；;。.、])\s*(?:\d{1,2}\s*[)）]|[(（]\s*\d{1,2}\s*[)）])[ \t\u3000]*")
_CONTINUES = ("，", ",", "、")
_SPACE = " \t\r\u3000\xa0"


@dataclass(frozen=True)
class Segment:
    """One decision process inside a passage."""

    text: str
    start: int  # offset of the first character in the source text
    end: int  # offset after the last character
    line: int  # 1-based line of ``start`` in the source text
    index: int  # 1-based position in the passage
    marker: str  # what opened it: "start", "//", "number", "heading", "line"
    number: str | None = None  # the item number as written ("1.", "2）")
    heading: str | None = None  # the 【heading】 it is under or starts with


class LineIndex:
    """Line numbers of offsets in one text, found by bisecting its line starts: a reader cutting
    many passages out of one long text counts its line breaks once, not once per passage (that
    made an 8 MB transcript take minutes)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def line(self, offset: int) -> int:
        """The 1-based line of ``text[offset]``."""
        return bisect_right(self.starts, offset)


def content_bounds(text: str, start: int, end: int, strip_quotes: bool) -> tuple[int, int]:
    """The passage without surrounding white space and, optionally, one wrapping pair of quotes."""
    while start < end and text[start] in _SPACE + "\n":
        start += 1
    while end > start and text[end - 1] in _SPACE + "\n":
        end -= 1
    if strip_quotes and end - start >= 2 and text[start] == '"':
        inner = text[start + 1 : end]
        if text[end - 1] == '"' or inner.count('"') % 2 == 0:
            start += 1
            if text[end - 1] == '"':
                end -= 1
            return content_bounds(text, start, end, False)
    return start, end


def _strip(text: str, start: int, end: int) -> tuple[int, int]:
    while start < end and text[start] in _SPACE:
        start += 1
    while end > start and text[end - 1] in _SPACE:
        end -= 1
    return start, end


def _lines(text: str, start: int, end: int):
    position = start
    while position <= end:
        stop = text.find("\n", position, end)
        if stop == -1:
            stop = end
        yield position, stop
        position = stop + 1


def segment(
    text: str,
    options: SegmentationOptions | None = None,
    *,
    start: int = 0,
    end: int | None = None,
    first_line: int = 1,
    lines: LineIndex | None = None,
) -> list[Segment]:
    """The decision processes of ``text[start:end]``. ``first_line`` is the line number of
    ``text[0]`` (offsets and lines always refer to the whole ``text``); ``lines``, a
    :class:`LineIndex` of ``text``, spares counting the line breaks before ``start`` (pass one when
    cutting many passages of one text)."""
    options = options or SegmentationOptions()
    end = len(text) if end is None else end
    lo, hi = content_bounds(text, start, end, options.strip_wrapping_quotes)
    # pieces: [start, end, marker, number, heading, continuable]
    pieces: list[list] = []
    heading: str | None = None
    fresh = True  # nothing since the last hard boundary (blank line, heading)
    for line_start, line_end in _lines(text, lo, hi):
        s, e = _strip(text, line_start, line_end)
        if s >= e:
            fresh = True
            continue
        opened_by_heading = False
        if options.headings and text[s] == "【":
            close = text.find("】", s, e)
            if close != -1:
                heading = text[s + 1 : close].strip() or None
                s, e = _strip(text, close + 1, e)
                opened_by_heading = True
                fresh = True
                if s >= e:
                    continue
        parts = _split_slashes(text, s, e) if options.slashes else [(s, e, False)]
        for part_index, (ps, pe, after_slash) in enumerate(parts):
            ps, pe = _strip(text, ps, pe)
            number, ps = _item_number(text, ps, pe, options)
            if ps >= pe:
                continue
            marker = _marker(opened_by_heading and part_index == 0, after_slash, number, part_index == 0 and not pieces)
            if (
                marker == "line"
                and pieces
                and not fresh
                and part_index == 0
                and _joins(text, pieces[-1][1], ps, options)
            ):
                pieces[-1][1] = pe
            else:
                pieces.append([ps, pe, marker, number, heading])
            fresh = False
    if options.inline_numbers:
        pieces = _split_inline(text, pieces)
    segments = []
    line, counted = first_line, 0  # pieces are in text order: count line breaks once
    if lines is not None and pieces:
        line, counted = first_line - 1 + lines.line(pieces[0][0]), pieces[0][0]
    for index, (s, e, marker, number, under) in enumerate(pieces, 1):
        line += text.count("\n", counted, s)
        counted = s
        segments.append(Segment(text[s:e], s, e, line, index, marker, number, under))
    return segments


def _item_number(text: str, ps: int, pe: int, options: SegmentationOptions) -> tuple[str | None, int]:
    """The item number opening ``text[ps:pe]`` (``1.``, ``(2)``), if numbered items are on and
    text follows it, and where the item's text starts."""
    if options.numbered_items:
        match = _NUMBER.match(text, ps, pe)
        if match and match.end() < pe:
            return text[ps : match.end()].strip(), match.end()
    return None, ps


def _marker(after_heading: bool, after_slash: bool, number: str | None, first: bool) -> str:
    """What opens a piece: a heading, ``//``, an item number, the start of the text, or a line."""
    if after_heading:
        return "heading"
    if after_slash:
        return "//"
    if number:
        return "number"
    return "start" if first else "line"


def _joins(text: str, previous_end: int, next_start: int, options: SegmentationOptions) -> bool:
    """Whether a plain line continues the piece before it (line breaks are not boundaries, or
    the line reads as the continuation of a broken sentence)."""
    return not options.line_breaks or (options.join_continuations and _continues(text, previous_end, next_start))


def _split_slashes(text: str, s: int, e: int) -> list[tuple[int, int, bool]]:
    parts, position, after = [], s, False
    while True:
        found = text.find("//", position, e)
        if found == -1:
            parts.append((position, e, after))
            return parts
        if found > position or not after:
            parts.append((position, found, after))
        position, after = found + 2, True


def _continues(text: str, previous_end: int, next_start: int) -> bool:
    last = text[previous_end - 1] if previous_end else ""
    first = text[next_start] if next_start < len(text) else ""
    return last in _CONTINUES or ("a" <= first <= "z")


def _split_inline(text: str, pieces: list[list]) -> list[list]:
    out = []
    for s, e, marker, number, heading in pieces:
        cuts = [m for m in _INLINE_NUMBER.finditer(text, s, e) if m.start() > s]
        position, current = s, (marker, number)
        for match in cuts:
            a, b = _strip(text, position, match.start())
            if a < b:
                out.append([a, b, *current, heading])
            position, current = match.end(), ("number", text[match.start() : match.end()].strip())
        a, b = _strip(text, position, e)
        if a < b:
            out.append([a, b, *current, heading])
    return out
