"""Synthetic post-drive interview transcripts for the sample study.

After the drive, each sample driver "watches" the replayed video with an interviewer, who stops
at each of the seven driving conditions (:data:`CONDITIONS`, always in that order) and asks what
the driver saw, thought and did. The driver answers with one to four decision processes per
condition, each a situation, the reasoning and an action that maps onto one of the framework's
atomic actions. Every phrase was written for this sample (the tables are data, ``phrases.json``,
read by :mod:`mad_data.sample.phrases`); nothing is taken from the real study.

Output is deterministic: everything random comes from ``random.Random(f"{seed}:{driver_id}")``.

File format (one UTF-8 file ``<driver_id>.txt`` per driver, ``\\n`` line ends, final newline)
--------------------------------------------------------------------------------------------

Header, blocks separated by one blank line::

    **<title>:**                                  e.g. **Interview Transcript:**
    **<Month> <d>, 2024, <h>:<mm> AM|PM | 1 hour <m> minutes <s> second(s)**
    **Keywords:**
    <keyword>, <keyword>, ...                     (English, on the next line)
    **Transcript:**

The date comes from the driver index (two drivers per weekday from Mon 3 June 2024, D01/D02 on
the first day); the duration lies in [1 h 30 min, 2 h).

Turns follow, separated by exactly one blank line; a turn never contains a blank line. One file
uses one marker style throughout:

* ``own-line``: a line ``**Speaker N:**`` alone, the turn's text on the following line(s);
* ``inline``: ``Speaker N: <first line of text>``, further lines of the turn follow unmarked.

A turn runs from its marker to the next marker (or end of file). ``N`` is 1 or 2. The interviewer
is the speaker asking the questions; per file it is Speaker 1 or Speaker 2, the driver is the
other. Order of turns: small talk (microphone check, consent, what will happen, how the driver
describes their own driving), then for each condition in order: one interviewer question turn,
one driver answer turn, optionally a follow-up question and a one-unit driver answer; finally a
closing exchange.

Every condition question names its condition with the English name from :data:`CONDITIONS`
verbatim (lower case), and in bilingual files the Chinese line names it with the Chinese name.
The question turn is the first interviewer turn after the previous condition's answers that
contains a condition name; follow-up questions never name another condition.

Decision processes inside one driver answer turn are separated in one of these ways:

* ``slashes``: all units on one line, joined by `` // ``;
* ``dot`` / ``paren`` / ``fullwidth``: one unit per line, prefixed ``1. ``, ``1) `` or ``1）``
  (no space after the full-width parenthesis);
* ``heading``: one unit per line, each starting with a short ``【heading】`` (no space after);
* ``lines``: one unit per line, no marker.

A one-unit answer is a single plain line (or, in the ``heading`` style, one ``【heading】`` line).
Follow-up answers are always a single plain unit. English-only files use only ``slashes``,
``dot``, ``paren`` and ``lines`` and contain no CJK characters at all (no full-width punctuation
either). Answer turns hold nothing but the decision processes and their separators.

Bilingual files: drivers in :data:`BILINGUAL_DRIVERS` (D02, D05, ..., D23) are interviewed in
Mandarin. In their files *every* turn, the interviewer's included, is written in Chinese and each
Chinese line is immediately followed by one line ``English Translation: <English of that line>``
(:data:`TRANSLATION_PREFIX`). Separators, numbering and 【heading】 brackets are identical in the
Chinese line and its translation, so units align one to one. Strip the prefix lines to get the
Chinese text; keep only them (prefix removed) to get the English text.

How the wording follows the roster: ``driver.drives`` picks the decision processes (risky drivers
speed up for lights, take small gaps, overtake slow cars, don't wait; cautious drivers slow
early, wait for pedestrians, keep their distance, give way, check mirrors twice; ``"none"`` draws
a mostly neutral mix). ``driver.claims`` only colours how the driver describes themself in the
small talk, so a driver who claims a style their driving lacks says so but drives neutrally.
"""

