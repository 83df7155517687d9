"""The Chinese side of the clause analysis: what the words around a Chinese cue say about it.

Kept apart from :mod:`mad_data.demos.cues` (shared by both languages) so that each rule here only
ever sees Chinese text. The rules read jieba's words (:func:`mad_data.demos.segment.zh_words`)
and the text right after a cue:

- 没 (有) before a noun says that something is absent (没车就走 "no car: go"), it does not negate the
  verb after it; 没 right before the verb does (没让 "did not yield").
- a new clause opened by 所以/因此/于是 has the driver as its subject again (对向车打了右转灯所以没让:
  the oncoming car signalled, so *I* did not yield).
- a cue that names a thing (超车条件 "conditions for overtaking", 刹车灯 "brake light") or a lane whose state is given (内侧道没车 "the inner lane is empty") is not an act.
- a question anywhere in the clause (超车距离是否足够 "whether the distance is enough") asks, it
  does not state an act.
- a Chinese-only unit's confidence (:func:`confidence`) is lowered when what it states is
  structurally weak: only conditional or hedged acts, or a best cue that is only a single weak word.
"""

from __future__ import annotations

import re

from mad_data.demos.lexicon import lexicon
from mad_data.demos.segment import zh_words

#: a negator that, before a noun, says the thing is absent rather than negating a verb
_EXISTENTIAL = frozenset(("没", "没有", "无"))
#: what may follow an existential 没: a thing, or 就/的话 ("if there is none")
_ABSENT = re.compile(r"^(?:车|车辆|人|行人|来车|其他车|别的车|东西|障碍物?|空间|信号灯|红绿灯|灯|就|的话|时|的时候)$")
#: after a cue: the cue names a thing (超车距离, 刹车灯), not an act
_NOUN_AFTER = re.compile(r"^(?:条件|过程|灯|片|踏板|技巧|时机)")
#: after a lane cue: the lane's state is given (内侧道没车), it is a place looked at
_STATE_AFTER = re.compile(r"^(?:没有?车|无车|有车|空|车多|车少|[^，,。；;]{0,2}有没有)")
_LANE_LABELS = ("lane_changing_left", "lane_changing_right")
#: a new clause with the driver as its subject
_NEW_SUBJECT = re.compile(r"所以|因此|于是")


def existential(word: str, following: str) -> bool:
    """Whether the negator ``word``, followed by the word ``following``, states an absence (没车,
    没有的话) rather than negating the verb after it."""
    return word in _EXISTENTIAL and bool(_ABSENT.match(following))


def subject_clause(clause: str) -> str:
    """The part of a Chinese clause whose subject the cue shares: after the last 所以/因此/于是."""
    last = None
    for match in _NEW_SUBJECT.finditer(clause):
        last = match
    return clause[last.end() :] if last else clause


#: after 让: the driver's own car, body or self, then what it is made to do (让方向盘自己回正 "let the wheel
#: return by itself", 让车往右靠 "move the car right"): 让 is causative "let, make", not "give way"
_CAUSATIVE = re.compile(r"^(?:自己|方向盘|车身|车头|车轮|转速|汽车|乘客|[^，,。；;]{0,3}空间|车(?=[往向贴靠保充更一]))")

#: after 让 and a road user: a verb of perceiving (让对向的车看到自己 "let the oncoming car see me"): causative
_PERCEIVE = re.compile(r"^(?:看到|看见|知道|注意到|意识到|明白|发现)")


def causative(text: str, start: int, end: int) -> bool:
    """Whether the 让 of the cue ``text[start:end]`` makes the driver's own car or self do something
    (让车充满动力), rather than giving way to a road user."""
    cue = text[start:end]
    if "让" not in cue:
        return False
    return bool(_CAUSATIVE.match(text[start + cue.rindex("让") + 1 :]) or _PERCEIVE.match(text[end:]))


