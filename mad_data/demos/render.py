"""A unit's Situation and Reasoning put in the framework's words, by rule.

*Reasoning*: the whole sentence of the unit that states its action (the sentence whose own cues
map to the unit's action), with the sentence next to it that gives the motive when both fit,
rewritten for the agent (:func:`mad_data.demos.frame.agent_frame`: "I slow down because …" → "The
agent car slows down because …"). A sentence is taken whole or not at all: over
:data:`REASONING_WORDS` words, one of its ``;`` parts that is a sentence of its own may stand
for it; else the unit is flagged.

*Situation*: "The agent car is <manoeuvre>, <road users>, <light>." from the facts
(:mod:`mad_data.demos.facts`) of the sentences that belong to the chosen Reasoning: its own
sentences, and the others that are not another branch (a sentence led by ``if`` / ``when`` /
``如果`` that the Reasoning does not include states another case). Facts are added in text order
while the Situation stays within :data:`SITUATION_WORDS` words; a unit that states no fact of the
scene beyond its manoeuvre is flagged ("facts cannot be stated").
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import map_action
from mad_data.demos.facts import MANOEUVRE, Fact, check_facts, extract_facts
from mad_data.demos.frame import PAST_IRREGULAR, QUOTED, VERBS, agent_frame
from mad_data.demos.referents import EVALUATIVE, NOUN_EN, referent
from mad_data.demos.situation import strip_filler

SITUATION_WORDS = 30
REASONING_WORDS = 40
#: Chinese has no spaces: a Han character counts as half a word
_HAN = re.compile(r"[\u4e00-\u9fff]")
_SENTENCE_EN = re.compile(r"[^.!?]+(?:[.!?]+[\"”’']?|$)")
_SENTENCE_ZH = re.compile(r"[^。！？!?]+(?:[。！？!?]+|$)")
_PART_EN = re.compile(r"[^;]+(?:;|$)")
_PART_ZH = re.compile(r"[^；;]+(?:[；;]|$)")
_BRANCH_EN = re.compile(r"\b(?:if|when|whenever|once|in case|otherwise|unless)\b", re.IGNORECASE)
_BRANCH_ZH = re.compile(r"如果|要是|假如|若|一旦|万一")
_MOTIVE_EN = re.compile(
    r"\b(?:because|since|so that|so as|to ensure|to avoid|to prevent|in order|worried|afraid|fear|otherwise|safe|"
    r"safer|safety|risk|danger\w*|prevent|to keep|to give|to prepare|to let|as the|as there|as it|as i)\b",
    re.IGNORECASE,
)
_MOTIVE_ZH = re.compile(r"因为|由于|为了|怕|担心|安全|避免|防止|否则|所以")
#: a sentence that gives the driver's reason (a judgement, a wish, a risk weighed) for the action
#: said next to it: "I judged I was ahead of it", "They were far enough away that …", "It wasn't worth the risk"
_REASON_EN = re.compile(
    r"\b(?:judg\w*|thought|think|felt|feel|figured|reckon\w*|because|since|so that|enough|worth|wanted|want|wants|"
    r"wish\w*|in case|to avoid|safe|safer|safely|unsafe|risk\w*|danger\w*|impatient|hurry|no point|pointless|"
    r"matters?|afraid|worried)\b|\b(?:didn't|did not|don't|do not|doesn't|wasn't|won't)\s+(?:want|need|mind)\b",
    re.IGNORECASE,
)
#: a habit of looking or signalling with its own purpose ("I glance right to prevent a collision"): not
#: the motive of the action next to it
_OWN_HABIT_EN = re.compile(
    r"^(?:\w+,?\s+)?(?:i|we)\s+(?:\w+ly\s+|always\s+|also\s+|then\s+|first\s+)*(?:glanc\w*|look\w*|check\w*|"
    r"monitor\w*|observ\w*|scan\w*|watch\w*|signal\w*|indicat\w*|turn\w* on|us\w+ (?:the )?(?:mirror|indicator))\b",
    re.IGNORECASE,
)
#: a connective that opens a sentence and can go: the sentence says the same without it
_CONNECTIVE_EN = re.compile(
    r"^(?:so|and|but|then|also|thus|therefore|hence|however|besides|moreover|furthermore|additionally|meanwhile|"
    r"afterwards|after that|in addition|plus|still|anyway|of course|at the same time),?\s+",
    re.IGNORECASE,
)
_CONNECTIVE_ZH = re.compile(r"^(?:所以|然后|而且|但是|并且|就|不过|另外|同时|此外|还有|但)[，,]?")
#: an opening that needs the text the sentence was cut from: a case, a contrast or a referent said before
_BROKEN_EN = re.compile(
    r"^(?:in (?:that|this|such|these|those)(?: a)? (?:case|cases|situations?|circumstances?|conditions?)|"
    r"under (?:such|these|those|this|that) (?:circumstances?|conditions?)|at (?:this|that) (?:point|time|moment)|"
    r"if (?:so|not|clear|yes|no)\b|which|who|whereas|or|otherwise|instead|likewise|similarly|conversely|on the other hand|the opposite|"
    r"the same|this|that|these|those|they|them|their|he|she|his|her|such|its|"
    r"it(?!(?:'s| is| was| would be| can be| may be)? (?:\w+ ){0,3}(?:to|that|for|when|if)\b)(?!"
    + EVALUATIVE
    + r"))\b",
    re.IGNORECASE,
)
_BROKEN_ZH = re.compile(r"^(?:这种情况|这时|此时|这样|那样|否则|同样|他们|它们|它|他|她|这|那)")
_SUBJECT_ZH = re.compile(r"我们|我")
#: a short heading before the sentence ("Speed habit:", "In situations without traffic signals:")
_HEADING_EN = re.compile(r"^[^:;,.]{1,45}:\s+(?=\S)")
_CASE_EN = re.compile(r"^((?:if|when|once|after|before|while|whenever)\b[^,;]{0,60},\s+)([a-z]+)\b", re.IGNORECASE)
_AUXILIARY = frozenset(
    "is are was were be been am has have had do does did can could will would shall should may might must "
    "go goes went need needs let lets get gets got".split()
)
#: a passive main clause and a participle with no one to do it: "Speed is reduced …, accelerating …"
_DANGLING_EN = re.compile(r"^[A-Z]\w*(?: \w+)? (?:is|are|was|were) \w+ed\b[^.;]*, (?!the agent car|it )[a-z]+ing\b")
_SECOND_PERSON_EN = re.compile(r"\b(?:you|your|yours|yourself)\b", re.IGNORECASE)
_NAMES_AGENT_EN = re.compile(r"\b[Tt]he agent car\b")
_LAST_PARTICIPLE_EN = re.compile(r"; [a-z]+ing\b[^;]*[.!?]?$")
#: a second case joined with a comma only: "if so, X, if not, Y"
_SPLICE_EN = re.compile(r", (if not|otherwise|if not so|or else), ")
#: a passive with a purpose no one in the sentence has: "turns must be made slowly to edge forward"
_PASSIVE_PURPOSE_EN = re.compile(
    r"\b(?:is|are|was|were|be|been)\s+(?:\w+ly\s+)?(?:\w+ed|made|done|taken|kept|held|given)\b(?:\s+\w+ly)? to \w+"
)
#: "When overtaking, hesitation is not an option": the one overtaking is not the clause's subject
_DANGLING_CASE_EN = re.compile(
    r"(?:When|While|After|Before|Upon|On|Once) \w+ing\b[^,;]*, (?!the agent car\b|it\b|its\b|[Tt]he agent car should\b)"
)
#: "I edge out the vehicle": the driver's own car, which the agent car is
_OWN_CAR_EN = re.compile(r"\b((?:edge|nose|inch|ease|pull)(?:s|es|d|ed)? out) the (?:vehicle|car)\b")
#: inside a sentence, after ';': a heading ("; for left turns: …") or a participle ("; aiming to …")
_PART_HEADING_EN = re.compile(r"; ([^:;,.]{1,45}): ")
_PART_PARTICIPLE_EN = re.compile(r"; (?=[a-z]+ing\b)")
#: "My speed also decreases" cut from the sentence it adds to
_ALSO_EN = re.compile(r"(?<=\w) also\b|,? as well(?=[.,;])")
_MODAL_LEAD = frozenset("will would can should must may might".split())
_IMPERATIVE = frozenset(
    "begin start check look monitor observe keep maintain slow brake accelerate signal yield stop wait watch pay "
    "ensure make stay follow use avoid drive turn merge change give let try focus reduce press ease proceed "
    "continue approach glance scan edge".split()
)


def words(text: str) -> int:
    """Words of a Situation or Reasoning: English words, plus half a word per Han character."""
    return len(re.findall(r"[A-Za-z0-9][\w'’/.-]*", text)) + (len(_HAN.findall(text)) + 1) // 2


@dataclass(frozen=True)
class Rendered:
    situation: str
    reasoning: str
    facts: tuple[Fact, ...]  # the facts the Situation states, the manoeuvre first
    problem: str | None  # why the unit's facts or motive cannot be stated, or None (the unit is out)
    thin: str | None = None  # the Situation states nothing beyond the manoeuvre (a flag: ranked after the rest)


def _sentences(text: str, language: str) -> list[tuple[int, int]]:
    pattern = _SENTENCE_EN if language == "en" else _SENTENCE_ZH
    spans = []
    for match in pattern.finditer(text):
        lead = len(match.group(0)) - len(match.group(0).lstrip())
        start, end = match.start() + lead, match.end() - (len(match.group(0)) - len(match.group(0).rstrip()))
        if end > start:
            spans.append((start, end))
    return spans


def whole_sentence(sentence: str, language: str = "en", alone: bool = True) -> bool:
    """Whether ``sentence`` is a whole sentence: it opens as one (a capital, not a connective or a
    pronoun that needs the text it was cut from; ``alone=False``: it follows the sentence before it
    in the Reasoning, which may be what it refers to), ends as one, and has a subject and verb's
    worth of words."""
    sentence = sentence.strip()
    if language != "en":
        if alone and _BROKEN_ZH.match(sentence):
            return False
        return len(_HAN.findall(sentence)) >= 4 and sentence.endswith(("。", "！", "？", "!", "?"))
    if not sentence or not (sentence[0].isupper() or sentence[0].isdigit() or sentence[0] in '"“'):
        return False
    if (alone and _BROKEN_EN.match(sentence)) or not sentence.endswith((".", "!", "?", '."', ".”")):
        return False
    plain = QUOTED.sub("", sentence)
    # the agent has no foot; "Speed is reduced …, accelerating …" and "turns must be made slowly to
    # edge forward" have no one accelerating or edging forward
    agentless = not re.search(r"\b(?:[Tt]he agent car|[Ii]ts?)\b", plain)
    if "the driver's" in plain or _DANGLING_EN.search(plain) or _DANGLING_CASE_EN.match(plain):
        return False
    if _SECOND_PERSON_EN.search(plain):  # "keep your foot on the brake": the agent is not addressed
        return False
    if agentless and _PASSIVE_PURPOSE_EN.search(plain):
        return False
    return words(sentence) >= 3 and any(_verb_like(w) for w in re.findall(r"[A-Za-z]+(?:['’][a-z]+)?", plain))


def _verb_like(word: str) -> bool:
    """Whether ``word`` can be a sentence's verb: "Roughly 40/50 km/h." has none."""
    lowered = word.lower().replace("’", "'")
    if lowered in _AUXILIARY or "'" in lowered:
        return True
    stem = re.sub(r"(?:ies|es|s|ed|ing)$", "", lowered)
    if lowered in PAST_IRREGULAR or {lowered, stem} & (_IMPERATIVE | VERBS):
        return True
    return len(lowered) > 3 and lowered.endswith(("s", "ed", "ing"))