from __future__ import annotations

import datetime as _dt
import pathlib
import random
from dataclasses import dataclass

from mad_data.core.records import Action
from mad_data.sample.phrases import Bi, Scenario, phrases
from mad_data.sample.roster import SampleDriver

__all__ = [
    "BILINGUAL_DRIVERS",
    "CONDITIONS",
    "TRANSLATION_PREFIX",
    "render_interview",
    "write_interviews",
]

#: (key, English name, Chinese name) of the seven interview conditions, in interview order
CONDITIONS: tuple[tuple[str, str, str], ...] = (
    ("turning", "turning", "转弯"),
    ("entering_main_road", "entering the main road", "驶入主路"),
    ("steady_straight", "driving straight at a steady speed", "直行匀速"),
    ("straight_accelerating", "accelerating on a straight road", "直行加速"),
    ("lane_change_overtake", "changing lanes to overtake", "变道超车"),
    ("u_turn", "making a U-turn", "掉头"),
    ("crossing_intersection", "crossing an intersection", "通过路口"),
)

#: drivers interviewed in Mandarin: every third driver starting at D02
BILINGUAL_DRIVERS = frozenset(f"D{n:02d}" for n in range(2, 25, 3))

TRANSLATION_PREFIX = "English Translation: "

ACTIONS = tuple(action.value for action in Action)  # the framework's order


@dataclass(frozen=True)
class _Unit:
    """One decision process as written into a transcript (kept for tests and parsers)."""

    condition: str
    style: str
    action: str
    heading: Bi
    en: str
    zh: str


_MONTHS = (
    "January",
    "February",
    "March",
    "April",
    "May",
    "June",
    "July",
    "August",
    "September",
    "October",
    "November",
    "December",
)

_SEPARATORS_EN = ("slashes", "dot", "paren", "lines")
_SEPARATORS_ZH = _SEPARATORS_EN + ("fullwidth", "heading")

#: driven style → (scenario pool, weight); the first pool is the style's own
_STYLE_POOLS = {
    "risky": (("risky", 0.75), ("neutral", 0.25)),
    "cautious": (("cautious", 0.75), ("neutral", 0.25)),
    "none": (("neutral", 0.55), ("risky", 0.225), ("cautious", 0.225)),
}


# ---------------------------------------------------------------------------------------------
# Building an interview
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Interview:
    header: tuple[str, ...]
    turns: tuple[tuple[str, tuple[Bi, ...]], ...]  # ("I" | "D", lines)
    units: tuple[_Unit, ...]
    marker: str  # "own-line" | "inline"
    interviewer: int
    bilingual: bool


def _index(driver_id: str) -> int:
    if len(driver_id) < 2 or not driver_id[1:].isdigit():
        raise ValueError(f"driver id {driver_id!r} is not of the form D<number>")
    return int(driver_id[1:])


