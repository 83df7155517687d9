"""Speaker-turn transcripts, as transcription tools write them.

A header (title, ``**<date>, <time> | <duration>**``, ``**Keywords:**`` and the keyword line,
``**Transcript:**``), any part of which may be missing, then turns. A turn starts at a marker
line and runs to the next marker (blank lines between turns are optional). Markers seen in real
files, all accepted, also mixed within one file:

* ``**Speaker 1:**`` alone on its line, the text below;
* ``Speaker 1:`` alone, or ``Speaker 1: text`` inline;
* ``**Interviewer:** text``, ``Driver: text``, ``Person 2:``.

Which speaker asks the questions varies between files, and — in files stitched from separately
transcribed chunks — between chunks of one file. With ``interviewer = "auto"`` each block of
turns written in one marker style is decided on its own: the interviewer is the speaker with the
larger share of turns holding a question mark; a block with too little evidence falls back to
the whole file. Named roles (``Interviewer``, ``Driver``) decide themselves.

The interviewee's turns are kept with the question that prompted each (the nearest interviewer
turn before it) and cut into decision processes. The driving condition of a unit is the one the
last interviewer turn naming a condition named (follow-up questions keep it; an interviewer turn
that neither names a condition nor asks anything, such as a closing remark, ends it). Lines starting
``English Translation:`` pair with the Chinese line before them (the sample study's bilingual
transcripts): the two are cut and aligned unit by unit.
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.core.driving_conditions import condition_named, extra_phrases, names_a_new_moment
from mad_data.core.errors import InputError
from mad_data.core.options.interviews import MAX_STEM_CHARS, InterviewOptions
from mad_data.interviews.align import Side, pair
from mad_data.interviews.model import InterviewUnit
from mad_data.interviews.segment import LineIndex, segment

MARKER = re.compile(
    r"^(?P<open>\*\*)?\s*(?P<who>(?:Speaker|Person|Participant|Respondent)\s*\d+|Interviewer|Interviewee|"
    r"Moderator|Driver)\s*(?P<close>\*\*)?\s*[:：]\s*(?:\*\*)?[ \t]*(?P<rest>.*?)\s*$",
    re.IGNORECASE,
)
_ASKER_ROLES = {"interviewer", "moderator"}
_ANSWER_ROLES = {"interviewee", "driver"}
TRANSLATION = re.compile(r"^English Translation[:：][ \t]*")
_DATE = re.compile(
    r"^\*\*\s*(?P<month>[A-Za-z]+)\s+(?P<day>\d{1,2}),\s*(?P<year>\d{4}),?\s+(?P<hour>\d{1,2}):(?P<minute>\d\d)"
    r"\s*(?P<half>AM|PM)?\s*\|\s*(?P<duration>[^*]+?)\s*\*\*$",
    re.IGNORECASE,
)
_MONTHS = {
    m: i
    for i, m in enumerate(
        (
            "january",
            "february",
            "march",
            "april",
            "may",
            "june",
            "july",
            "august",
            "september",
            "october",
            "november",
            "december",
        ),
        1,
    )
}
_QUESTION = ("?", "？")
#: a block decides its own interviewer with at least this many question turns and this lead
MIN_QUESTION_TURNS = 3
MIN_LEAD = 0.2


@dataclass(frozen=True)
class TranscriptHeader:
    title: str | None = None
    started: str | None = None  # ISO 8601 local time as written, e.g. 2024-08-15T18:31
    duration_s: int | None = None
    keywords: tuple[str, ...] = ()


@dataclass
class Turn:
    speaker: str  # as written, normalised: "Speaker 1", "Interviewer"
    style: str  # "bold-own", "plain-inline", ...
    scheme: str  # "speaker", "person", "role", ...
    line: int  # 1-based line of the marker
    start: int  # offset of the turn's text in the file
    end: int
    block: int = 0
    role: str = ""  # "interviewer" or "interviewee", once decided


@dataclass
class Transcript:
    path: str
    text: str
    header: TranscriptHeader
    turns: list[Turn] = field(default_factory=list)

    def turn_text(self, turn: Turn) -> str:
        return self.text[turn.start : turn.end].strip()


def _normalise_speaker(who: str) -> tuple[str, str]:
    who = re.sub(r"\s+", " ", who.strip())
    match = re.match(r"([A-Za-z]+)\s*(\d+)$", who)
    if match:
        return f"{match.group(1).capitalize()} {int(match.group(2))}", match.group(1).lower()
    return who.capitalize(), "role"


def _duration(text: str) -> int | None:
    parts = {unit: int(n) for n, unit in re.findall(r"(\d+)\s*(hour|minute|second)s?", text, re.IGNORECASE)}
    if not parts:
        return None
    return parts.get("hour", 0) * 3600 + parts.get("minute", 0) * 60 + parts.get("second", 0)


def parse_header(lines: list[str]) -> TranscriptHeader:
    title = started = duration = None
    keywords: tuple[str, ...] = ()
    for n, line in enumerate(lines):
        stripped = line.strip()
        date = _DATE.match(stripped)
        if date:
            month = _MONTHS.get(date.group("month").lower())
            hour = int(date.group("hour")) % 12 if date.group("half") else int(date.group("hour"))
            if (date.group("half") or "").upper() == "PM":
                hour += 12
            if month:
                try:
                    started = _dt.datetime(
                        int(date.group("year")), month, int(date.group("day")), hour, int(date.group("minute"))
                    ).isoformat(timespec="minutes")
                except ValueError:
                    started = None
            duration = _duration(date.group("duration"))
        elif re.fullmatch(r"\*\*\s*keywords?\s*:?\s*\*\*:?", stripped, re.IGNORECASE):
            following = next((s.strip() for s in lines[n + 1 :] if s.strip()), "")
            if following and not following.startswith("**"):
                keywords = tuple(k.strip() for k in re.split(r"[,，、]", following) if k.strip())
        elif re.fullmatch(r"\*\*\s*transcript\s*:?\s*\*\*:?", stripped, re.IGNORECASE):
            continue
        elif title is None and started is None and re.fullmatch(r"\*\*[^*]+\*\*", stripped):
            title = stripped.strip("*").strip().rstrip(":").strip()
    return TranscriptHeader(title, started, duration, keywords)


def parse_transcript(path: str | Path, text: str) -> Transcript:
    """Header and turns (speakers as written; roles are decided by :func:`assign_roles`)."""
    lines = text.split("\n")
    offsets, position = [], 0
    for line in lines:
        offsets.append(position)
        position += len(line) + 1
    turns: list[Turn] = []
    first_marker = None
    for n, line in enumerate(lines):
        match = MARKER.match(line)
        if not match:
            continue
        if first_marker is None:
            first_marker = n
        speaker, scheme = _normalise_speaker(match.group("who"))
        rest = match.group("rest")
        style = ("bold" if match.group("open") else "plain") + ("-inline" if rest else "-own")
        start = offsets[n] + match.start("rest") if rest else min(offsets[n] + len(line) + 1, len(text))
        if turns:
            turns[-1].end = offsets[n]
        turns.append(Turn(speaker, style, scheme, n + 1, start, len(text)))
    if not turns:
        raise InputError(path, "no speaker turns (expected lines such as '**Speaker 1:**' or 'Speaker 1: text')")
    header = parse_header(lines[:first_marker])
    block, previous = 0, None
    for turn in turns:
        key = (turn.style, turn.scheme)
        if previous is not None and key != previous:
            block += 1
        turn.block, previous = block, key
    return Transcript(str(path), text, header, turns)


def _asker(transcript: Transcript, turns: list[Turn]) -> tuple[str | None, bool]:
    """The speaker who asks, and whether the evidence is clear."""
    asked: dict[str, list[int]] = {}
    for turn in turns:
        counts = asked.setdefault(turn.speaker, [0, 0])
        counts[1] += 1
        if any(q in transcript.text[turn.start : turn.end] for q in _QUESTION):
            counts[0] += 1
    if len(asked) < 2:
        return None, False
    ranked = sorted(asked.items(), key=lambda item: (-item[1][0] / item[1][1], item[0]))
    (best, (q1, n1)), (_, (q2, n2)) = ranked[0], ranked[1]
    clear = q1 >= MIN_QUESTION_TURNS and q1 / n1 - q2 / n2 >= MIN_LEAD
    return best, clear


def assign_roles(transcript: Transcript, options: InterviewOptions) -> list[str]:
    """Mark each turn interviewer or interviewee; return notes on the decisions."""
    notes: list[str] = []
    for turn in transcript.turns:
        lowered = turn.speaker.lower()
        if lowered in _ASKER_ROLES:
            turn.role = "interviewer"
        elif lowered in _ANSWER_ROLES:
            turn.role = "interviewee"
    numbered = [t for t in transcript.turns if not t.role]
    if not numbered:
        return notes
    if options.interviewer != "auto":
        wanted = _normalise_speaker(options.interviewer)[0]
        for turn in numbered:
            turn.role = "interviewer" if turn.speaker == wanted else "interviewee"
        return notes
    by_scheme: dict[str, list[Turn]] = {}
    for turn in numbered:
        by_scheme.setdefault(turn.scheme, []).append(turn)
    file_asker: dict[str, str | None] = {}
    for scheme, turns in by_scheme.items():
        asker, _ = _asker(transcript, turns)
        file_asker[scheme] = asker
    blocks: dict[int, list[Turn]] = {}
    for turn in numbered:
        blocks.setdefault(turn.block, []).append(turn)
    for _, turns in sorted(blocks.items()):
        asker, clear = _asker(transcript, turns)
        if options.interviewer_scope == "file" or not clear:
            asker = file_asker[turns[0].scheme]
        if asker is None:
            raise InputError(
                transcript.path,
                "cannot tell the interviewer (only one speaker, or no questions); set interviews.interviewer",
                line=turns[0].line,
            )
        if asker != file_asker[turns[0].scheme]:
            notes.append(
                f"{transcript.path}:{turns[0].line}: {asker} asks the questions in lines "
                f"{turns[0].line}-{turns[-1].line}"
            )
        for turn in turns:
            turn.role = "interviewer" if turn.speaker == asker else "interviewee"
    return notes


def _line_spans(text: str, start: int, end: int):
    position = start
    while position < end:
        stop = text.find("\n", position, end)
        stop = end if stop == -1 else stop
        yield position, stop
        position = stop + 1


def _translation_pairs(text: str, turn: Turn):
    """(Chinese line span, English span after the prefix) for a bilingual turn, else None."""
    spans = [(s, e) for s, e in _line_spans(text, turn.start, turn.end) if text[s:e].strip()]
    if not any(TRANSLATION.match(text[s:e]) for s, e in spans):
        return None
    pairs, pending = [], None
    for s, e in spans:
        match = TRANSLATION.match(text[s:e])
        if match:
            pairs.append((pending, (s + match.end(), e)))
            pending = None
        else:
            if pending is not None:
                pairs.append((pending, None))
            pending = (s, e)
    if pending is not None:
        pairs.append((pending, None))
    return pairs


def read_transcript(
    path: str | Path, options: InterviewOptions | None = None, source: str | None = None, driver_id: str | None = None
) -> tuple[list[InterviewUnit], list[str]]:
    """The interviewee's decision processes, with line, span, question and condition."""
    options = options or InterviewOptions()
    path = Path(path)
    source = source or path.name
    size = path.stat().st_size
    if size > options.max_file_bytes:
        raise InputError(path, f"{size} bytes is more than interviews.max_file_bytes ({options.max_file_bytes})")
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = path.read_bytes()[: exc.start].count(b"\n") + 1
        raise InputError(path, "not UTF-8 text", line=line) from None
    if driver_id is None:
        found = re.search(options.driver_id_pattern, path.stem[:MAX_STEM_CHARS])
        if not found:
            raise InputError(
                path, f"no driver id in the file name (interviews.driver_id_pattern = {options.driver_id_pattern!r})"
            )
        driver_id = found.group(0).upper()
    transcript = parse_transcript(path, text)
    warnings = assign_roles(transcript, options)
    units = units_of(transcript, source, driver_id, options, warnings)
    return units, warnings