def _finish(sentence: str, language: str, first: bool) -> str:
    """A chosen sentence as the agent says it: filler and (for the first) a leading connective
    dropped, first person rewritten, closed with a full stop."""
    text = strip_filler(" ".join(sentence.split()) if language == "en" else re.sub(r"\s+", "", sentence), language)
    if first:
        text = (_CONNECTIVE_EN if language == "en" else _CONNECTIVE_ZH).sub("", text)
    text = text.rstrip(";；,，:：").rstrip()
    if language == "en":
        text = _HEADING_EN.sub("", text, count=1) if first else text
        text = text[:1].upper() + text[1:]
        lead = text.split(" ", 1)[0].lower()
        if (case := _CASE_EN.match(text)) and case.group(2).lower() in _IMPERATIVE:
            # "If clear, proceed quickly": the habit's case, then what the agent should do
            text = case.group(1) + "the agent car should " + text[case.start(2) :]
        elif lead in _MODAL_LEAD:  # "Will actively yield": the subject was left unsaid
            text = "The agent car " + text[:1].lower() + text[1:]
        elif lead in _IMPERATIVE:  # "Begin by decelerating", "Monitor whether …": what the agent should do
            text = "The agent car should " + text[:1].lower() + text[1:]
        text = _OWN_CAR_EN.sub(r"\1", agent_frame(text))
        # a participle part closing a sentence of several cases is the aim of them all, not of the last
        text = _LAST_PARTICIPLE_EN.sub(".", text) if text.count(";") > 1 else text
        text = _PART_PARTICIPLE_EN.sub(", ", _PART_HEADING_EN.sub(r"; \1, ", text))
        text = _SPLICE_EN.sub(r"; \1, ", text)  # "if so, it keeps right, if not, it doesn't"
        if first:  # standing first, an "also" adds to nothing
            text = _ALSO_EN.sub("", text)
        text = text[:1].upper() + text[1:]
        text = re.sub(r"([;:,] )The agent car\b", r"\1the agent car", text)
        return text if text.endswith((".", "!", "?", '."', ".”")) else text + "."
    text = _SUBJECT_ZH.sub("智能车", text)
    return text if text.endswith(("。", "！", "？")) else text + "。"


