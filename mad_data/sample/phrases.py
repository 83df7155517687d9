"""The phrase tables of the synthetic interviews, as data: ``phrases.json`` beside this module.

Every phrase is a pair (English, Chinese). The file is read once, on first use (:func:`phrases`),
so importing the sample package reads nothing. The order of every list is part of the sample:
the interview generator draws from the lists by position, so reordering them changes the bytes
of the transcripts.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

PHRASES_FILE = "phrases.json"

Bi = tuple[str, str]  # (English, Chinese)


@dataclass(frozen=True)
class Scenario:
    """One kind of decision process at a condition: the wordings to draw a unit from."""

    style: str  # "risky", "cautious" or "neutral"
    action: str
    heading: Bi
    situations: tuple[Bi, ...]
    reasons: tuple[Bi, ...]
    acts: tuple[Bi, ...] = ()  # scenario-specific action sentences; default: the action bank


@dataclass(frozen=True)
class Phrases:
    action_sentences: dict[str, tuple[Bi, ...]]
    #: extra action sentences that carry a style's tone, used beside the neutral ones above
    styled_action_sentences: dict[tuple[str, str], tuple[Bi, ...]]
    #: condition key → its scenarios
    scenarios: dict[str, tuple[Scenario, ...]]
    lead_ins: tuple[Bi, ...]
    questions: tuple[Bi, ...]  # with {en} / {zh} for the condition's name
    acks: tuple[Bi, ...]
    follow_ups: tuple[Bi, ...]
    #: small-talk exchanges: interviewer and driver lines alternating, the interviewer first
    mic_checks: tuple[tuple[Bi, ...], ...]
    consents: tuple[tuple[Bi, ...], ...]
    plans: tuple[tuple[Bi, ...], ...]
    self_questions: tuple[Bi, ...]
    #: claimed style → how the driver describes their own driving
    self_answers: dict[str, tuple[Bi, ...]]
    professional_note: Bi
    closings: tuple[tuple[Bi, ...], ...]
    titles: tuple[str, ...]
    bilingual_titles: tuple[str, ...]
    keywords: tuple[str, ...]


def _pairs(rows: list) -> tuple[Bi, ...]:
    return tuple((en, zh) for en, zh in rows)


def _exchanges(rows: list) -> tuple[tuple[Bi, ...], ...]:
    return tuple(_pairs(lines) for lines in rows)


def _scenario(row: dict) -> Scenario:
    en, zh = row["heading"]
    return Scenario(
        row["style"],
        row["action"],
        (en, zh),
        _pairs(row["situations"]),
        _pairs(row["reasons"]),
        _pairs(row.get("acts", [])),
    )


@cache
def phrases() -> Phrases:
    """The phrase tables, read from the package's ``phrases.json`` on first use."""
    data = json.loads(resources.files("mad_data.sample").joinpath(PHRASES_FILE).read_text(encoding="utf-8"))
    en, zh = data["professional_note"]
    return Phrases(
        action_sentences={action: _pairs(rows) for action, rows in data["action_sentences"].items()},
        styled_action_sentences={
            (style, action): _pairs(rows)
            for style, actions in data["styled_action_sentences"].items()
            for action, rows in actions.items()
        },
        scenarios={condition: tuple(_scenario(row) for row in rows) for condition, rows in data["scenarios"].items()},
        lead_ins=_pairs(data["lead_ins"]),
        questions=_pairs(data["questions"]),
        acks=_pairs(data["acks"]),
        follow_ups=_pairs(data["follow_ups"]),
        mic_checks=_exchanges(data["mic_checks"]),
        consents=_exchanges(data["consents"]),
        plans=_exchanges(data["plans"]),
        self_questions=_pairs(data["self_questions"]),
        self_answers={claims: _pairs(rows) for claims, rows in data["self_answers"].items()},
        professional_note=(en, zh),
        closings=_exchanges(data["closings"]),
        titles=tuple(data["titles"]),
        bilingual_titles=tuple(data["bilingual_titles"]),
        keywords=tuple(data["keywords"]),
    )