#: an indirect question before the cue (再决定如何匀速 "then decides how to keep a steady speed"): asked
_HOW = re.compile(r"如何|怎样|怎么样")
#: a cue compared with (今天跟超车类似 "today it was like overtaking"): between these, it is not done
_COMPARED_BEFORE = re.compile(r"(?:跟|和|与|像)$")
_COMPARED_AFTER = re.compile(r"^(?:类似|一样|差不多|相似|相同)")
#: the occasion named (今天没有变道超车 "no lane change today"): an act said not to have happened that
#: time is a report of the occasion, not a habit of not doing it
_OCCASION = re.compile(r"今天|这次|本次|这回|这一次")
#: notes of a Chinese cue that is no act at all: its weight is nothing
NO_ACT = ("causative, not a yield", "compared with", "not done that time", "spoken about")
#: after a cue: what it leads to or how risky it is (超车、并线很容易发生事故 "overtaking and merging easily
#: cause accidents"): the cue is the topic of a judgement, not an act
_COORDINATED = re.compile(r"[^，,。；;、\s]{1,4}、")  # the items before it in a list (超车、并线)
_JUDGED_AFTER = re.compile(r"^[、，,]?(?:[^，,。；;]{0,4}?)(?:很|比较|非常|最)?(?:容易|会导致|导致|危险|有风险|风险)")


#: a condition opening a sentence (如果前面有读秒的红绿灯，会加速): the clauses after it, up to the
#: sentence's end, are its consequent
_IF = frozenset(("如果", "如果说", "要是", "假如", "假设", "万一"))
_SENTENCE_END = re.compile(r"[。！？；;!?\n]")


def consequent(text: str, start: int) -> bool:
    """Whether the cue at ``start`` is in the consequent of a 如果 clause of its sentence (the act
    stated under the condition, not the habit in every case). Read as words: 要是 of 主要是 is no "if"."""
    sentence_start = 0
    for match in _SENTENCE_END.finditer(text, 0, start):
        sentence_start = match.end()
    return any(word in _IF for word, s, _ in zh_words(text) if sentence_start <= s < start)


def modifier(text: str, start: int, end: int, label: str, clause: str, whole: str, alone: bool = False) -> str | None:
    """Why a Chinese cue is not the driver's act (a note), or None: it names a thing, a lane whose
    state is given, or sits in a question. ``clause`` is the text from the clause's start to the
    cue, ``whole`` the clause around it."""
    after = text[end : end + 6]
    if alone and causative(text, start, end):
        return "causative, not a yield"
    if alone and _COMPARED_BEFORE.search(clause) and _COMPARED_AFTER.match(text[end:]):
        return "compared with"
    if alone and text[start] in "不没" and _OCCASION.search(clause):
        return "not done that time"
    if alone and _JUDGED_AFTER.match(text[end:]) and not _COORDINATED.sub("", clause).strip():
        return "spoken about"
    if alone and _HOW.search(clause):
        return "conditional"
    if label in _LANE_LABELS and _STATE_AFTER.match(after):
        return "a place looked at"
    if _NOUN_AFTER.match(after):
        return "names a thing"
    question = lexicon().patterns["question"]["zh"]
    if question.search(whole) and not question.search(clause):
        return "conditional"
    return None


#: a cue that is an act of the feet or of the speed itself (给油, 补油, 踩刹车, 加速), never a manner of the wheel
_PEDAL_ACT = re.compile(r"油|刹|加速|减速|降速|提速")


def pedal_act(cue: str) -> bool:
    """Whether a speed cue is what the feet do (回方向开始补油 "adds throttle as the wheel unwinds"): the
    steering wheel named in its clause only says when; a manner word (较慢 of 回正较慢) describes the wheel."""
    return bool(_PEDAL_ACT.search(cue))


#: the confidence factor where a negation takes part in the reading (see confidence)
NEGATION_FACTOR = 0.7
#: a cue that holds its own negation (没有减速, 不会让车, 尽量都不超车): what the driver does is inferred
_NEGATED_ACT = re.compile(r"^(?:不|没|尽量(?:都)?不|避免|一点都?没|基本没|也没)")


def negated_act(cue: str) -> bool:
    """Whether a cue states an act by what is not done (没有减速 "no slowing down")."""
    return bool(_NEGATED_ACT.match(cue))


def confidence(value: float, habitual: bool, best_weight: float, own_score: float, negation: bool = False) -> float:
    """A Chinese-only unit's confidence, lowered where the mapping is structurally weak: every act
    conditional or hedged (a habit read from a condition), a best cue weaker than 0.6 (a single
    word such as 刹车 or 通过, as often the pedal or the place as the act), or cues that alone, without
    the condition's prior, score under 0.5."""
    if habitual:
        value *= 0.7
    if best_weight < 0.6:
        value *= 0.6
    if own_score < 0.5:
        value *= 0.7
    if negation:
        value *= NEGATION_FACTOR
    return round(value, 3)
