"""Facts of the scene read from a unit, each with the span of text that states it, and their check.

The framework's agent is given a state (``Car_Speed``, ``Vehicle_ahead``, ``Walkers_ahead``,
``Car_at_Traffic_light``, ``is_left/right_lane_change_allowed``) and its hand-made demonstrations
describe it in those terms ("there is a pedestrian approaching in the right lane 4 meters away,
and the upcoming traffic light is green"). A :class:`Fact` is one such item read by rule from a
unit's text (English or Chinese) or from its driving condition:

* ``manoeuvre``: what the condition says the agent car is doing (its turn's side when the text
  names it);
* ``pedestrian``, ``vehicle_ahead``, ``vehicle_behind``, ``vehicle_oncoming``, ``vehicle``,
  ``non_motorised``: a road user the text names, with its side, distance, speed and whether it is
  approaching, or its absence ("no vehicles");
* ``light``: the traffic light, with its colour when the text says one;
* ``lane_change``: whether a lane change is possible, when the text says so;
* ``speed_limit``: a stated speed limit.

Every attribute of a fact is read from its ``quote`` (``source_text[start:end]``), so
:func:`check_facts` can verify a fact without knowing how it was found: a fact whose quote is not
in the source, or whose kind, side, number or colour its quote does not state, is a problem.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

_ZH_DIGITS = {"一": 1, "两": 2, "二": 2, "三": 3, "四": 4, "五": 5, "六": 6, "七": 7, "八": 8, "九": 9, "十": 10}
_EN_DIGITS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "ten": 10, "a couple of": 2}
_NUM = r"(?:\d+(?:\.\d+)?|one|two|three|four|five|six|ten|a couple of)"
_NUM_ZH = r"(?:\d+(?:\.\d+)?|[一两二三四五六七八九十]+)"

#: road users: (kind, English pattern, Chinese pattern); the first that matches a mention wins
_USERS_EN = (
    # a "pedestrian crossing" or a "non-motorized lane" is a place, not a road user
    (
        "pedestrian",
        r"pedestrians?(?! crossings?| lanes?| paths?| zones?)|walkers?|people crossing|people walking|kids|children",
    ),
    (
        "non_motorised",
        r"non-?motori[sz]ed(?: vehicles?| traffic)?(?! lanes?| paths?)|e-?bikes?|bikes?(?! lanes?)|bicycles?|cyclists?|"
        r"scooters?|tricycles?",
    ),
    (
        "vehicle_oncoming",
        r"oncoming (?:cars?|vehicles?|traffic)|(?:cars?|vehicles?|traffic) (?:coming )?from the opposite"
        r"(?: direction| side)?|opposing traffic",
    ),
    ("vehicle_behind", r"(?:following|rear|back) (?:cars?|vehicles?)|(?:cars?|vehicles?) (?:from )?behind(?: me)?"),
    (
        "vehicle_ahead",
        r"(?:cars?|vehicles?|trucks?|bus) (?:ahead|in front)(?: of me)?|(?:front|leading|preceding) "
        r"(?:cars?|vehicles?)",
    ),
    (
        "vehicle",
        r"(?<!the )(?<!my )(?<!our )(?<!this )(?:cars?|vehicles?)(?! lengths?| bod)|trucks?|lorry|lorries|buses|"
        r"vans?|taxis?|traffic(?! signals?| lights?| rules?| conditions?)",
    ),
)
#: a mention the driver looks out for, assumes, only might meet or gives as an example is not a
#: fact of the scene ("check the mirror for pedestrians", "assuming no vehicles would come",
#: "the motorcycle might start moving as the light turns green"): neither its presence nor its absence
_WATCHED_EN = re.compile(
    r"\b(?:for|check(?:s|ed|ing)?|look(?:s|ed|ing)? (?:at|for|out)|watch(?:es|ed|ing)?|attention to|wary of|vigilant|"
    r"concern\w*|worried|afraid|avoid(?:s|ed|ing)?|prevent\w*|observ\w+|monitor\w*|see if|whether|(?<!not )(?<!n't )any|might|could|"
    r"possible|potential|gauge|judg\w+|assess\w*|estimat\w+|mirror|assum\w+|expect\w*|ensur\w+|make sure|"
    r"in case|suppos\w+|imagin\w+|unless|even if|such as|including|focus\w*|encounter\w*|risk\w*|wait\w* for|"
    r"alert\w*|notic\w+ (?:if|whether))\b[^,;]*$",
    re.IGNORECASE,
)
_WATCHED_ZH = re.compile(
    r"(?:看|注意|观察|防止|担心|怕|小心|留意|可能|会不会|有没有|确保|确认|假设|以防|万一|比如|例如)[^，,；;]*$"
)
#: a clause that only continues a list ("…, checking the following vehicles, and then the oncoming
#: traffic") belongs to the clause before it: a mention there is watched if that one's was
_CONTINUES_EN = re.compile(r"^\s*(?:and|or|nor|as well as|then|and then|or even|plus)\b", re.I)
_CONTINUES_ZH = re.compile(r"^(?:和|以及|还有|或者|或)")
#: a clause with a verb of its own says something new ("…, and the road is clear of bikes")
_OWN_VERB_EN = re.compile(r"\b(?:is|are|was|were|be|has|have|had|i|we|there|it|they|he|she)\b", re.I)
_USERS_ZH = (
    ("pedestrian", r"行人|路人"),
    ("non_motorised", r"非机动车|电动车|自行车|电瓶车|三轮车"),
    ("vehicle_oncoming", r"对向(?:来)?车|对面(?:来)?车|对向有车"),
    ("vehicle_behind", r"后车|后方(?:来)?车|后面(?:的)?车|后侧有车"),
    ("vehicle_ahead", r"前车|前方(?:的)?车|前面(?:的)?车"),
    ("vehicle", r"车辆|大车|货车|公交车|来车"),
)
_CLAUSE_EN = re.compile(r"[^,;.!?:]+")
_CLAUSE_ZH = re.compile(r"[^，,；;。！？!?：:]+")
#: the absence of a road user: "no pedestrians", "there weren't any cars", "the road is clear of bikes";
#: a negated action ("I don't pass the car ahead") is not one
_NEGATION_EN = (
    r"\b(?:no|without|not any|nobody|none|clear of|free of|absence of|"
    r"there (?:is|are|was|were)(?:n't| not)|there's not|isn't|aren't|wasn't|weren't)"
)
_NEGATED_EN = re.compile(_NEGATION_EN + r"\s+(?:\w+\s+){0,2}$", re.IGNORECASE)
_NEGATION_ZH = r"(?:没有|没|无)(?:任何|什么|其他|别的)?"
_NEGATED_ZH = re.compile(_NEGATION_ZH + "$")
_APPROACH_EN = re.compile(r"\b(?:approach(?:es|ing)?|coming|comes|came)\b", re.IGNORECASE)
_APPROACH_ZH = re.compile(r"过来|驶来|靠近|冒出")
_SIDE_EN = re.compile(r"\b(?:on|from|to|in) the (left|right)\b|\b(left|right)(?:-hand)? (?:side|lane)\b", re.IGNORECASE)
_SIDE_ZH = re.compile(r"(左|右)(?:侧|边|面|方)")
_DISTANCE_EN = re.compile(rf"\b({_NUM})\s*(?:-\s*)?(m|meters?|metres?|car lengths?|car bodies)\b", re.IGNORECASE)
_DISTANCE_ZH = re.compile(rf"({_NUM_ZH})\s*(米|个车身|车身)")
_SPEED_EN = re.compile(r"\b(\d+)\s*(?:km/h|kph|kilometers per hour|kilometres per hour|mph)", re.IGNORECASE)
_SPEED_ZH = re.compile(r"(\d+)\s*(?:公里|码|km/h)")
_LIMIT_EN = re.compile(r"\bspeed limit (?:of |is |was )?(?:around |about )?(\d+)\s*(?:km/h)?", re.IGNORECASE)
_LIMIT_ZH = re.compile(r"限速(\d+)")
_LIGHT_EN = re.compile(
    r"\b(?:(green|red|yellow|amber) (?:traffic )?(?:light|signal|arrow)s?|(?:traffic )?(?:light|signal)s? "
    r"(?:is |was |turns? |turned |were )(green|red|yellow|amber)|traffic lights?)\b",
    re.IGNORECASE,
)
_LIGHT_ZH = re.compile(r"(红|绿|黄)灯|红绿灯|信号灯")
_NO_LANE_EN = re.compile(
    r"\b(?:can(?:no|')?t|cannot|unable to|not able to|no (?:room|space|gap) to|impossible to) "
    r"(?:\w+ )?(?:change lanes?|switch lanes?|merge|overtake|pass)\b",
    re.IGNORECASE,
)
_GAP_EN = re.compile(r"\b(?:a |an )?(?:\w+ )?gap in the (left|right|next|adjacent|other) lane\b", re.IGNORECASE)
_NO_LANE_ZH = re.compile(r"(?:不能|无法|没法|变不了)(?:变道|并线|超车|变线)")
_TURN_EN = re.compile(r"\bturn(?:ing)? (left|right)\b|\b(left|right) turn\b", re.IGNORECASE)
_TURN_ZH = re.compile(r"(左|右)转")
_COLOURS = {"红": "red", "绿": "green", "黄": "yellow", "amber": "yellow"}
_SIDES_ZH = {"左": "left", "右": "right"}

#: what the condition says the agent car is doing, in the framework's words
MANOEUVRE = {
    "turning": "preparing to turn",
    "entering_main_road": "about to enter the main road",
    "steady_straight": "driving straight at a steady speed",
    "straight_accelerating": "accelerating on a straight road",
    "lane_change_overtake": "about to change lanes to overtake",
    "u_turn": "preparing to make a U-turn",
    "crossing_intersection": "approaching an intersection",
    None: "driving on the road",
}


@dataclass(frozen=True)
class Fact:
    """One fact of the scene. ``source`` is ``"text"`` (``quote`` is ``text[start:end]``) or
    ``"condition"`` (``quote`` is the condition key)."""

    kind: str
    quote: str
    start: int
    end: int
    source: str = "text"
    side: str | None = None  # "left" / "right"
    distance: str | None = None  # "4 meters", "2 car lengths"
    speed: int | None = None  # km/h (or the limit, for speed_limit)
    colour: str | None = None
    negated: bool = False  # "no vehicles"
    approaching: bool = False
    possible: bool | None = None  # lane_change
    noun: str | None = None  # the road user as the text names it ("pedestrians", "后车")
    extra: dict = field(default_factory=dict, compare=False)

    def span(self) -> str:
        return "condition" if self.source == "condition" else f"{self.start}-{self.end}"

    def as_record(self) -> dict:
        """The fact as units.parquet and a demonstration's provenance carry it."""
        keep = ("kind", "quote", "start", "end", "source", "noun", "side", "distance", "speed", "colour", "negated")
        record = {k: getattr(self, k) for k in keep}
        record.update(approaching=self.approaching, possible=self.possible)
        return {k: v for k, v in record.items() if v not in (None, False) or k in ("start", "end")}


