"""A conservative check of a model-rendered Situation against its source (issue 22, point 6).

Every number, distance or speed, light colour, road-user noun and direction word the Situation
states must be in the unit's text or its condition, in English or Chinese; anything else is an
invented fact and the model's answer is not used. Conservative on purpose: a fact said in other
words than the check knows is refused, never an invented one let through (a refusal only costs the
rules' rendering). :func:`check_facts` is the one entry point, so a shared checker can replace it.
"""

from __future__ import annotations

import re

from mad_data.core.driving_conditions import CONDITIONS

_EN_NUMBERS = {
    "zero": 0,
    "one": 1,
    "two": 2,
    "three": 3,
    "four": 4,
    "five": 5,
    "six": 6,
    "seven": 7,
    "eight": 8,
    "nine": 9,
    "ten": 10,
    "eleven": 11,
    "twelve": 12,
    "fifteen": 15,
    "twenty": 20,
    "thirty": 30,
    "forty": 40,
    "fifty": 50,
    "sixty": 60,
    "seventy": 70,
    "eighty": 80,
    "ninety": 90,
    "hundred": 100,
}
_ZH_DIGITS = {"零": 0, "一": 1, "二": 2, "两": 2, "三": 3, "四": 4, "五": 5, "六": 6, "七": 7, "八": 8, "九": 9}
_ZH_NUMBER = re.compile(r"[零一二两三四五六七八九十百]+")
_NUMBER = re.compile(r"\d+(?:\.\d+)?|\b(?:" + "|".join(_EN_NUMBERS) + r")\b", re.IGNORECASE)

#: a unit after a number, to the kind of quantity it makes (km/h before km, m/s before m)
_UNITS = (
    (r"km\s*/\s*h|kmh|kph|km per hour|kilomet(?:er|re)s? (?:per|an) hour|公里每小时|公里/小时|码|迈", "km/h"),
    (r"m\s*/\s*s|met(?:er|re)s? (?:per|a) second|米每秒", "m/s"),
    (r"mph|miles? (?:per|an) hour", "mph"),
    (r"km|kilomet(?:er|re)s?|公里", "km"),
    (r"m|met(?:er|re)s?|米", "m"),
    (r"s|sec(?:ond)?s?|秒", "s"),
)
_QUANTITY = re.compile(
    r"(?P<number>\d+(?:\.\d+)?|[零一二两三四五六七八九十百]+|\b(?:"
    + "|".join(_EN_NUMBERS)
    + r"))\s*(?:-\s*)?(?P<unit>"
    + "|".join(f"(?:{p})" for p, _ in _UNITS)
    + r")(?![a-z])",
    re.IGNORECASE,
)

_PEDESTRIAN = ("pedestrian", "walker", "person", "people", "passer", "行人", "人")
_BICYCLE = ("bicycle", "bike", "cyclist", "自行车", "单车", "骑车")
_POWERED_TWO = ("e-bike", "electric bike", "scooter", "moped", "motorcycle", "motorbike", "电动车", "电瓶车", "摩托")
_NON_MOTOR = (*_BICYCLE, *_POWERED_TWO, "non-motor", "三轮", "非机动车")
_TRUCK = ("truck", "lorry", "货车", "卡车", "大车", "渣土车")
_BUS = ("bus", "buses", "公交", "大巴", "巴士")
_TAXI = ("taxi", "cab", "出租")
_VEHICLE = ("car", "vehicle", "van", "traffic", "suv", *_TRUCK, *_BUS, *_TAXI, "车")
_LIGHT = ("light", "signal", "灯", "信号")

#: a word of the Situation (a regex of English) → the words of the source that state that fact
FACT_WORDS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("colour", r"red", ("red", "红")),
    ("colour", r"green", ("green", "绿")),
    ("colour", r"yellow|amber", ("yellow", "amber", "黄")),
    ("road user", r"pedestrians?|walkers?|persons?|people|passers?-by", _PEDESTRIAN),
    ("road user", r"non-motori[sz]ed(?: traffic| vehicles?)?", _NON_MOTOR),
    ("road user", r"bicycles?|cyclists?", _BICYCLE),
    ("road user", r"bikes?", (*_BICYCLE, *_POWERED_TWO)),
    (
        "road user",
        r"e-bikes?|electric (?:bikes?|bicycles?|scooters?)|scooters?|mopeds?|motor(?:cycle|bike)s?",
        _POWERED_TWO,
    ),
    ("road user", r"trucks?|lorr(?:y|ies)", _TRUCK),
    ("road user", r"bus(?:es)?", _BUS),
    ("road user", r"taxis?|cabs?", _TAXI),
    ("road user", r"cars?|vehicles?|vans?|suvs?|traffic(?! lights?| signals?)", _VEHICLE),
    ("traffic light", r"(?:traffic )?lights?|signals?", _LIGHT),
    ("direction", r"left", ("left", "左")),
    ("direction", r"right", ("right", "右")),
    ("direction", r"ahead|in front|front", ("ahead", "front", "前")),
    ("direction", r"behind|rear|following", ("behind", "rear", "back", "following", "后", "跟")),
    ("direction", r"oncoming|opposite", ("oncoming", "opposite", "对向", "对面", "迎面")),
    ("direction", r"adjacent|beside|alongside", ("adjacent", "beside", "alongside", "next to", "side", "旁", "侧")),
)
_FACT_PATTERNS = tuple(
    (kind, re.compile(rf"\b(?:{word})\b", re.IGNORECASE), accept) for kind, word, accept in FACT_WORDS
)
#: the same facts said in Chinese (a Situation rendered with demos.language = "zh")
FACT_WORDS_ZH: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("colour", "红", ("红", "red")),
    ("colour", "绿", ("绿", "green")),
    ("colour", "黄", ("黄", "yellow", "amber")),
    ("road user", "行人", _PEDESTRIAN),
    ("road user", "非机动车", _NON_MOTOR),
    ("road user", "自行车", _BICYCLE),
    ("road user", "电动车", _POWERED_TWO),
    ("road user", "摩托", _POWERED_TWO),
    ("road user", "货车", _TRUCK),
    ("road user", "卡车", _TRUCK),
    ("road user", "公交", _BUS),
    ("road user", "出租", _TAXI),
    ("traffic light", "灯", _LIGHT),
    ("direction", "左", ("左", "left")),
    ("direction", "右", ("右", "right")),
    ("direction", "对向", ("对向", "对面", "迎面", "oncoming", "opposite")),
)
#: the agent's own car is no road user of the scene
_SELF = re.compile(
    r"\b(?:the |an? )?(?:agent|ego|own|our|my) (?:car|vehicle)\b|\bthe agent\b|本车|自车|我的车", re.IGNORECASE
)


