"""What the clause around a cue says about who acts and whether the act happens.

Chinese is read as words: :func:`zh_words` segments a text with jieba (a dictionary segmenter,
deterministic for one dictionary), so a one-character cue counts only where it is a whole word
(快 of 快到了 "almost there" is not "fast"; 慢 of 慢踩 "press gently" is not "slow"). The lexicon's
``[words] zh_segmenter`` list is added to jieba's dictionary for the driving words it splits
wrongly. :func:`negated` finds a negation that governs a cue (``I don't shift to the left``,
``avoid overtaking as changing lanes …``, 不直接往里切), :func:`should_but` an act the driver says
they should take before a ``but`` that says what they do instead, and :func:`attributive` a cue
that describes another road user (停下的车 "the cars that have stopped", ``the stopped cars``).
"""

from __future__ import annotations

import bisect
import re
from functools import lru_cache

from mad_data.demos.lexicon import lexicon
from mad_data.demos.segment import zh_words
from mad_data.demos.zh import existential

#: a negation right before a cue (at most two words between) in English; the motive forms
#: (``don't want to``) are the lexicon's motive pattern, not a negated act
_NEGATION_EN = re.compile(
    r"\b(?:don't|do not|didn't|did not|doesn't|does not|won't|will not|wouldn't|would not|shouldn't|"
    r"never|not|nor(?: do| did| would| will)? (?:i|we)|avoid(?:s|ed|ing)?|refrain(?:s|ed|ing)? from|instead of|"
    r"no need to|without|can't|cannot|couldn't|could not|don't dare to)"
    r"(?! (?:\w+ )?(?:want|wanted|going to|like|need|needed|think|mind|sure|only)\b)"
    r"(?: (?!but\b|and\b|then\b)[\w'-]+){0,2} $"
)
_OWN_NEGATION_EN = re.compile(
    r"(?:don't|do not|didn't|did not|doesn't|does not|won't|will not|wouldn't|would not|never|not|nor|neither|"
    r"avoid|refrain|instead|no need|without|can't|cannot)\b"
)
#: a reason clause (``as changing lanes can lead to accidents``): its cues are not what was done
_REASON_EN = re.compile(r"\b(?:because|since|as (?=\w+ing\b|it\b|this\b|that\b|there\b))")
_NEGATORS_ZH = frozenset(
    (
        "不",
        "没",
        "没有",
        "别",
        "不会",
        "不要",
        "不用",
        "不能",
        "避免",
        "尽量不",
        "从不",
        "并不",
        "从来不",
        "不敢",
        "未",
        "绝不",
        "不再",
    )
)
#: negators of Chinese read alone (a Chinese-only unit): what the driver prevents is not what they do
#: (防止停下准备直行的车辆后影响视野), nor what something is not enough for (速度不够超车 "too slow to overtake")
_NEGATORS_ZH_ALONE = _NEGATORS_ZH | {"防止", "以免", "以防", "免得", "不够", "不足以"}
#: right after a cue: the act is rare (刹停不多, 停车很少), a negation put after the verb
_RARELY_AFTER_ZH = re.compile(r"(?:的次数)?(?:不多|很少|较少|极少|不常)")
_REASON_ZH = frozenset(("因为", "由于", "毕竟"))
_SHOULD = {
    "en": re.compile(
        r"\b(?:should(?! (?:someone|somebody|a|an|the|there|it|they|he|she)\b)|supposed to|ought to|meant to)\b"
    ),
    "zh": re.compile(r"应该|本应|按理说?|理论上|本来(?:应该|要)"),
}
_BUT = {"en": re.compile(r"\b(?:but|however|yet)\b"), "zh": re.compile(r"但是?|可是|不过|然而")}
#: after a cue: a road user it describes (``stopped cars``, 停下的车)
_ATTRIBUTIVE = {
    "en": re.compile(r"^(?:ed)? (?:cars?|vehicles?|traffic|bus(?:es)?|trucks?|taxis?|queue)\b"),
    "zh": re.compile(r"^(?:了|下来|住|着)?的(?:[^，,。；;！？\s]{0,3}?)(?:车|车辆|人|行人|司机)"),
}