def _acts(sentence: str, language: str, action: str, options: DemosSection, condition: str | None) -> float:
    english, chinese = (sentence, None) if language == "en" else (None, sentence)
    mapping = map_action(english, chinese, options, condition)
    return mapping.confidence if mapping.action == action else 0.0


def _pieces(text: str, span: tuple[int, int], language: str) -> list[tuple[int, int]]:
    """The ``;`` parts of a sentence that are sentences of their own."""
    pattern = _PART_EN if language == "en" else _PART_ZH
    found = []
    for match in pattern.finditer(text, span[0], span[1]):
        part = match.group(0).strip()
        if not part:
            continue
        start = match.start() + len(match.group(0)) - len(match.group(0).lstrip())
        candidate = _finish(part, language, True)
        if (
            whole_sentence(candidate, language)
            and not _BROKEN_EN.match(part)
            and (language != "en" or part[0].isupper() or re.match(r"(?:i|if|when|the)\b", part))
        ):
            found.append((start, start + len(part)))
    return found


def _say(text: str, span: tuple[int, int], sentences: list[tuple[int, int]], language: str, first: bool, users) -> str:
    """A sentence of the Reasoning as the agent says it, its opening pronoun put as its referent."""
    sentence = referent(text, span, sentences, users)[0] if language == "en" else text[span[0] : span[1]]
    return _finish(sentence, language, first)


