"""The road user a Reasoning's pronoun stands for: "They were far enough away" → "The pedestrians were …".

A sentence the Reasoning takes may open with a pronoun whose referent the driver named in the
sentence before, which went to the Situation. :func:`referent` puts the pronoun as the road user
the Situation names (:mod:`mad_data.demos.facts`), so the sentence stands alone; a pronoun that
stands for nothing stated is left, and the sentence cannot open a Reasoning.
"""

from __future__ import annotations

import re

from mad_data.demos.facts import Fact

#: "It" that judges the case, not a thing named before: "It wasn't worth the risk", "It was safe to go"
EVALUATIVE = (
    r"(?:'s|’s| is| was| isn't| wasn't| isn’t| wasn’t| is not| was not| would be| would not be| seemed| seems| felt"
    r"| looked)(?: \w+){0,2}? (?:worth|safe|safer|unsafe|risky|dangerous|better|best|fine|ok|okay|important|"
    r"necessary|needed|wise|sensible|pointless|no use|no point|not a problem|a risk|too risky|easy|easier|hard|"
    r"harder|possible|impossible|quicker|enough time|too late|too early|clear)\b"
)
#: a pronoun opening a sentence, after a connective that may go ("So they were …")
_PRONOUN_EN = re.compile(
    r"^((?:so|and|but|then|also|still|however|besides),?\s+)?(they|their|it|its|he|she|his|her)\b", re.IGNORECASE
)
#: a subject "it" / "they" after the driver's "I" / "we" in the same sentence (group 2, as above)
_INNER_SUBJECT_EN = re.compile(
    r"\b(?:I|[Ww]e)\b[^.;]*?\b()(it|they)(?= (?:did|does|do|was|were|is|are|had|has|moved|went|came|stopped|"
    r"started|slowed|passed|pulled)\b)"
)
#: a road user named between a referent and its pronoun makes the pronoun ambiguous
_ANY_USER_EN = re.compile(
    r"\b(?:pedestrians?|people|walkers?|kids|children|cars?|vehicles?|trucks?|bus|buses|vans?|taxis?|lorry|"
    r"lorries|bikes?|e-?bikes?|bicycles?|cyclists?|scooters?|tricycles?|motorcycles?|motorbikes?|traffic)\b",
    re.IGNORECASE,
)
#: the road user as the Situation names it (:func:`mad_data.demos.render.phrase`): singular, plural
NOUN_EN = {
    "pedestrian": ("pedestrian", "pedestrians"),
    "non_motorised": ("non-motorised vehicle", "non-motorised vehicles"),
    "vehicle_oncoming": ("oncoming vehicle", "oncoming vehicles"),
    "vehicle_behind": ("following vehicle", "following vehicles"),
    "vehicle_ahead": ("vehicle ahead", "vehicles ahead"),
    "vehicle": ("vehicle", "vehicles"),
}


def _plural(fact: Fact) -> bool:
    # as the Situation counts it (mad_data.demos.render.phrase)
    return bool(
        fact.noun and re.search(r"(?:s|people|children|kids)$", fact.noun) and fact.noun not in ("bus", "traffic")
    )


def referent(
    text: str, span: tuple[int, int], sentences: list[tuple[int, int]], users: list[Fact] | None
) -> tuple[str, Fact | None]:
    """The sentence at ``span`` with its opening pronoun put as the road user it stands for, and
    that road user. The referent is a stated road user (one of ``users``, the unit's facts): the
    last one named before the sentence, in the sentence right before it, with no other road user
    named in between, agreeing with the pronoun ("They" a plural, "It" a thing, "He" / "She" one).
    A pronoun that stands for nothing stated is left as it is (the sentence then cannot open a
    Reasoning: :func:`mad_data.demos.render.whole_sentence`); an "It" that judges the case ("It wasn't worth the risk") too."""
    sentence = text[span[0] : span[1]]
    found = _PRONOUN_EN.match(sentence)
    inner = False
    if not found and users:
        # "I wanted to go the moment it did": once "I" is "the agent car", a subject "it" after it
        # would read as the agent car too
        found = _INNER_SUBJECT_EN.search(sentence)
        inner = found is not None
    if not found or not users or (not inner and not found.group(1) and not sentence[:1].isupper()):
        return sentence, None
    pronoun = found.group(2).lower()
    if pronoun == "it" and re.match(r"it" + EVALUATIVE, sentence[found.start(2) :], re.IGNORECASE):
        return sentence, None
    index = next((i for i, s in enumerate(sentences) if s[0] <= span[0] < s[1]), 0)
    if index == 0:
        return sentence, None
    before = [f for f in users if f.source == "text" and f.kind in NOUN_EN and not f.negated and f.end <= span[0]]
    fact = max(before, key=lambda f: f.end, default=None)
    if fact is None or fact.start < sentences[index - 1][0] or _ANY_USER_EN.search(text, fact.end, span[0]):
        return sentence, None
    plural = _plural(fact)
    person = fact.kind in ("pedestrian", "non_motorised") or plural
    agrees = {
        "they": plural,
        "their": plural,
        "it": not plural and fact.kind != "pedestrian",
        "its": not plural and fact.kind != "pedestrian",
    }.get(pronoun, not plural and (person or fact.kind.startswith("vehicle")))
    if not agrees:
        return sentence, None
    noun = "traffic" if fact.noun == "traffic" else NOUN_EN[fact.kind][plural]
    if pronoun in ("their", "its", "his", "her"):
        noun += "'" if noun.endswith("s") else "'s"
    lead = "the " if found.group(1) or inner else "The "
    return sentence[: found.start(2)] + lead + noun + sentence[found.end(2) :], fact