def units_of(
    transcript: Transcript,
    source: str,
    driver_id: str,
    options: InterviewOptions,
    warnings: list[str] | None = None,
) -> list[InterviewUnit]:
    """The interviewee's units; ``warnings`` gets one line per question that moves on to a moment
    the condition table does not name (its units get no condition, never the previous one's)."""
    text = transcript.text
    lines = LineIndex(text)  # one count of the line breaks for every passage of the transcript
    extra = extra_phrases(options.condition_phrases)
    units: list[InterviewUnit] = []
    question: Turn | None = None
    condition: str | None = None
    unnamed: Turn | None = None  # a new moment whose condition the table does not know
    for turn in transcript.turns:
        if turn.role == "interviewer":
            question = turn
            asked_text = text[turn.start : turn.end]
            named = condition_named(asked_text, extra)
            unnamed = None
            if named:
                condition = named
            elif not any(q in asked_text for q in _QUESTION):
                condition = None  # a closing remark, not a follow-up question
            elif condition is not None and names_a_new_moment(asked_text):
                condition, unnamed = None, turn
            continue
        first_unit = len(units)
        pairs = _translation_pairs(text, turn)
        if pairs is None:
            found = [
                (s, None, "english_only" if not re.search(r"[\u4e00-\u9fff]", s.text) else "chinese_only")
                for s in segment(text, options.segmentation, start=turn.start, end=turn.end, lines=lines)
            ]
        else:
            found = []
            for zh, en in pairs:
                zh_side = Side(text, *zh, lines=lines) if zh else None
                en_side = Side(text, *en, lines=lines) if en else None
                found.extend(
                    (p.en or p.zh, p.zh if p.en is not None else None, p.alignment)
                    for p in pair(zh_side, en_side, options)
                )
        per_line: dict[int, int] = {}
        asked = " ".join(transcript.turn_text(question).split()) if question else None
        for main, zh, alignment in found:
            chinese = alignment == "chinese_only" or (zh is None and bool(re.search(r"[\u4e00-\u9fff]", main.text)))
            per_line[main.line] = per_line.get(main.line, 0) + 1
            units.append(
                InterviewUnit(
                    unit_id=f"{source}#L{main.line}.{per_line[main.line]}",
                    driver_id=driver_id,
                    condition=condition,
                    language="zh" if chinese else "en",
                    text=main.text,
                    text_en=None if chinese else main.text,
                    text_zh=zh.text if zh is not None else (main.text if chinese else None),
                    alignment=alignment,
                    source=source,
                    line=main.line,
                    span_start=main.start,
                    span_end=main.end,
                    zh_line=zh.line if zh is not None else None,
                    zh_span_start=zh.start if zh is not None else None,
                    zh_span_end=zh.end if zh is not None else None,
                    index=per_line[main.line],
                    marker=main.marker,
                    heading=main.heading,
                    question=asked,
                    question_line=question.line if question else None,
                    speaker=turn.speaker,
                )
            )
        if unnamed is not None and warnings is not None and len(units) > first_unit:
            asked = " ".join(transcript.turn_text(unnamed).split())
            snippet = asked if len(asked) <= 80 else asked[:77] + "..."
            ids = ", ".join(u.unit_id for u in units[first_unit:])
            warnings.append(
                f"{source}:{unnamed.line}: the question {snippet!r} names no driving condition the phrase table "
                f"knows: {ids} get none, not the previous question's (add the phrase to "
                "interviews.condition_phrases)"
            )
            unnamed = None
    return units