def _gives_motive(sentence: str, language: str) -> bool:
    """Whether a sentence gives a reason for the action next to it, not a habit of its own."""
    if language != "en":
        return bool(_MOTIVE_ZH.search(sentence))
    sentence = _CONNECTIVE_EN.sub("", sentence.strip())
    return bool(_MOTIVE_EN.search(sentence) or _REASON_EN.search(sentence)) and not _OWN_HABIT_EN.match(sentence)


def _with_motive(
    text: str,
    sentences: list[tuple[int, int]],
    chosen: list[tuple[int, int]],
    language: str,
    action: str,
    options: DemosSection,
    condition: str | None,
    users: list[Fact] | None = None,
) -> list[tuple[int, int]]:
    """The chosen sentence with the sentences right before and after it that give its motive, when
    it has none, in text order, within :data:`REASONING_WORDS`: both when they fit, else the one
    after ("I stop. This is because …"), else the one before ("I judged I was ahead. I held my speed.").
    One before is a reason (a judgement, a wish, a risk weighed), not a habit of looking or
    signalling with its own purpose ("I glance right to prevent …"), unless it is about the same
    action; a sentence put first must stand alone, one after it may refer to the one before."""
    motive = _MOTIVE_EN if language == "en" else _MOTIVE_ZH
    main = chosen[0]
    if motive.search(text[main[0] : main[1]]):
        return chosen
    index = next((i for i, s in enumerate(sentences) if s[0] <= main[0] < s[1]), 0)
    near = []
    for other in (index - 1, index + 1):
        if not 0 <= other < len(sentences):
            continue
        said = text[sentences[other][0] : sentences[other][1]]
        same = _acts(said, language, action, options, condition) > 0 and motive.search(said)
        after_motive = other > index and motive.search(said)
        if after_motive or same or ((other > index or language == "en") and _gives_motive(said, language)):
            near.append(sentences[other])
    after = [s for s in near if s[0] > main[0]]
    before = [s for s in near if s[0] < main[0]]
    for extra in [x for x in ([*before, *after] if before and after else [], after, before) if x]:
        group = sorted([main, *extra])
        said = [_say(text, s, sentences, language, i == 0, users) for i, s in enumerate(group)]
        if words(_join(said, language)) <= REASONING_WORDS and all(
            whole_sentence(x, language, alone=i == 0) for i, x in enumerate(said)
        ):
            return group
    return chosen