def _number(word: str) -> float | None:
    word = word.lower()
    if word in _EN_DIGITS:
        return _EN_DIGITS[word]
    if re.fullmatch(r"\d+(?:\.\d+)?", word):
        return float(word)
    if word and all(c in _ZH_DIGITS for c in word):
        if word == "十":
            return 10
        if "十" in word:
            tens, _, ones = word.partition("十")
            return _ZH_DIGITS.get(tens, 1) * 10 + _ZH_DIGITS.get(ones, 0)
        return _ZH_DIGITS[word] if len(word) == 1 else None
    return None


def _distance(match: re.Match) -> str | None:
    value = _number(match.group(1))
    if value is None:
        return None
    unit = match.group(2).lower()
    shown = f"{value:g}"
    if unit.startswith("car") or "车身" in unit:
        return f"{shown} car length" + ("" if value == 1 else "s")
    return f"{shown} meters"


_DETERMINER_EN = re.compile(
    r"\b(?:a|an|the|some|many|several|few|other|two|three|four|five|one|any|no|\d+|a few|a lot of|lots of)\s+$",
    re.IGNORECASE,
)


def _read_clause(kind: str, clause: str, offset: int, language: str, where: re.Match) -> Fact:
    """A road user's fact from the clause that names it: side, distance, speed, approaching. Its
    quote is the noun phrase with what the fact says of it (the negation, side, distance, speed, the
    word "approaching"), not the whole clause: every attribute is read from the quote."""
    en = language == "en"
    side = (_SIDE_EN if en else _SIDE_ZH).search(clause)
    distance = (_DISTANCE_EN if en else _DISTANCE_ZH).search(clause)
    speed = (_SPEED_EN if en else _SPEED_ZH).search(clause)
    before = clause[: where.start()]
    negation = (_NEGATED_EN if en else _NEGATED_ZH).search(before)
    negated = bool(negation)
    limit = (_LIMIT_EN if en else _LIMIT_ZH).search(clause)
    approach = None if negated else (_APPROACH_EN if en else _APPROACH_ZH).search(clause)
    distance = None if negated or not distance or _distance(distance) is None else distance
    speed = None if negated or not speed or limit else speed
    side = None if negated else side
    side_word = None
    if side:
        found = next(g for g in side.groups() if g)
        side_word = found.lower() if en else _SIDES_ZH[found]
    used = [m for m in (negation, side, distance, speed, approach) if m]
    start = min([where.start(), *(m.start() for m in used)])
    end = max([where.end(), *(m.end() for m in used)])
    if en and not negation and (det := _DETERMINER_EN.search(clause[:start])):
        start = det.start()
    quote = clause[start:end]
    return Fact(
        kind=kind,
        quote=quote,
        start=offset + start,
        end=offset + end,
        side=side_word,
        distance=_distance(distance) if distance else None,
        speed=int(speed.group(1)) if speed else None,
        negated=negated,
        noun=where.group(0).lower(),
        approaching=bool(approach),
    )