@lru_cache(maxsize=512)
def _boundaries(text: str) -> tuple[frozenset[int], tuple[int, ...]]:
    starts = tuple(start for _, start, _ in zh_words(text))
    return frozenset(starts) | {len(text)}, starts


def on_word_boundaries(text: str, start: int, end: int) -> bool:
    """Whether ``text[start:end]`` begins and ends where words do (one-character cues must be a
    whole word; longer cues may be part of a compound that ends with them: 踩刹车 holds 刹车)."""
    edges, _ = _boundaries(text)
    if end - start == 1:
        return start in edges and end in edges
    return start in edges or end in edges


def _words_before(text: str, start: int, clause_start: int, count: int) -> list[str]:
    _, starts = _boundaries(text)
    index = bisect.bisect_left(starts, start)
    return [w for w, s, _ in zh_words(text)[max(0, index - count) : index] if s >= clause_start]


#: modals that open a predicate of their own
_MODALS_ZH = frozenset(("能", "会", "可以", "要", "可能", "就"))
#: adverbs that may stand between a negator and its modal (不太会让, 不一定会停)
_ADVERBS_ZH = frozenset(("太", "怎么", "一定", "大", "都", "也", "再", "常", "经常", "轻易"))


def _new_predicate(words: list[str], index: int) -> bool:
    """Whether ``words[index]`` is a modal with a content word before it (限速 of 不限速能开到100): a
    negator further back negates that word, not the cue after the modal."""
    return (
        words[index] in _MODALS_ZH
        and index > 0
        and words[index - 1] not in _NEGATORS_ZH_ALONE
        and words[index - 1] not in _ADVERBS_ZH
    )


def negated(text: str, start: int, clause_start: int, language: str, cue_text: str, alone: bool = False) -> str | None:
    """The negation (or reason) that governs the cue at ``start``, or None. A cue that holds its
    own negation (``don't slow down``, 不减速) is not negated again."""
    before = text[clause_start:start]
    if language == "en":
        if _OWN_NEGATION_EN.match(cue_text.lower()):
            return None
        if _NEGATION_EN.search(before):
            return "negated"
        return "a reason" if _REASON_EN.search(before) else None
    if cue_text[:1] in "不没别" or cue_text.startswith("避免"):
        return None
    if alone and _RARELY_AFTER_ZH.match(text, start + len(cue_text)):
        return "negated"  # 刹停不多 "rarely brakes to a stop": the act is said not to happen
    words = _words_before(text, start, clause_start, 3)
    for index in range(len(words) - 1, -1, -1):
        word = words[index]
        if existential(word, words[index + 1] if index + 1 < len(words) else ""):
            break  # 没车就走: 没 says the road is empty, it does not negate 走
        if word in (_NEGATORS_ZH_ALONE if alone else _NEGATORS_ZH):
            return "negated"
        if word in "，,；;但然后再就":
            break
        if alone and _new_predicate(words, index):
            break  # 不限速能开到100: 不 negates 限速, 能 opens the predicate of the cue
    return "a reason" if any(w in _REASON_ZH for w in _words_before(text, start, clause_start, 12)) else None


def should_but(text: str, start: int, end: int, language: str) -> bool:
    """Whether the cue lies between a ``should`` and a ``but`` of its sentence: what the driver
    ought to do, not what they do (the act after ``but`` is)."""
    sentence_end = lexicon().patterns["sentence_end"][language]
    sentence_start = 0
    for match in sentence_end.finditer(text, 0, start):
        sentence_start = match.end()
    stop = sentence_end.search(text, end)
    if not _SHOULD[language].search(text, sentence_start, start):
        return False
    return bool(_BUT[language].search(text, end, stop.start() if stop else len(text)))


def attributive(text: str, end: int, language: str) -> bool:
    """Whether the cue ending at ``end`` describes a road user after it (``stopped cars``, 停下的车)."""
    return bool(_ATTRIBUTIVE[language].match(text[end : end + 12]))
