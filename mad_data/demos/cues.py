"""Finding the lexicon's cues in a decision process, and what they add up to.

All matches are collected; where two overlap, negated and specific cues win over generic ones
(``didn't touch the brake`` is one maintain-speed cue, not a brake cue). A cue's weight is then
scaled down when its clause is conditional (``if``, ``如果``: ``conditional_weight``), states a
motive that was not acted on (``didn't want to``, ``不想``: ``motive_weight``), or has another
road user as its subject (``the car ahead kept braking``, ``前车减速``: ``other_subject_weight``)
or names what the driver looks at (``check the lane on the right``: the same weight). The cues of
a short leading heading (``Entering the main road: Normal``) do not count. A negated cue (``I don't shift left``, 不往里切) weighs nothing; Chinese cues count only on word
boundaries (:mod:`mad_data.demos.clauses`). An action's score is its best cue's weight plus
``SUPPORT`` times its other cues', over the English text and the Chinese original (one decisive
act, not the sum); when every act is conditional or hedged, those factors are lifted (the habit). The action is the highest score; ``confidence = top / total × min(1, top)``
(the share of the evidence, damped when the best evidence is a single weak cue), times the
factors of :data:`AMBIGUITY` for a structurally ambiguous mapping (the two languages disagree,
only a conditional, the condition's prior decides, a weak best cue). The English sentence
structure (condition of a check, purpose, alternatives) is :mod:`mad_data.demos.english`. Below
``min_action_score`` the unit is ``unmapped``, and the reason says whether it only observes
(mirrors, looking), only positions the car (edging right before a U-turn), only signals or names
no action.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mad_data.core.options.demos import DemosSection
from mad_data.demos import english
from mad_data.demos.clauses import attributive, negated, on_word_boundaries, should_but
from mad_data.demos.hits import Hit
from mad_data.demos.lexicon import ACTIONS, STYLES, UNMAPPED, CueTable, lexicon
from mad_data.demos.zh import NO_ACT as ZH_NO_ACT
from mad_data.demos.zh import confidence as zh_confidence
from mad_data.demos.zh import consequent as zh_consequent
from mad_data.demos.zh import modifier as zh_modifier
from mad_data.demos.zh import negated_act as zh_negated_act
from mad_data.demos.zh import pedal_act as zh_pedal_act
from mad_data.demos.zh import subject_clause

#: labels whose cue, in a clause about the steering wheel, is not what the driver did with the pedals
_SPEED_LABELS = {"speed_down", "speed_up", "maintain_speed", "lane_changing_right", "lane_changing_left"}


def _pattern(name: str, language: str) -> re.Pattern:
    return lexicon().patterns[name][language]


def _clause_start(text: str, position: int, language: str) -> int:
    start = 0
    for match in _pattern("clause", language).finditer(text, 0, position):
        start = match.end()
    return start


def _object_in_english(clause: str, last: re.Match) -> bool:
    """Whether the road user ``last`` follows a preposition (``check for cars``, ``wait for the
    slow bus``), skipping determiners, ``-ing`` words and ``x and``/``x or``."""
    words_of = lexicon()
    noun = last.group(0).split()[-1]
    words = clause[: last.end() - len(noun)].split()
    skipped = False
    while words:
        if words[-1] in words_of.determiners or words[-1].endswith("ing"):
            words.pop()
            skipped = True
        elif words[-1] in ("and", "or") and len(words) >= 2:
            words = words[:-2]
        else:
            break
    return bool(words) and (words[-1] in words_of.prepositions or (words[-1] == "to" and skipped))


def _other_subject(clause: str, language: str) -> bool:
    """Whether the nearest subject before the cue is another road user (``the car ahead kept
    braking``), not the driver; a road user after a preposition (``check for cars``) is an object."""
    if language == "zh":
        clause = subject_clause(clause)
    others = list(_pattern("other", language).finditer(clause))
    if not others:
        return False
    last = others[-1]
    selves = [m.start() for m in _pattern("self", language).finditer(clause)]
    if selves and selves[-1] > last.start():
        return False
    after = clause[last.end() :]
    if language == "en":
        return not _object_in_english(clause, last) and len(after.split()) <= 6
    if clause[: last.start()].endswith(lexicon().objects_zh):
        return False
    # a road user opening the clause is its subject however far the verb (前车从红绿灯起步以后猛加速)
    return len(after) <= 3 or not clause[: last.start()].strip()


def _whole_clause(text: str, position: int, language: str) -> str:
    """The clause around ``position``: from its start to the next clause boundary."""
    end = _pattern("clause", language).search(text, position)
    return text[_clause_start(text, position, language) : end.start() if end else len(text)]


def _counterfactual(text: str, position: int, language: str) -> re.Match | None:
    """A counterfactual phrase in the sentence around ``position`` (``I'd never get anywhere``)."""
    sentence_end = _pattern("sentence_end", language)
    start = 0
    for match in sentence_end.finditer(text, 0, position):
        start = match.end()
    end = sentence_end.search(text, position)
    return _pattern("counterfactual", language).search(text, start, end.start() if end else len(text))


def _style_modifier(
    clause: str, start: int, counterfactual: re.Match | None, language: str, options: DemosSection
) -> tuple[float, str, float]:
    if _other_subject(clause, language):
        return options.other_subject_weight, "other road user", -1.0
    if counterfactual and not counterfactual.start() <= start < counterfactual.end():
        return options.motive_weight, "counterfactual", -1.0
    return 1.0, "", -1.0


def _described(
    text: str, start: int, end: int, language: str, options: DemosSection, label: str, clause: str, alone: bool
) -> tuple[float, str, float] | None:
    """An action cue that describes a road user (停下的车) or, in Chinese, names a thing, a lane
    whose state is given or sits in a question (:func:`mad_data.demos.zh.modifier`): not an act."""
    if label in STYLES:
        return None
    if attributive(text, end, language):
        return options.other_subject_weight, "describes another road user", -1.0
    note = (
        zh_modifier(text, start, end, label, clause, _whole_clause(text, start, language), alone)
        if language == "zh"
        else None
    )
    if not note:
        return None
    if note in ZH_NO_ACT:  # 让车往右靠 makes the car move, 跟超车类似 compares: no act at all
        return 0.0, note, 0.0
    return (options.conditional_weight if note == "conditional" else options.other_subject_weight), note, -1.0


def _motive(
    text: str, start: int, clause_start: int, language: str, options: DemosSection, counterfactual: bool
) -> tuple[float, str, float] | None:
    if _pattern("motive", language).search(text[clause_start:start]) or counterfactual:
        return options.motive_weight, "motive", -1.0
    if language == "en" and english.purpose(text, start, clause_start):
        # what the act is for: a second act beside a stated one, the habit when it is the only act
        # ("I steer right to complete the U-turn in one go")
        return options.motive_weight, "purpose", 1.0
    return None


def _question(text: str, start: int, clause: str, language: str) -> bool:
    """A question asked (``whether``, 是否, or an English sentence ending in ``?``), not a habit."""
    return bool(_pattern("question", language).search(clause)) or (language == "en" and english.question(text, start))


def _modifier(
    text: str, start: int, end: int, language: str, options: DemosSection, label: str = "", alone: bool = False
) -> tuple[float, str, float]:
    """The factor on a cue's weight, why, and the factor without the conditional and hedge parts
    (a unit whose every act is conditional or hedged states them as its habit)."""
    clause_start = _clause_start(text, start, language)
    clause = text[clause_start:start]
    negation = negated(text, start, clause_start, language, text[start:end], alone)
    if negation == "negated":
        return 0.0, "negated", 0.0
    described = _described(text, start, end, language, options, label, clause, alone)
    if described:
        return described
    counterfactual = _counterfactual(text, start, language)
    if label in STYLES:  # a motive or a condition shows a style as much as an act does
        return _style_modifier(clause, start, counterfactual, language, options)
    if negation or should_but(text, start, end, language):
        return options.motive_weight, negation or "should, but", -1.0
    motive = _motive(text, start, clause_start, language, options, bool(counterfactual))
    if motive:
        return motive
    if _other_subject(clause, language):
        return options.other_subject_weight, "other road user", -1.0
    if _pattern("state", language).search(clause):
        return options.other_subject_weight, "the car's state", -1.0
    if (
        label in _SPEED_LABELS
        and _pattern("steering", language).search(clause)
        and not (alone and zh_pedal_act(text[start:end]))
    ):
        return options.other_subject_weight, "about the steering", -1.0
    if label in ACTIONS and _pattern("observed", language).search(clause):
        return options.other_subject_weight, "what is looked at", -1.0
    if options.sequel_weight < 1 and _pattern("sequel", language).search(_whole_clause(text, start, language)):
        return options.sequel_weight, "after the manoeuvre", -1.0
    if _question(text, start, clause, language):
        return options.conditional_weight, "conditional", -1.0
    factor, habit = 1.0, 1.0
    notes: list[str] = []
    if _pattern("conditional", language).search(clause) or (alone and zh_consequent(text, start)):
        factor, notes = factor * options.conditional_weight, notes + ["conditional"]
    if _pattern("hedge", language).search(clause):
        factor, notes = factor * options.hedge_weight, notes + ["hedged"]
    if _pattern("conclusion", language).search(clause) or (language == "en" and english.contrast(text, start)):
        # "so I …", and "… but today I let it pass first": the decision
        factor, habit, notes = factor * options.conclusion_weight, options.conclusion_weight, notes + ["conclusion"]
    return factor, ", ".join(notes), habit if factor != habit else -1.0


def find_cues(
    text: str | None, language: str, table: CueTable, options: DemosSection | None = None, alone: bool = False
) -> list[Hit]:
    """The cues of ``table`` in ``text``, overlaps resolved (priority, then longer, then earlier),
    each weighted by its clause. ``alone``: Chinese read alone (a Chinese-only unit), with the rules
    and cues of that reading (:mod:`mad_data.demos.zh`); beside an English translation the Chinese
    keeps the reading the bilingual units were measured with."""
    if not text:
        return []
    options = options or DemosSection()
    # the transcripts write the apostrophe as U+2019 (won’t): one form for the patterns, same offsets
    lowered = text.lower().replace("\u2019", "'") if language == "en" else text
    if len(lowered) != len(text):  # a character whose lower case is longer: keep offsets exact
        lowered = text
    found = []
    for cue, pattern in table:
        if cue.language != language or cue.scope == ("beside" if alone else "alone"):
            continue
        for match in pattern.finditer(lowered):
            # Chinese is read as words: a cue that splits a word is not the word (快 of 快到)
            if match.end() > match.start() and (language == "en" or on_word_boundaries(text, *match.span())):
                found.append((cue.priority, -(match.end() - match.start()), match.start(), match.end(), cue))
    heading = _pattern("heading", language).match(lowered) if table is lexicon().action_table else None
    if heading and len(heading.group(0).split()) <= 6:  # "Entering the main road: Normal;"
        found = [item for item in found if item[2] >= heading.end()]
    found.sort(key=lambda item: item[:3])
    taken: list[tuple[int, int]] = []
    hits = []
    for _, _, start, end, cue in found:
        if any(start < e and s < end for s, e in taken):
            continue
        taken.append((start, end))
        factor, note, habit = _modifier(lowered, start, end, language, options, cue.label, alone)
        habit = cue.weight * habit if habit >= 0 else -1.0
        hits.append(Hit(cue.label, start, end, text[start:end], cue.weight * factor, language, note, habit))
    hits.sort(key=lambda h: h.start)
    return hits


@dataclass(frozen=True)
class ActionMapping:
    action: str  # an Action value or "unmapped"
    confidence: float
    scores: dict[str, float]
    cues: tuple[str, ...]  # "speed_down: slow down", ...
    reason: str | None = None  # why unmapped


def _drop_manner_adverbs(hits: list[Hit]) -> list[Hit]:
    """ "Built up speed slowly", "慢慢加速": the adverb says how the driver sped up, it is not a
    second action."""
    ups = [h for h in hits if h.label in ("speed_up", "lane_changing_left", "lane_changing_right")]
    kept = []
    for hit in hits:
        if hit.label == "speed_down" and _pattern("manner", hit.language).match(hit.text.lower()):
            reach = 25 if hit.language == "en" else 4
            if any(
                u.weight > 0
                and u.language == hit.language
                and (0 <= u.start - hit.end <= reach or 0 <= hit.start - u.end <= reach)
                for u in ups
            ):
                continue
        kept.append(hit)
    return kept


#: the share of an action's weaker cues added to its best one
SUPPORT = 0.5

#: modifier notes that leave a cue's weight as it is (or raise it): the driver states the act
_PLAIN_NOTES = ("", "conclusion")


def _unmapped_reason(scores: dict[str, float], actions: dict[str, float], options: DemosSection) -> str:
    strongest = max(actions.items(), key=lambda item: item[1]) if actions else None
    if scores.get("position", 0) > 0 and (not strongest or strongest[1] < options.min_action_score):
        reason = "only positions or steers the car (no atomic action)"
    elif scores.get("observe", 0) > 0:
        reason = "only observes (looking, mirrors); no atomic action"
    elif scores.get("signal", 0) > 0:
        reason = "only signals (the indicator); no atomic action"
    else:
        reason = "names no driving action"
    if strongest:
        reason += f"; strongest cue {strongest[0]} {strongest[1]:.2f} < min_action_score {options.min_action_score}"
    return reason


def map_action(
    text_en: str | None, text_zh: str | None = None, options: DemosSection | None = None, condition: str | None = None
) -> ActionMapping:
    """The atomic action a decision process names, by the bilingual lexicon."""
    options = options or DemosSection()
    table = lexicon().action_table
    found_en = find_cues(text_en, "en", table, options)
    if found_en and text_en:  # cues found: there is English text
        found_en = english.reweigh(found_en, text_en.lower().replace("\u2019", "'"), options)
    alone = not text_en and bool(text_zh)
    hits = _drop_manner_adverbs(found_en + find_cues(text_zh, "zh", table, options, alone))
    # a unit whose every act is conditional or hedged ("if it's clear I might overtake") states
    # that act as the driver's habit: its cues count in full
    habitual = not any(h.label in ACTIONS and h.weight > 0 and h.note in _PLAIN_NOTES for h in hits)
    weights: dict[str, list[float]] = {}
    first: dict[str, tuple[int, int]] = {}
    for hit in hits:
        weight = hit.habit_weight if habitual else hit.weight
        if weight <= 0:
            continue
        weights.setdefault(hit.label, []).append(weight)
        first.setdefault(hit.label, (0 if hit.language == "en" else 1, hit.start))
    # one decisive act: an action's best cue, the others only supporting it, so that a long
    # unit's many side remarks do not outvote its main clause
    scores = {label: _combined(ws) for label, ws in weights.items()}
    cues = tuple(f"{h.label}: {h.text}" + (f" ({h.note})" if h.note else "") for h in hits)
    prior = lexicon().condition_priors.get(condition or "")
    added = 0.0
    if (
        prior
        and options.condition_prior
        and any(a in ACTIONS for a in scores)
        and (not alone or _prior_fits(hits, prior))
    ):
        added = options.condition_prior
        scores[prior] = scores.get(prior, 0.0) + options.condition_prior
        first.setdefault(prior, (2, 0))
        cues += (f"{prior}: condition prior {options.condition_prior}",)
    actions = {a: round(s, 6) for a, s in scores.items() if a in ACTIONS}
    if not actions or max(actions.values()) < options.min_action_score:
        return ActionMapping(UNMAPPED, 0.0, actions, cues, _unmapped_reason(scores, actions, options))
    ranked = sorted(actions.items(), key=lambda item: (-item[1], first[item[0]], ACTIONS.index(item[0])))
    top, score = ranked[0]
    total = sum(actions.values())
    confidence = score / total * min(1.0, score)
    if not text_en and text_zh:  # a Chinese-only unit: structurally weak readings count for less (zh.py)
        own = weights.get(top, [0.0])
        negation = any(
            h.label in ACTIONS and (h.note == "negated" or (h.label == top and zh_negated_act(h.text))) for h in hits
        )
        confidence = zh_confidence(
            round(confidence, 3), habitual, max(own), max(own) + SUPPORT * (sum(own) - max(own)), negation
        )
    else:  # English, or both languages: ambiguous structures count for less (AMBIGUITY)
        confidence = round(confidence * _ambiguity(top, ranked, hits, habitual, added if top == prior else 0.0), 3)
    return ActionMapping(top, confidence, actions, cues)


def _stated(hit: Hit) -> bool:
    """Whether a cue is an act the driver states: not asked, not another's, not only under a condition."""
    return hit.label in ACTIONS and hit.weight > 0 and set(hit.note.split(", ")) <= {"", "hedged", "conclusion"}


def _prior_fits(hits: list[Hit], prior: str) -> bool:
    """Chinese read alone: the condition's prior is added only where the driver states an act, and
    never against a stated act when its own action is stated by none (绿灯会加油 is not outweighed by a
    conditional 匀速 and the prior; a unit that only asks 有没有变道 maps by nothing)."""
    stated = {h.label for h in hits if _stated(h)}
    return prior in stated or (bool(stated) and stated <= {prior})


def _combined(weights: list[float]) -> float:
    return max(weights) + SUPPORT * (sum(weights) - max(weights))


#: confidence factors for a structurally ambiguous mapping (see _ambiguity)
AMBIGUITY = {"languages": 0.7, "habit": 0.6, "prior": 0.6, "weak": 0.8}


def _language_top(hits: list[Hit], language: str, habitual: bool) -> str | None:
    weights: dict[str, list[float]] = {}
    for hit in hits:
        weight = hit.habit_weight if habitual else hit.weight
        if hit.language == language and hit.label in ACTIONS and weight > 0:
            weights.setdefault(hit.label, []).append(weight)
    return max(weights, key=lambda label: _combined(weights[label])) if weights else None


def _ambiguity(top: str, ranked: list[tuple[str, float]], hits: list[Hit], habitual: bool, prior: float) -> float:
    """The factor on the confidence for what makes a mapping structurally ambiguous: the English
    text and the Chinese original point to different actions; the act is stated only under a
    condition or a hedge (the habit read from it); the condition's prior decides against a
    competing action; or the best cue for the action is a weak one (``faster``, ``overtake``)."""
    factor = 1.0
    tops = {
        _language_top(hits, language, habitual)
        for language in ("en", "zh")
        if any(h.language == language for h in hits)
    }
    if len(tops) > 1:
        factor *= AMBIGUITY["languages"]
    if habitual:
        factor *= AMBIGUITY["habit"]
    if prior and len(ranked) > 1 and ranked[0][1] - prior <= ranked[1][1]:
        factor *= AMBIGUITY["prior"]
    best = max((h.habit_weight if habitual else h.weight for h in hits if h.label == top), default=0.0)
    if best < 0.7:
        factor *= AMBIGUITY["weak"]
    return factor


@dataclass(frozen=True)
class StyleScore:
    score: float  # (risky - cautious) / (risky + cautious), 0 without cues
    risky: float
    cautious: float
    cues: tuple[str, ...]


def style_score(text_en: str | None, text_zh: str | None = None, options: DemosSection | None = None) -> StyleScore:
    """Cautious against risky cues: -1 all cautious, +1 all risky, 0 none or balanced."""
    options = options or DemosSection()
    table = lexicon().style_table
    alone = not text_en and bool(text_zh)
    hits = find_cues(text_en, "en", table, options) + find_cues(text_zh, "zh", table, options, alone)
    hits = [h for h in hits if h.weight > 0]  # a negated cue ("don't cut in", 不往里切) is no evidence
    risky = round(sum(h.weight for h in hits if h.label == "risky"), 6)
    cautious = round(sum(h.weight for h in hits if h.label == "cautious"), 6)
    total = risky + cautious
    score = round((risky - cautious) / total, 3) if total else 0.0
    return StyleScore(
        score, risky, cautious, tuple(f"{h.label}: {h.text}" + (f" ({h.note})" if h.note else "") for h in hits)
    )