def _clauses(text: str, language: str):
    for match in (_CLAUSE_EN if language == "en" else _CLAUSE_ZH).finditer(text):
        if match.group(0).strip():
            yield match.group(0), match.start()


def _user_facts(clause: str, offset: int, language: str, watched_before: bool = False) -> list[Fact]:
    """The road users ``clause`` states; ``watched_before``: the clause only continues a list the
    clause before it watches for ("…, checking the following vehicles, and then the oncoming traffic")."""
    found: list[Fact] = []
    taken: list[tuple[int, int]] = []
    flags = re.IGNORECASE if language == "en" else 0
    continues = (_CONTINUES_EN if language == "en" else _CONTINUES_ZH).match(clause) and not (
        language == "en" and _OWN_VERB_EN.search(clause)
    )
    for kind, pattern in _USERS_EN if language == "en" else _USERS_ZH:
        bounded = rf"\b(?:{pattern})\b" if language == "en" else pattern
        for where in re.finditer(bounded, clause, flags):
            if any(where.start() < e and s < where.end() for s, e in taken):
                continue
            taken.append((where.start(), where.end()))
            if (watched_before and continues) or (_WATCHED_EN if language == "en" else _WATCHED_ZH).search(
                clause[: where.start()]
            ):
                continue
            if not any(f.kind == kind for f in found):
                found.append(_read_clause(kind, clause, offset, language, where))
    return found


