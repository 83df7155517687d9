"""The seven driving conditions of the study's interviews, and how to recognise them in text.

The interview dataset's spreadsheet heads its columns with them (``转弯 Turning``, ``进入主路
Entering the main road``, ...); the sample study's interviewer names them in each question. Keys
are stable identifiers; ``label`` is how a Situation names the condition.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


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


def _pattern() -> re.Pattern:
    alternatives = []
    for condition in CONDITIONS:
        for name in condition.names:
            alternatives.append((name, rf"(?<![\w-]){re.escape(name)}(?![\w-])", condition.key))
        for name in condition.names_zh:
            alternatives.append((name, re.escape(name), condition.key))
    # longest first, so "making a U-turn" wins over "turn" and "变道超车" over "超车"
    alternatives.sort(key=lambda item: -len(item[0]))
    return re.compile("|".join(f"(?P<c{i}>{alt})" for i, (_, alt, _) in enumerate(alternatives)), re.IGNORECASE), [
        key for _, _, key in alternatives
    ]


_ANY, _GROUP_KEYS = _pattern()


def find_conditions(text: str) -> list[tuple[int, str]]:
    """Every condition named in ``text``: (character offset, key), in text order, overlaps resolved
    in favour of the longest name."""
    found = []
    for match in _ANY.finditer(text or ""):
        index = int(match.lastgroup[1:])
        found.append((match.start(), _GROUP_KEYS[index]))
    return found


def condition_named(text: str) -> str | None:
    """The condition a question or heading names first, or None."""
    found = find_conditions(text)
    return found[0][1] if found else None


def condition_of_header(text: str) -> str | None:
    """The condition a spreadsheet column header names (``转弯 Turning``, ``掉头 U-turning``)."""
    value = re.sub(r"\s+", " ", str(text or "")).strip()
    if not value:
        return None
    for condition in CONDITIONS:
        for name in condition.names_zh:
            if value.startswith(name):
                return condition.key
    lowered = value.lower()
    for condition in CONDITIONS:
        if any(lowered == n or lowered.endswith(" " + n) for n in condition.names):
            return condition.key
    return condition_named(value)


def parse_condition(value: str) -> str | None:
    """A condition given by key or by name (JSONL, curation files); None if not recognised."""
    text = str(value or "").strip()
    if text in BY_KEY:
        return text
    lowered = text.lower().replace("-", "_").replace(" ", "_")
    if lowered in BY_KEY:
        return lowered
    return condition_of_header(text)