def render_reasoning(
    text: str,
    language: str,
    action: str,
    options: DemosSection,
    condition: str | None,
    users: list[Fact] | None = None,
) -> tuple[str, list[tuple[int, int]], str | None]:
    """The Reasoning, the spans of the sentences it was made from, and why none could be made.
    ``users``: the road users the Situation may state, that a sentence's opening pronoun may stand for."""
    sentences = _sentences(text, language)
    scored = [(_acts(text[s:e], language, action, options, condition), (s, e)) for s, e in sentences]
    best = max((c for c, _ in scored), default=0.0)
    if best <= 0:
        return "", [], f"no whole sentence states the action {action}"

    def fits(span: tuple[int, int]) -> bool:  # a Reasoning of its own: whole, opening as one, short enough
        said = _say(text, span, sentences, language, True, users)
        # put for the agent: the sentence of the action names it ("The preference is to overtake …,
        # first checking …" names no one who acts)
        named = language != "en" or _NAMES_AGENT_EN.search(said)
        return bool(named) and whole_sentence(said, language) and words(said) <= REASONING_WORDS

    # the sentence that states the action best, whole; the next best when it needs the text before
    # it ("In such cases, I refrain …") or is too long and has no ';' part of its own that states it
    chosen: list[tuple[int, int]] | None = None
    broken = None
    for confidence, span in sorted(scored, key=lambda x: (-x[0], x[1])):
        if confidence <= 0:
            break
        if fits(span):
            chosen = [span]
            break
        broken = broken or _finish(text[span[0] : span[1]], language, True)
        for part in _pieces(text, span, language):
            if _acts(text[part[0] : part[1]], language, action, options, condition) > 0 and fits(part):
                chosen = [part]
                break
        if chosen:
            break
    if not chosen:
        if broken and words(broken) <= REASONING_WORDS:
            return "", [], "the sentence of the action is not a whole sentence: " + repr(broken)
        return "", [], f"no whole sentence stating the action {action} fits in {REASONING_WORDS} words"
    chosen = _with_motive(text, sentences, chosen, language, action, options, condition, users)
    parts = [_say(text, span, sentences, language, i == 0, users) for i, span in enumerate(chosen)]
    return _join(parts, language), chosen, None