def _watches(clause: str, language: str) -> bool:
    """Whether ``clause`` ends watching for something: the next clause may continue its list."""
    return bool((_WATCHED_EN if language == "en" else _WATCHED_ZH).search(clause))


#: a position after a light that makes it another approach's light ("a red light to the left")
_LIGHT_ASIDE_EN = re.compile(
    r"\s*(?:(?:to|on|at) (?:the|my|our) (?:left|right)(?:-hand)?(?: side)?|(?:for|of) (?:the )?(?:other|opposite|cross|"
    r"oncoming|left|right)\b|(?:across|opposite)\b)",
    re.IGNORECASE,
)


def _clause_fact(kind: str, match: re.Match, offset: int, **values) -> Fact:
    """A light, lane or limit fact: its quote is the words that state it ("red light")."""
    return Fact(kind=kind, quote=match.group(0), start=offset + match.start(), end=offset + match.end(), **values)


def _scene_facts(clause: str, offset: int, language: str) -> list[Fact]:
    en = language == "en"
    facts: list[Fact] = []
    light = (_LIGHT_EN if en else _LIGHT_ZH).search(clause)
    watched = (_WATCHED_EN if en else _WATCHED_ZH).search(clause[: light.start()]) if light else None
    several = len({m.group(0) for m in re.finditer(r"red|green|yellow|amber|红|绿|黄", clause, re.I)}) > 1
    # "a red light to the left" while turning right: another road's light, not the agent's own
    aside = bool(en and light and _LIGHT_ASIDE_EN.match(clause, light.end()))
    if light and not watched and not several and not aside:
        colour = next((g for g in light.groups() if g), None)
        colour = _COLOURS.get(colour.lower() if en and colour else colour, colour.lower() if colour else None)
        facts.append(_clause_fact("light", light, offset, colour=colour))
    if no_lane := (_NO_LANE_EN if en else _NO_LANE_ZH).search(clause):
        facts.append(_clause_fact("lane_change", no_lane, offset, possible=False))
    elif en and (gap := _GAP_EN.search(clause)):
        side = gap.group(1).lower()
        facts.append(
            _clause_fact("lane_change", gap, offset, possible=True, side=side if side in ("left", "right") else None)
        )
    limit = (_LIMIT_EN if en else _LIMIT_ZH).search(clause)
    if limit:
        facts.append(_clause_fact("speed_limit", limit, offset, speed=int(limit.group(1))))
    return facts


