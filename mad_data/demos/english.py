"""English clause structure around a cue, beyond the lexicon's clause patterns.

Kept apart from :mod:`mad_data.demos.clauses` (negation, 'should … but', Chinese words) so that
the English rules can be read and changed on their own. Each function takes the lower-cased text
(apostrophes as ``'``) and a cue's offsets:

- :func:`purpose`: the cue is the verb of an infinitive of purpose (``I slow down to let them pass
  first``, ``managing speed to give way``): what the act is for, not a second act;
- :func:`question`: the cue's sentence is a question (``How about overtaking?``);
- :func:`contrast`: the cue follows ``but today`` / ``but this time``: what the driver did, against
  the habit or the hypothetical before it;
- :func:`reweigh`: after all hits are weighted, the structure of each sentence: a cue in the
  condition or the time clause of a sentence whose main clause only looks (``if I brake hard, I
  will subconsciously check``, ``before making a turn, I check the mirrors``) sets the scene for a
  check; the second of two alternatives (``I either drive over them or slow down``) is not the
  habit the driver states first, nor is the branch of a second ``if`` sentence after a first
  ``if`` sentence with another act.
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import TYPE_CHECKING

from mad_data.demos.hits import Hit
from mad_data.demos.lexicon import ACTIONS, lexicon

if TYPE_CHECKING:
    from mad_data.core.options.demos import DemosSection

#: verbs, adjectives and nouns whose ``to`` infinitive is the act itself (``I try to slow down``,
#: ``it is better to wait``, ``my intention to overtake``), not its purpose
_CATENATIVE = frozenset(
    """want wants wanted need needs needed have has had having try tries tried trying going gonna used
    start starts started begin begins began decide decides decided choose chooses chose opt opts opted
    tend tends tended like likes liked prefer prefers preferred able unable seem seems seemed plan plans
    planned intend intends intended remember manage managed learn learned learnt ought got supposed meant
    afraid ready about important better best necessary easier easy harder hard difficult good okay ok fine
    wise safer crucial essential continue continues continued forced allowed required expected habit
    inclined would rather sure careful aim aims aimed aiming attempt attempts attempted strive enough
    intention intentions intend need chance opportunity decision tendency way""".split()
)
#: an object before ``to`` makes it someone else's act (``told me to stay``, ``for them to pass``)
_OBJECTS = frozenset("me him her them us you it".split())
_BEFORE_TO = re.compile(r"(?:^|\b)([a-z']+) to $")
_CONTRAST = re.compile(r"\bbut,? (?:today|this time|that time|that day|on that day|here|in this case)\b")
#: a clause that sets the time or the condition of its sentence's main clause
_SCENE = re.compile(r"\b(?:if|when(?:ever)?|before|while|after|once|until|as soon as|in case)\b")
_ALTERNATIVE = re.compile(r"\bor\b")


def _sentence(text: str, position: int) -> tuple[int, int]:
    sentence_end = lexicon().patterns["sentence_end"]["en"]
    start = 0
    for match in sentence_end.finditer(text, 0, position):
        start = match.end()
    end = sentence_end.search(text, position)
    return start, end.end() if end else len(text)


def purpose(text: str, start: int, clause_start: int) -> bool:
    """Whether the cue at ``start`` is the verb of an infinitive of purpose."""
    match = _BEFORE_TO.search(text, clause_start, start)
    if not match or match.end() != start:
        return False
    word = match.group(1)
    return word not in _CATENATIVE and word not in _OBJECTS and not word.endswith("n't")


def question(text: str, start: int) -> bool:
    """Whether the cue's sentence is a question."""
    _, end = _sentence(text, start)
    return text[end - 1 : end] == "?"


def contrast(text: str, start: int) -> bool:
    """Whether the cue follows a ``but today`` of its sentence."""
    sentence_start, _ = _sentence(text, start)
    return bool(_CONTRAST.search(text, sentence_start, start))


def _clause_bounds(text: str, position: int) -> tuple[int, int]:
    clause = lexicon().patterns["clause"]["en"]
    start = 0
    for match in clause.finditer(text, 0, position):
        start = match.end()
    end = clause.search(text, position)
    return start, end.start() if end else len(text)


def reweigh(hits: list[Hit], text: str, options: DemosSection) -> list[Hit]:
    """The English hits of ``text`` with the sentence-level structure applied (see the module)."""
    english = [h for h in hits if h.language == "en"]
    out = []
    for hit in hits:
        if hit.language != "en" or hit.label not in ACTIONS or hit.weight <= 0:
            out.append(hit)
            continue
        sentence_start, sentence_end = _sentence(text, hit.start)
        clause_start, clause_end = _clause_bounds(text, hit.start)
        same = [h for h in english if sentence_start <= h.start < sentence_end and h is not hit]
        later = [h for h in same if h.start >= clause_end]
        if (
            _SCENE.search(text, clause_start, hit.start)
            and any(h.label == "observe" for h in later)
            and not any(h.label in ACTIONS and h.weight > 0 for h in later)
        ):
            weight = hit.weight * options.other_subject_weight
            out.append(replace(hit, weight=weight, habit=weight, note="the condition of a check"))
            continue
        if _conditional_sentence(hit, text) and _later_branch(hit, [h for h in out if h.language == "en"], text):
            weight = hit.weight * options.motive_weight
            out.append(replace(hit, weight=weight, habit=weight, note="a later branch"))
            continue
        earlier = [
            h for h in same if h.label in ACTIONS and h.label != hit.label and h.weight > 0 and h.end <= hit.start
        ]
        if earlier and hit.start - earlier[-1].end <= 40 and _ALTERNATIVE.search(text, earlier[-1].end, hit.start):
            weight = hit.weight * options.motive_weight
            out.append(replace(hit, weight=weight, habit=weight, note="an alternative"))
            continue
        out.append(hit)
    return out


def _later_branch(hit: Hit, english: list[Hit], text: str) -> bool:
    """Whether an earlier sentence states another action under its own condition (``if they
    don't move, I would go. If they keep walking, I would stop.``): the first branch is the habit."""
    sentence_start, _ = _sentence(text, hit.start)
    return any(
        h.end <= sentence_start
        and h.label in ACTIONS
        and h.label != hit.label
        and h.weight > 0
        and set(filter(None, h.note.split(", "))) <= _STATED
        and _conditional_sentence(h, text)
        for h in english
    )


#: the notes of a cue that is still the driver's own act (not a motive, another road user's, …)
_STATED = {"conditional", "hedged", "conclusion"}
_IF = re.compile(r"\b(?:if|unless|when(?:ever)?)\b")


def _conditional_sentence(hit: Hit, text: str) -> bool:
    """Whether the hit's sentence opens with a condition before it (``If they keep walking, I would stop``)."""
    sentence_start, _ = _sentence(text, hit.start)
    return bool(_IF.search(text, sentence_start, hit.start))
