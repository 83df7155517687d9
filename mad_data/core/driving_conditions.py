"""The seven driving conditions of the study's interviews, and how to recognise them in text.

The interview dataset's spreadsheet heads its columns with them (``转弯 Turning``, ``进入主路
Entering the main road``, ...); the sample study's interviewer names them in each question. Keys
are stable identifiers; ``label`` is how a Situation names the condition.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache


@dataclass(frozen=True)
class Condition:
    key: str
    label: str  # as a Situation starts: "Turning at a junction"
    names: tuple[str, ...]  # English names, matched case-insensitively on word boundaries
    names_zh: tuple[str, ...]


#: interview order (the spreadsheet's column order and the sample interviewer's order)
CONDITIONS: tuple[Condition, ...] = (
    Condition(
        "turning",
        "Turning at a junction",
        ("turning", "right turn", "left turn", "turn right", "turn left", "making a turn"),
        ("转弯", "右转", "左转", "拐弯"),
    ),
    Condition(
        "entering_main_road",
        "Entering the main road",
        (
            "entering the main road",
            "enter the main road",
            "entering main road",
            "onto the main road",
            "into the main road",
            "merging onto",
            "merge onto",
            "merged onto",
            "merges onto",
            "joined the main road",
            "joining the main road",
            "slip road",
        ),
        ("进入主路", "驶入主路", "进主路", "汇入主路"),
    ),
    Condition(
        "steady_straight",
        "Driving straight at a steady speed",
        (
            "driving straight at a steady speed",
            "steady speed straight",
            "steady speed",
            "going straight at a constant speed",
        ),
        ("稳速直行", "直行匀速", "匀速直行"),
    ),
    Condition(
        "straight_accelerating",
        "Accelerating on a straight road",
        (
            "accelerating on a straight road",
            "straight accelerating",
            "straight-line acceleration",
            "accelerating in a straight line",
        ),
        ("直线加速", "直行加速"),
    ),
    Condition(
        "lane_change_overtake",
        "Changing lanes to overtake",
        (
            "changing lanes to overtake",
            "lane changing to overtake",
            "lane change",
            "changing lanes",
            "overtaking",
            "overtake",
        ),
        ("变道超车", "超车", "变道"),
    ),
    Condition(
        "u_turn", "Making a U-turn", ("making a u-turn", "u-turning", "u-turn", "u turn", "uturn"), ("掉头", "调头")
    ),
    Condition(
        "crossing_intersection",
        "Crossing an intersection",
        ("crossing an intersection", "crossing the intersection", "intersection", "crossroads", "junction"),
        ("通过路口", "过路口", "十字路口", "路口"),
    ),
)

BY_KEY: dict[str, Condition] = {c.key: c for c in CONDITIONS}
KEYS: tuple[str, ...] = tuple(BY_KEY)


Extra = tuple[tuple[str, tuple[str, ...]], ...]  # (key, phrases) pairs from interviews.condition_phrases


def extra_phrases(mapping: Mapping[str, Sequence[str]] | None) -> Extra:
    """``interviews.condition_phrases`` as a hashable table (keys in interview order)."""
    mapping = mapping or {}
    return tuple((key, tuple(mapping[key])) for key in KEYS if mapping.get(key))


@lru_cache(maxsize=16)
def _matcher(extra: Extra = ()) -> tuple[re.Pattern[str], list[str]]:
    alternatives = []
    added = dict(extra)
    for condition in CONDITIONS:
        for name in (*condition.names, *(p for p in added.get(condition.key, ()) if not _is_chinese(p))):
            alternatives.append((name, rf"(?<![\w-]){re.escape(name.lower())}(?![\w-])", condition.key))
        for name in (*condition.names_zh, *(p for p in added.get(condition.key, ()) if _is_chinese(p))):
            alternatives.append((name, re.escape(name), condition.key))
    # longest first, so "making a U-turn" wins over "turn" and "变道超车" over "超车"
    alternatives.sort(key=lambda item: -len(item[0]))
    pattern = re.compile("|".join(f"(?P<c{i}>{alt})" for i, (_, alt, _) in enumerate(alternatives)), re.IGNORECASE)
    return pattern, [key for _, _, key in alternatives]


def _is_chinese(text: str) -> bool:
    return bool(re.search(r"[\u4e00-\u9fff]", text))


def find_conditions(text: str, extra: Extra = ()) -> list[tuple[int, str]]:
    """Every condition named in ``text``: (character offset, key), in text order, overlaps resolved
    in favour of the longest name; ``extra``: phrases added by ``interviews.condition_phrases``."""
    pattern, keys = _matcher(extra)
    found = []
    for match in pattern.finditer(text or ""):
        if match.lastgroup is not None:  # always: every alternative is a named group c<i>
            found.append((match.start(), keys[int(match.lastgroup[1:])]))
    return found


def condition_named(text: str, extra: Extra = ()) -> str | None:
    """The condition a question or heading names first, or None."""
    found = find_conditions(text, extra)
    return found[0][1] if found else None


#: a question that moves the interview to a new moment of the drive (not a follow-up): when it
#: names no condition the table knows, its answers get none rather than the previous question's
NEW_MOMENT = re.compile(
    r"(?:^|[.!?]\s+|,\s*)(?:next|now|moving on|and now),\s+(?:let'?s|when|where|while|on|in|at|we|this|here)\b|"
    r"\blet'?s (?:look at|move on to|talk about|go to)\b|\bthe part where\b|\b(?:a|the) (?:scenario|moment|part|"
    r"situation|section) (?:where|when)\b|\bthis is (?:you|where)\b|\bwe come to\b|\b(?:has|have) reached\b|"
    r"\bwhat about the \w+ minute\b|\b(?:when|while) you (?:were |are )?\w+(?:ed|ing) (?:onto|into|round|around|"
    r"through|across|past|out|off|over|behind)\b",
    re.IGNORECASE,
)
NEW_MOMENT_ZH = re.compile(r"接下来|下面|现在|到了|这一段|这里是你|你在.{1,12}的时候")


def names_a_new_moment(question: str) -> bool:
    """Whether an interviewer turn moves on to another moment of the drive (``Next, when you
    merged onto the highway …``) rather than following up (``Why?``)."""
    return bool(NEW_MOMENT.search(question) or NEW_MOMENT_ZH.search(question))


def condition_of_header(text: str, extra: Extra = ()) -> str | None:
    """The condition a spreadsheet column header names (``转弯 Turning``, ``掉头 U-turning``)."""
    value = re.sub(r"\s+", " ", str(text or "")).strip()
    if not value:
        return None
    for condition in CONDITIONS:
        for name in condition.names_zh:
            if value.startswith(name):
                return condition.key
    added = dict(extra)
    for condition in CONDITIONS:
        if any(value.startswith(p) for p in added.get(condition.key, ()) if _is_chinese(p)):
            return condition.key
    lowered = value.lower()
    for condition in CONDITIONS:
        names = (*condition.names, *(p.lower() for p in added.get(condition.key, ()) if not _is_chinese(p)))
        if any(lowered == n or lowered.endswith(" " + n) for n in names):
            return condition.key
    return condition_named(value, extra)


def parse_condition(value: str, extra: Extra = ()) -> str | None:
    """A condition given by key or by name (JSONL, curation files); None if not recognised."""
    text = str(value or "").strip()
    if text in BY_KEY:
        return text
    lowered = text.lower().replace("-", "_").replace(" ", "_")
    if lowered in BY_KEY:
        return lowered
    return condition_of_header(text, extra)