def manoeuvre(condition: str | None, text: str, language: str) -> Fact:
    """The agent car's manoeuvre: from the condition; a turn's side from the text when it names one."""
    turn = (_TURN_EN if language == "en" else _TURN_ZH).search(text) if condition in ("turning", None) else None
    if turn:
        side = next(g for g in turn.groups() if g)
        side = side.lower() if language == "en" else _SIDES_ZH[side]
        return Fact("manoeuvre", turn.group(0), turn.start(), turn.end(), side=side)
    return Fact("manoeuvre", condition or "", 0, 0, source="condition")


def extract_facts(
    text: str, language: str, condition: str | None, spans: list[tuple[int, int]] | None = None
) -> list[Fact]:
    """The facts ``text`` states, in text order, the manoeuvre first. With ``spans``, only facts
    whose clause lies inside one of them (the sentences the Situation may draw on)."""
    facts = [manoeuvre(condition, text, language)]
    watched, last_end = False, -1
    for clause, offset in _clauses(text, language):
        # a list goes on past a comma, not past the end of a sentence
        joined = last_end >= 0 and text[last_end : last_end + 1] in ",，、"
        watched_before, watched, last_end = watched and joined, _watches(clause, language), offset + len(clause)
        if spans is not None and not any(s <= offset and offset + len(clause) <= e for s, e in spans):
            continue
        facts.extend(_user_facts(clause, offset, language, watched_before))
        facts.extend(_scene_facts(clause, offset, language))
    return facts


def _states_user(fact: Fact, quote: str, en: bool) -> list[str]:
    """What of a road user's fact its quote does not state."""
    missing = []
    table = dict(_USERS_EN if en else _USERS_ZH)
    if not re.search(table[fact.kind], quote, re.IGNORECASE):
        missing.append(f"no {fact.kind.replace('_', ' ')} in {quote!r}")
    negation = _NEGATION_EN + r"\b" if en else _NEGATION_ZH
    if fact.negated and not re.search(negation, quote, re.IGNORECASE):
        missing.append(f"no negation in {quote!r}")
    if fact.noun and fact.noun not in quote.lower():
        missing.append(f"{fact.noun!r} is not in {quote!r}")
    if fact.approaching and not (_APPROACH_EN if en else _APPROACH_ZH).search(quote):
        missing.append(f"'approaching' is not in {quote!r}")
    return missing