def _join(parts: list[str], language: str) -> str:
    return (" " if language == "en" else "").join(parts)


_USER_EN = {
    "pedestrian": ("a pedestrian", "pedestrians"),
    "non_motorised": ("a non-motorised vehicle", "non-motorised vehicles"),
    "vehicle_oncoming": ("an oncoming vehicle", "oncoming vehicles"),
    "vehicle_behind": ("a following vehicle behind", "following vehicles behind"),
    "vehicle_ahead": ("a vehicle ahead", "vehicles ahead"),
    "vehicle": ("a vehicle", "vehicles"),
}
_USER_ZH = {
    "pedestrian": "行人",
    "non_motorised": "非机动车",
    "vehicle_oncoming": "对向来车",
    "vehicle_behind": "后车",
    "vehicle_ahead": "前车",
    "vehicle": "车辆",
}
_MANOEUVRE_ZH = {
    "turning": "准备转弯",
    "entering_main_road": "准备进入主路",
    "steady_straight": "稳速直行",
    "straight_accelerating": "在直道上加速",
    "lane_change_overtake": "准备变道超车",
    "u_turn": "准备掉头",
    "crossing_intersection": "正在通过路口",
    None: "正在行驶",
}
_PLURAL = re.compile(r"(?:s|people|children|kids)$")


def phrase(fact: Fact, condition: str | None, language: str = "en") -> str:
    """A fact in the framework's state vocabulary."""
    if language != "en":
        return _phrase_zh(fact, condition)
    if fact.kind == "manoeuvre":
        if fact.source == "condition":
            return MANOEUVRE.get(condition, MANOEUVRE[None])
        return f"preparing to turn {fact.side}"
    if fact.kind in _USER_EN:
        plural = bool(fact.noun and _PLURAL.search(fact.noun) and fact.noun not in ("bus", "traffic"))
        if fact.noun == "traffic" and fact.kind == "vehicle":
            return "there is no traffic" if fact.negated else "there is traffic"
        if fact.negated:
            return "there are no " + _USER_EN[fact.kind][1]
        head = ("there are " + _USER_EN[fact.kind][1]) if plural else ("there is " + _USER_EN[fact.kind][0])
        where = {"left": "on the left", "right": "on the right"}.get(fact.side or "", "")
        tail = [w for w in ("approaching" if fact.approaching else "", where) if w]
        if fact.distance:
            tail.append(f"{fact.distance} away")
        if fact.speed is not None:
            tail.append(f"at {fact.speed} km/h")
        return " ".join([head, *tail])
    if fact.kind == "light":
        return f"the traffic light is {fact.colour}" if fact.colour else "there is a traffic light"
    if fact.kind == "lane_change":
        if fact.possible:
            return f"a {fact.side} lane change is possible" if fact.side else "a lane change is possible"
        return "a lane change is not possible"
    return f"the speed limit is {fact.speed} km/h"


def _phrase_zh(fact: Fact, condition: str | None) -> str:
    if fact.kind == "manoeuvre":
        return (
            _MANOEUVRE_ZH.get(condition, "正在行驶")
            if fact.source == "condition"
            else f"准备{'左' if fact.side == 'left' else '右'}转"
        )
    if fact.kind in _USER_ZH:
        if fact.negated:
            return "没有" + _USER_ZH[fact.kind]
        where = {"left": "左侧", "right": "右侧"}.get(fact.side or "", "")
        extra = "".join(
            x for x in (f"{fact.distance}外" if fact.distance else "", "正在靠近" if fact.approaching else "") if x
        )
        return f"{where}有{_USER_ZH[fact.kind]}{extra}"
    if fact.kind == "light":
        return {"red": "红灯", "green": "绿灯", "yellow": "黄灯"}.get(fact.colour or "", "前方有红绿灯")
    if fact.kind == "lane_change":
        return "可以变道" if fact.possible else "无法变道"
    return f"限速{fact.speed}公里"