def _session_start(index: int, rng: random.Random) -> _dt.datetime:
    """Two interviews per weekday from Monday 3 June 2024; morning for odd ids, afternoon even."""
    day = _dt.date(2024, 6, 3)
    for _ in range((index - 1) // 2):
        day += _dt.timedelta(days=1)
        while day.weekday() >= 5:
            day += _dt.timedelta(days=1)
    hour = 9 if index % 2 else 14
    return _dt.datetime(day.year, day.month, day.day, hour, rng.randrange(0, 50))


def _date_line(start: _dt.datetime, seconds: int) -> str:
    hour12 = start.hour % 12 or 12
    half = "AM" if start.hour < 12 else "PM"
    minutes, secs = divmod(seconds - 3600, 60)
    duration = f"1 hour {minutes} minute{'s' if minutes != 1 else ''} {secs} second{'s' if secs != 1 else ''}"
    when = f"{_MONTHS[start.month - 1]} {start.day}, {start.year}, {hour12}:{start.minute:02d} {half}"
    return f"**{when} | {duration}**"


def _lower_first(sentence: str) -> str:
    if sentence.startswith(("I ", "I'", "U-")):
        return sentence
    return sentence[:1].lower() + sentence[1:]


def _weighted(rng: random.Random, options):
    total = sum(w for _, w in options)
    x = rng.random() * total
    for value, weight in options:
        x -= weight
        if x < 0:
            return value
    return options[-1][0]


def _realise(condition: str, sc: Scenario, rng: random.Random) -> _Unit:
    table = phrases()
    sit_en, sit_zh = rng.choice(sc.situations)
    why_en, why_zh = rng.choice(sc.reasons)
    acts = sc.acts or (table.action_sentences[sc.action] + table.styled_action_sentences.get((sc.style, sc.action), ()))
    act_en, act_zh = rng.choice(acts)
    if rng.random() < 0.3:
        lead_en, lead_zh = rng.choice(table.lead_ins)
        sit_en, sit_zh = lead_en + _lower_first(sit_en), lead_zh + sit_zh
    return _Unit(condition, sc.style, sc.action, sc.heading, f"{sit_en} {why_en} {act_en}", f"{sit_zh}{why_zh}{act_zh}")


def _draw(condition: str, drives: str, count: int, rng: random.Random) -> list[_Unit]:
    pools = _STYLE_POOLS[drives]
    allowed = {style for style, _ in pools}
    unused = [sc for sc in phrases().scenarios[condition] if sc.style in allowed]
    units = []
    for n in range(count):
        # a labelled driver's first decision process at each condition shows their style
        style = pools[0][0] if n == 0 and drives != "none" else _weighted(rng, pools)
        choices = [sc for sc in unused if sc.style == style] or unused
        sc = rng.choice(choices)
        unused.remove(sc)
        units.append(_realise(condition, sc, rng))
    return units


def _answer_lines(units: list[_Unit], separator: str) -> tuple[Bi, ...]:
    if separator == "heading":
        return tuple((f"【{u.heading[0]}】{u.en}", f"【{u.heading[1]}】{u.zh}") for u in units)
    if len(units) == 1:
        return ((units[0].en, units[0].zh),)
    if separator == "slashes":
        return ((" // ".join(u.en for u in units), " // ".join(u.zh for u in units)),)
    if separator == "lines":
        return tuple((u.en, u.zh) for u in units)
    fmt = {"dot": "{}. ", "paren": "{}) ", "fullwidth": "{}）"}[separator]
    return tuple((fmt.format(i) + u.en, fmt.format(i) + u.zh) for i, u in enumerate(units, 1))


def _header(bilingual: bool, index: int, rng: random.Random) -> tuple[str, ...]:
    table = phrases()
    start = _session_start(index, rng)
    seconds = rng.randrange(90 * 60, 120 * 60)
    keywords = sorted(rng.sample(range(len(table.keywords)), rng.randint(10, 14)))
    return (
        rng.choice(table.bilingual_titles if bilingual else table.titles),
        _date_line(start, seconds),
        "**Keywords:**\n"
        + ", ".join(table.keywords[k].capitalize() if n == 0 else table.keywords[k] for n, k in enumerate(keywords)),
        "**Transcript:**",
    )


def _exchange(lines: tuple[Bi, ...]) -> list[tuple[str, tuple[Bi, ...]]]:
    """Turns of a small-talk exchange: the interviewer and the driver alternating."""
    return [("I" if n % 2 == 0 else "D", (line,)) for n, line in enumerate(lines)]


def _small_talk(driver: SampleDriver, rng: random.Random) -> list[tuple[str, tuple[Bi, ...]]]:
    """Microphone check, consent, the plan of the session, and how the driver sees their driving."""
    table = phrases()
    turns = _exchange(rng.choice(table.mic_checks))
    turns += _exchange(rng.choice(table.consents))
    turns += _exchange(rng.choice(table.plans))
    self_en, self_zh = rng.choice(table.self_answers[driver.claims])
    if driver.group == "professional" and rng.random() < 0.7:
        self_en, self_zh = self_en + table.professional_note[0], self_zh + table.professional_note[1]
    return turns + _exchange((rng.choice(table.self_questions), (self_en, self_zh)))


def _build(driver: SampleDriver, seed: int) -> _Interview:
    table = phrases()
    if driver.drives not in _STYLE_POOLS or driver.claims not in table.self_answers:
        raise ValueError(f"{driver.driver_id}: unknown style drives={driver.drives!r} claims={driver.claims!r}")
    rng = random.Random(f"{seed}:{driver.driver_id}")
    index = _index(driver.driver_id)
    bilingual = driver.driver_id in BILINGUAL_DRIVERS
    marker = rng.choice(("own-line", "inline"))
    interviewer = rng.choice((1, 2))
    separators = _SEPARATORS_ZH if bilingual else _SEPARATORS_EN
    preferred = rng.choice(separators)
    header = _header(bilingual, index, rng)
    turns = _small_talk(driver, rng)

    all_units: list[_Unit] = []
    for n, (key, name_en, name_zh) in enumerate(CONDITIONS):
        main = _weighted(rng, ((1, 0.5), (2, 0.35), (3, 0.12), (4, 0.03)))
        follow = main < 4 and rng.random() < 0.18
        units = _draw(key, driver.drives, main + follow, rng)
        all_units.extend(units)
        q_en, q_zh = rng.choice(table.questions)
        q_en, q_zh = q_en.format(en=name_en), q_zh.format(zh=name_zh)
        if n and rng.random() < 0.4:
            ack_en, ack_zh = rng.choice(table.acks)
            q_en, q_zh = ack_en + q_en, ack_zh + q_zh
        separator = preferred if rng.random() < 0.6 else rng.choice(separators)
        turns.append(("I", ((q_en, q_zh),)))
        turns.append(("D", _answer_lines(units[:main], separator)))
        if follow:
            turns.append(("I", (rng.choice(table.follow_ups),)))
            turns.append(("D", ((units[-1].en, units[-1].zh),)))
    turns += _exchange(rng.choice(table.closings))

    return _Interview(header, tuple(turns), tuple(all_units), marker, interviewer, bilingual)


def _format(interview: _Interview) -> str:
    blocks = list(interview.header)
    for role, lines in interview.turns:
        speaker = interview.interviewer if role == "I" else 3 - interview.interviewer
        text: list[str] = []
        for en, zh in lines:
            if interview.bilingual:
                text += [zh, TRANSLATION_PREFIX + en]
            else:
                text.append(en)
        if interview.marker == "own-line":
            blocks.append(f"**Speaker {speaker}:**\n" + "\n".join(text))
        else:
            blocks.append(f"Speaker {speaker}: " + "\n".join(text))
    return "\n\n".join(blocks) + "\n"


def render_interview(driver: SampleDriver, seed: int) -> str:
    """The whole transcript of ``driver``'s interview; identical for identical (driver, seed)."""
    return _format(_build(driver, seed))


def write_interviews(folder: pathlib.Path, drivers: list[SampleDriver], seed: int = 20240624) -> list[str]:
    """Write ``folder/<driver_id>.txt`` for every driver; return the file names, sorted."""
    folder = pathlib.Path(folder)
    ids = [d.driver_id for d in drivers]
    if len(set(ids)) != len(ids):
        raise ValueError("duplicate driver ids: " + ", ".join(sorted({i for i in ids if ids.count(i) > 1})))
    texts = {f"{d.driver_id}.txt": render_interview(d, seed) for d in drivers}
    folder.mkdir(parents=True, exist_ok=True)
    for name in sorted(texts):
        (folder / name).write_text(texts[name], encoding="utf-8", newline="\n")
    return sorted(texts)


def __getattr__(name: str):
    # the drivers' self-descriptions under the name the tests read them by; the table itself is
    # data (phrases.json), read on first use
    if name == "_SELF_ANSWERS":
        return phrases().self_answers
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