def _states(fact: Fact, quote: str, language: str) -> list[str]:
    """What of ``fact`` its quote does not state (an empty list: all of it)."""
    en = language == "en"
    missing = []
    if fact.kind in dict(_USERS_EN):
        missing.extend(_states_user(fact, quote, en))
    if fact.side:
        sides = _SIDE_EN if en else _SIDE_ZH
        said = {(next(g for g in m.groups() if g)).lower() for m in sides.finditer(quote)}
        said |= {_SIDES_ZH.get(s, s) for s in list(said)}
        if fact.kind in ("manoeuvre", "lane_change"):
            said |= {m.lower() if en else _SIDES_ZH.get(m, m) for m in re.findall(r"left|right|左|右", quote, re.I)}
        if fact.side not in said:
            missing.append(f"side {fact.side!r} not in {quote!r}")
    if fact.distance:
        value = fact.distance.split()[0]
        found = [_distance(m) for m in (_DISTANCE_EN if en else _DISTANCE_ZH).finditer(quote)]
        if fact.distance not in found:
            missing.append(f"distance {fact.distance!r} (value {value}) not in {quote!r}")
    if fact.speed is not None:
        pattern = (_LIMIT_EN if en else _LIMIT_ZH) if fact.kind == "speed_limit" else (_SPEED_EN if en else _SPEED_ZH)
        if str(fact.speed) not in {m.group(1) for m in pattern.finditer(quote)}:
            missing.append(f"speed {fact.speed} not in {quote!r}")
    if fact.colour:
        words = {"red": "red|红", "green": "green|绿", "yellow": "yellow|amber|黄"}[fact.colour]
        if not re.search(words, quote, re.IGNORECASE):
            missing.append(f"colour {fact.colour!r} not in {quote!r}")
    if fact.kind == "light" and not (_LIGHT_EN if en else _LIGHT_ZH).search(quote):
        missing.append(f"no traffic light in {quote!r}")
    if fact.kind == "lane_change" and fact.possible is False and not (_NO_LANE_EN if en else _NO_LANE_ZH).search(quote):
        missing.append(f"the lane change is not said impossible in {quote!r}")
    return missing


def check_facts(rendered_facts, source_text: str, condition: str | None, language: str | None = None) -> list[str]:
    """The problems of facts meant for a Situation, checked against the text they claim to come
    from: each quote must be ``source_text[start:end]`` (or, with no span, occur in it) and state
    every attribute of its fact; a manoeuvre must be the condition's, or a turn the text names.
    ``rendered_facts`` are :class:`Fact` objects or dicts of their fields. An empty list: none."""
    language = language or ("zh" if re.search(r"[\u4e00-\u9fff]", source_text) else "en")
    problems = []
    for index, given in enumerate(rendered_facts, 1):
        fact = given if isinstance(given, Fact) else Fact(**{k: v for k, v in given.items() if k != "extra"})
        name = f"fact {index} ({fact.kind})"
        if fact.kind == "manoeuvre" and fact.source == "condition":
            if fact.quote != (condition or ""):
                problems.append(f"{name}: manoeuvre of condition {fact.quote!r}, the unit's is {condition!r}")
            continue
        if fact.kind not in {*dict(_USERS_EN), "manoeuvre", "light", "lane_change", "speed_limit"}:
            problems.append(f"{name}: unknown kind")
            continue
        start, end = fact.start, fact.end
        if source_text[start:end] != fact.quote:
            start = source_text.find(fact.quote) if fact.quote else -1
            if start < 0:
                problems.append(f"{name}: {fact.quote!r} is not in the source")
                continue
        problems.extend(f"{name}: {m}" for m in _states(fact, fact.quote, language))
    return problems