def _zh_value(text: str) -> float | None:
    """The value of a Chinese numeral (``四``, ``十五``, ``三十``, ``一百``); None for others."""
    if "百" in text:
        head, _, rest = text.partition("百")
        hundreds = _ZH_DIGITS.get(head, 1 if not head else None)
        tail = _zh_value(rest.lstrip("零")) if rest else 0
        return None if hundreds is None or tail is None else hundreds * 100 + tail
    if "十" in text:
        head, _, rest = text.partition("十")
        tens = _ZH_DIGITS.get(head, 1 if not head else None)
        ones = _ZH_DIGITS.get(rest, 0 if not rest else None)
        return None if tens is None or ones is None else tens * 10 + ones
    if len(text) == 1:
        return _ZH_DIGITS.get(text)
    return None


def _value(token: str) -> float | None:
    token = token.lower()
    if token in _EN_NUMBERS:
        return float(_EN_NUMBERS[token])
    if token[0].isdigit():
        return float(token)
    value = _zh_value(token)
    return None if value is None else float(value)


def _unit_kind(unit: str) -> str:
    return next(kind for pattern, kind in _UNITS if re.fullmatch(pattern, unit, re.IGNORECASE))


def _numbers(text: str) -> set[float]:
    values = {_value(m.group(0)) for m in _NUMBER.finditer(text)}
    values |= {_value(m.group(0)) for m in _ZH_NUMBER.finditer(text)}
    return {v for v in values if v is not None}


def _quantities(text: str) -> set[tuple[float, str]]:
    found = set()
    for m in _QUANTITY.finditer(text):
        value = _value(m.group("number"))
        if value is not None:
            found.add((value, _unit_kind(m.group("unit"))))
    return found


def _mentions(source: str, words: tuple[str, ...]) -> bool:
    """Whether the source names one of ``words`` (English on word starts, Chinese anywhere)."""
    for word in words:
        if word.isascii():
            if re.search(rf"\b{re.escape(word)}", source, re.IGNORECASE):
                return True
        elif word in source:
            return True
    return False


def condition_words(condition: str | None) -> str:
    """What the condition itself states: its label and its first Chinese name (the other names are
    patterns for finding it, ``right turn`` and ``left turn`` alike, not facts of the unit)."""
    if not condition:
        return ""
    for c in CONDITIONS:
        if condition in (c.key, c.label):
            return " ".join((c.label, *c.names_zh[:1]))
    return condition


def _format(value: float) -> str:
    return str(int(value)) if value == int(value) else str(value)


def check_facts(situation: str, source_text: str, condition: str | None) -> list[str]:
    """What ``situation`` states that neither ``source_text`` nor the condition does, one line per
    fact (empty: every fact checked is in the source)."""
    source = f"{source_text}\n{condition_words(condition)}"
    said = _SELF.sub(" ", situation)
    problems: list[str] = []
    stated_quantities = _quantities(source)
    wrong = set()
    for value, kind in sorted(_quantities(said)):
        if (value, kind) not in stated_quantities:
            wrong.add(value)
            problems.append(f"{_format(value)} {kind}: the source states no {_format(value)} {kind}")
    stated_numbers = _numbers(source)
    for value in sorted(_numbers(said)):
        if value not in stated_numbers and value not in wrong:
            problems.append(f"the number {_format(value)}: not in the source")
    for kind, pattern, accept in _FACT_PATTERNS:
        for m in pattern.finditer(said):
            if not _mentions(source, accept):
                problems.append(f'{kind} "{m.group(0)}": not in the source')
                break
    for kind, word, accept in FACT_WORDS_ZH:
        if word in said and not _mentions(source, accept):
            problems.append(f'{kind} "{word}": not in the source')
    return problems