def _situation(facts: list[Fact], condition: str | None, language: str) -> str:
    if language != "en":
        body = "，".join(phrase(f, condition, "zh") for f in facts[1:])
        return f"智能车{phrase(facts[0], condition, 'zh')}" + (f"，{body}" if body else "") + "。"
    head = f"The agent car is {phrase(facts[0], condition)}"
    rest = [phrase(f, condition) for f in facts[1:]]
    if not rest:
        return head + "."
    if len(rest) == 1:
        return f"{head}, and {rest[0]}."
    return f"{head}, {', '.join(rest[:-1])}, and {rest[-1]}."


def _scene(facts: list[Fact], condition: str | None, language: str) -> list[Fact]:
    """The facts the Situation states within its word limit: one per kind, in text order."""
    kept = [facts[0]]
    seen: set[tuple] = set()
    specific = {f.kind for f in facts if f.kind.startswith("vehicle_")}
    for fact in facts[1:]:
        key = (fact.kind, fact.negated)
        if fact.kind == "vehicle" and specific and not fact.negated:
            continue  # "a vehicle ahead" already says there are vehicles
        said = phrase(fact, condition, language)
        if key in seen or said in {phrase(k, condition, language) for k in kept}:
            continue
        if words(_situation([*kept, fact], condition, language)) <= SITUATION_WORDS:
            kept.append(fact)
            seen.add(key)
    return kept


def _scene_facts(
    text: str, language: str, condition: str | None, sentences: list[tuple[int, int]], used: list[tuple[int, int]]
) -> list[Fact]:
    """The Situation's facts: of the Reasoning's sentences and the others that state no other case."""
    branch = _BRANCH_EN if language == "en" else _BRANCH_ZH
    allowed = [s for s in sentences if any(s[0] <= u[0] < s[1] for u in used) or not branch.search(text[s[0] : s[1]])]
    if used:  # a ';' part chosen alone: the sentence's other parts are other cases
        allowed = [s for s in allowed if not any(s[0] <= u[0] < s[1] for u in used)] + used
    return _scene(extract_facts(text, language, condition, allowed), condition, language)


def render(
    text: str, language: str, condition: str | None, action: str, options: DemosSection | None = None
) -> Rendered:
    """Situation and Reasoning of a unit's ``text`` in the framework's words (see the module doc)."""
    options = options or DemosSection()
    sentences = _sentences(text, language)
    # a pronoun of the Reasoning may stand for a road user the Situation states: first any the
    # unit states, then (should the Situation leave one out) only those the Situation kept
    users = [f for f in extract_facts(text, language, condition) if f.kind in NOUN_EN]
    for _ in range(3):
        reasoning, used, problem = render_reasoning(text, language, action, options, condition, users)
        facts = _scene_facts(text, language, condition, sentences, used)
        referents = {referent(text, s, sentences, users)[1] for s in used} - {None}
        if language != "en" or referents <= set(facts):
            break
        users = [f for f in users if f in facts]
    else:  # never settled: no pronoun stands for anything
        reasoning, used, problem = render_reasoning(text, language, action, options, condition)
        facts = _scene_facts(text, language, condition, sentences, used)
    situation = _situation(facts, condition, language)
    thin = None
    if problem is None and len(facts) == 1:
        # true but bare ("The agent car is preparing to turn right."): kept, ranked after a fuller scene
        thin = "states only the manoeuvre: the text names no road user, light or lane"
    checked = check_facts(facts, text, condition, language)
    if checked:  # never expected: extraction and check read the same patterns
        problem = "fact check: " + "; ".join(checked)
    return Rendered(situation, reasoning, tuple(facts), problem, thin)
