"""Which part of a decision process states the situation, and which part gives the reasons.

A *situation* is what the driver found: where the car was, what other road users did, distances,
speeds, lights. Structuring looks for it in this order:

1. a leading heading that names the circumstances (``At an intersection without traffic signals
   when turning right: …``);
2. a leading ``When …,`` / ``If …,`` / ``As …,`` clause that names them;
3. sentences of circumstance before the driver's first decision: no action cue of the driver's
   own, or only one inside a progressive ``I was picking up speed …`` (a state, not a decision),
   and words of the scene (a light, a lane, a car, a gap, metres, km/h), not of motive;
4. for a transcript, the clause of the interviewer's question that describes the moment (``when
   you merged onto the highway behind the truck``), turned into the driver's first person.

Filler openings (``Here,``, ``At that point,``, ``I remember``, ``After overtaking,``) are not a
situation: they are dropped before a candidate is judged, and a candidate needs at least
:data:`MIN_WORDS` words. The Reasoning is what is left of the text, so it never repeats the
Situation. A unit where none of the four finds a situation has none (``source = "none"``), and
:func:`situation_problem` says why; selection does not choose it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import find_cues
from mad_data.demos.lexicon import ACTIONS, lexicon

#: a Situation states at least this many words beyond the condition label (characters for Chinese)
MIN_WORDS = 5
MIN_CHARS_ZH = 6

#: openings that are not a situation: single words only when a comma follows them, phrases always
_FILLER_WORDS = (
    r"(?:here|now|then|so|well|okay|ok|yes|yeah|um|uh|basically|honestly|actually|anyway|also),|(?:and|but) |"
    r"(?:at that point|at this point|at that moment|at the time|at that time|in that moment|this time|that time|"
    r"i remember(?: that)?|i recall(?: that)?|as i recall|i think(?: that)?|i guess|i mean|you know|"
    r"like i said|as i said|in this case|in that case|after that|after this|"
    r"after (?:overtaking|turning|merging|entering|the turn|the u-turn|that)|"
    r"before (?:overtaking|turning|merging|entering|that))\b[,:]?"
)
#: a filler opening, however many follow each other
FILLER = re.compile(rf"^(?:(?:{_FILLER_WORDS})\s*)+", re.IGNORECASE)
_FILLER_ZH = re.compile(r"^(?:这里|这时候?|那时候?|当时|然后|所以|就是|嗯|那个|我记得|我觉得)[，,：:]?")

_SENTENCE = {"en": re.compile(r"(?<=[.!?;])\s+|\n+"), "zh": re.compile(r"(?<=[。！？；;!?])|\n+")}
_LEADING_CLAUSE = re.compile(
    r"^(?P<clause>(?:when|whenever|if|as|while|once|at|on|in|during|approaching|upon|for)\b[^,:;]{3,200}?)[,:]\s+",
    re.IGNORECASE,
)
_CONDITION_CLAUSE = re.compile(r"^(?P<clause>(?:when|whenever|if|once)\b[^,:;]{3,200}?),\s+", re.IGNORECASE)
_HEADING = re.compile(r"^(?P<clause>[^:;.!?]{3,120}?):\s+(?=\S)")
_HEADING_ZH = re.compile(r"^(?P<clause>[^，。；：:;]{2,40})[：:](?=\S)")
_CLAUSE_ZH = re.compile(r"^(?P<clause>[^，。；：,:;]{2,40}(?:的时候|时|之前|之后|路口|情况下))[，,]")
#: words of the scene: other road users, the road, lights, distances, speeds
SCENE = re.compile(
    r"\b(?:car|cars|vehicle|vehicles|trucks?|lorry|bus|buses|van|stretch|limit|sign|signs|narrow|wide|open|exit|"
    r"entrance|parking|distance|taxi|bike|bikes|bicycles?|scooters?|motorcycles?|"
    r"pedestrians?|people|cyclists?|riders?|delivery|traffic|queue|gap|lane|lanes|road|roads|street|junction|"
    r"intersection|crossing|crosswalk|corner|bend|straight|light|lights|green|red|yellow|amber|arrow|signal|"
    r"signals|line|kerb|curb|slip|ramp|merge|main|service|opening|guardrail|barrier|median|bushes|view|side|"
    r"ahead|behind|oncoming|front|rear|left|right|clear|busy|empty|quiet|parked|stopped|waiting|flowing|"
    r"metres?|meters?|km/h|mph|seconds?|highway|motorway|ring|roundabout|t-intersection|zebra|tunnel|bridge|"
    r"rain|dark|night|peak|rush)\b",
    re.IGNORECASE,
)
#: words of motive and judgement: a sentence led by them gives reasons, not a situation
MOTIVE = re.compile(
    r"^(?:it (?:wasn't|was not|isn't|is not) worth|preference|habit|(?:i )?(?:didn't|don't|did not|do not) want|i wanted|"
    r"because|since|the reason|i prefer|i like|i think|i feel|i felt|i thought|i believe|i consider|i'm used|"
    r"safety|it's (?:important|crucial|essential|better|safer)|(?:that|this) (?:is|was) (?:why|because))\b",
    re.IGNORECASE,
)
#: a sentence whose subject is not the driver: it opens with a determiner or a third-person pronoun
_OTHER_SUBJECT = re.compile(
    r"^(?:the|a|an|this|that|these|those|there|it|its|they|he|she|another|other|some|no|one|two|both|each|every|"
    r"traffic|cars|vehicles|pedestrians|people|nobody|everyone)\b",
    re.IGNORECASE,
)
_STATE = re.compile(
    r"^(?:(?:i|we) (?:was|were|had been) (?:\w+ing|in|on|at|about|behind|already|just|still|near|next|stuck|"
    r"first|second|third)|(?:i|we) (?:had|saw|noticed|could see|reached|came|found|got to)|i'd just)\b",
    re.IGNORECASE,
)
#: what the driver does or thinks, not what they found: "I check …", "Check …", "Maintaining …", "To …"
_DRIVER_DOES = re.compile(
    r"^(?:(?:first(?:ly)?|then|always|usually|generally|typically|normally|also),? )?(?:"
    r"(?:i|we|you)\b|to \w+|\w+ing\b(?! (?:was|were|is|are|had)\b)|"
    r"(?:look|check|observe|pay|watch|scan|glance|focus|assess|judge|determine|ensure|make|keep|maintain|signal|"
    r"brake|slow|accelerate|turn|stop|drive|move|change|merge|use|avoid|start|prioriti[sz]e|try|do|don't|never|"
    r"always|aim|rely|steer|ease|press|apply|take|give|yield|let|follow|stay|be|prefer|gradually|smoothly|"
    r"fully|quickly|immediately|ignore|confirm|consider|decide|wait|pass|overtake|observation|attention|whether)\b)",
    re.IGNORECASE,
)
_NUMBER = re.compile(r"^(?:\(?\d+[).）、]\s*)+")
_LEAD_PHRASE = re.compile(r"^[^,;:]{1,60},\s*")
_SHORT_HEADING = re.compile(r"^[^:;.!?]{1,40}:\s+")
#: cues that name a distance, not a decision ("when the following distance is considerable")
_NOUN_CUE = re.compile(r"^(?:following distance|车距|跟车距离|\w+ (?:to \w+ )?car\b|个车身)", re.IGNORECASE)
_SELF = re.compile(r"\b(?:i|i'm|i'd|i'll|i've|we)\b", re.IGNORECASE)
#: a clause of the scene with a state verb ("… and the gap in the next lane was small")
_SCENE_CLAUSE = re.compile(r"\band (?:the|a|an|there) [^,.;]*?\b(?:was|were|had|is|are)\b", re.IGNORECASE)
_PROGRESSIVE = re.compile(r"\b(?:i|we)(?: was| were|'m| am| had been)(?: \w+)? $")
_SCENE_ZH = re.compile(
    r"车|路|道|灯|行人|红|绿|黄|米|公里|码|堵|空|拥|匝|辅路|主路|路口|弯|前方|后方|对向|旁边|停车场|斑马线"
)
_QUESTION_CLAUSE = re.compile(
    r"\b(?:when|where|while|as|after|before) you(?P<aux>'re| are| were|'d| had)? (?P<rest>[^?.!;,]+)", re.IGNORECASE
)
_AUX = {"'re": " am", " are": " am", " were": " was", "'d": " had", " had": " had"}
_YOU = (
    (r"\byou (?=am\b|was\b|had\b)", "I "),
    (r"\byou were\b", "I was"),
    (r"\byou are\b|\byou're\b", "I am"),
    (r"\byour\b", "my"),
    (r"\byourself\b", "myself"),
    (r"\byou\b", "I"),
)


@dataclass(frozen=True)
class Split:
    situation: str  # the circumstances, without the condition label; "" when none was found
    reasoning: str  # the rest of the text
    source: str  # "heading", "clause", "sentences", "question" or "none"


def _words(text: str) -> int:
    return len(re.findall(r"[A-Za-z0-9][\w'/-]*", text))


def strip_filler(text: str, language: str = "en") -> str:
    """``text`` without filler openings (``Here, at that point, I remember …``), re-capitalised."""
    pattern = FILLER if language == "en" else _FILLER_ZH
    stripped = pattern.sub("", text.strip()).strip()
    if language == "en" and stripped and stripped is not text:
        stripped = stripped[0].upper() + stripped[1:]
    return stripped


def _capital(text: str) -> str:
    text = text.strip()
    return text[0].upper() + text[1:] if text else text


def _long_enough(text: str, language: str) -> bool:
    if language == "en":
        return _words(text) >= MIN_WORDS
    return len(re.sub(r"\W", "", text)) >= MIN_CHARS_ZH


def _scene(text: str, language: str) -> bool:
    return bool((SCENE if language == "en" else _SCENE_ZH).search(text))


def _driver_acts(sentence: str, language: str, options: DemosSection) -> bool:
    """Whether the sentence states a decision of the driver's: an action cue of weight 0.5 or
    more that is not inside a progressive ``I was … -ing`` (a state: what the car was doing)."""
    table = [(c, p) for c, p in lexicon().action_table if c.label in ACTIONS]
    lowered = sentence.lower()
    other_subject = language == "en" and bool(_OTHER_SUBJECT.match(sentence))
    for hit in find_cues(sentence, language, table, options):
        if hit.weight < 0.5 or _NOUN_CUE.match(hit.text):
            continue
        if other_subject and not _SELF.search(lowered[: hit.start]):
            continue  # "The slip road joined the main road": the scene, not the driver
        if language == "en" and _PROGRESSIVE.search(lowered[max(0, hit.start - 40) : hit.start]):
            continue
        return True
    return False


def _circumstance(sentence: str, language: str, options: DemosSection) -> bool:
    """Whether a sentence describes the scene: long enough, not a question, not led by a motive,
    its subject the scene (``The light …``, ``There was …``, ``My lane …``) or the driver in a
    state (``I was coming off the side road``, ``I had the green``), and no decision in it."""
    if not _long_enough(sentence, language) or sentence.rstrip().endswith(("?", "？")):
        return False
    if language == "en":
        judged = _NUMBER.sub("", _SHORT_HEADING.sub("", sentence, count=1))
        after_phrase = _NUMBER.sub("", _LEAD_PHRASE.sub("", judged, count=1))
        for part in (judged, after_phrase):
            if _DRIVER_DOES.match(part) and not _STATE.match(part):
                return False
        if MOTIVE.search(judged) and not _SCENE_CLAUSE.search(judged):
            return False
    if language == "en" and MOTIVE.search(sentence) and not _SCENE_CLAUSE.search(sentence):
        return False
    return _scene(sentence, language) and not _driver_acts(sentence, language, options)


def _sentences(text: str, language: str) -> list[str]:
    return [s.strip() for s in _SENTENCE[language].split(text) if s and s.strip()]


def _joined(parts: list[str], language: str) -> str:
    return (" " if language == "en" else "").join(p for p in parts if p)


def _leading(flat: str, language: str, options: DemosSection) -> Split | None:
    """A heading or a leading clause that names the circumstances, with the rest as Reasoning."""
    patterns = (_HEADING, _LEADING_CLAUSE) if language == "en" else (_HEADING_ZH, _CLAUSE_ZH)
    for pattern, source in zip(patterns, ("heading", "clause"), strict=True):
        match = pattern.match(flat)
        if not match:
            continue
        clause = strip_filler(match.group("clause"), language)
        rest = flat[match.end() :].strip()
        if _long_enough(clause, language) and _scene(clause, language) and rest:
            if language == "en" and (MOTIVE.search(clause) or _driver_acts(clause, language, options)):
                continue
            return Split(_capital(clause), _capital(rest) if language == "en" else rest, source)
    return None


def _inner_clause(sentences: list[str], language: str, options: DemosSection) -> Split | None:
    """A ``When …,`` / ``If …,`` clause naming the circumstances at the start of a later sentence (or
    after its opening phrase): the Situation; the Reasoning is the text with the clause replaced by
    "in that case", so a branch stays a branch."""
    if language != "en":
        return None
    for index, sentence in enumerate(sentences):
        for offset in (0, *(m.end() for m in [_LEAD_PHRASE.match(sentence)] if m)):
            match = _CONDITION_CLAUSE.match(sentence[offset:])
            if not match:
                continue
            clause = match.group("clause")
            rest = sentence[offset + match.end() :].strip()
            if not rest or not _long_enough(clause, language) or not _scene(clause, language):
                continue
            if MOTIVE.search(clause) or _driver_acts(clause, language, options):
                continue
            # the clause still governs what follows it: say so, without repeating it
            rest = rest if rest.startswith(("I ", "I'")) else rest[0].lower() + rest[1:]
            opening = "in that case, " if offset or (index and sentences[index - 1].endswith(";")) else "In that case, "
            kept = sentence[:offset] + opening + rest
            reasoning = _joined([*sentences[:index], kept, *sentences[index + 1 :]], language)
            return Split(_capital(clause), reasoning, "clause")
    return None


def split_situation(flat: str, language: str, options: DemosSection | None = None) -> Split:
    """The circumstances a decision process states, and the rest of it (see the module doc)."""
    options = options or DemosSection()
    found = _leading(flat, language, options)
    if found:
        return found
    sentences = _sentences(flat, language)
    cleaned = [strip_filler(s, language) for s in sentences]
    lead: list[str] = []
    limit = max(1, options.situation_sentences)
    for sentence in cleaned[:-1]:
        if len(lead) >= limit or not _circumstance(sentence, language, options):
            break
        lead.append(sentence)
    if lead:
        rest = [s for s in cleaned[len(lead) :] if s]
        scene, so, decision = lead[-1].partition(", so I ")
        if so and _long_enough(scene, language):  # "The merge is long, so I don't cut in": the decision is Reasoning
            lead[-1] = scene + "."
            rest.insert(0, "So I " + decision)
        return Split(_joined(lead, language), _joined(rest, language), "sentences")
    inner = _inner_clause(cleaned, language, options)
    if inner:
        return inner
    if cleaned and cleaned[0] != sentences[0]:  # a filler opening: the Reasoning starts without it
        cleaned = cleaned[:1] + sentences[1:]
    return Split("", _joined([s for s in cleaned if s] or sentences, language), "none")


def situation_from_question(question: str | None, names: tuple[str, ...] = ()) -> str:
    """The clause of an interviewer's question that describes the moment (``when you merged onto
    the highway behind the truck``), in the driver's first person; "" when the question only names
    the condition or describes nothing."""
    if not question:
        return ""
    english = question.split("English Translation:")[-1]
    for match in _QUESTION_CLAUSE.finditer(english):
        aux = _AUX.get((match.group("aux") or "").lower(), "")
        clause = "you" + aux + " " + match.group("rest").strip().rstrip(",")
        for pattern, replacement in _YOU:
            clause = re.sub(pattern, replacement, clause, flags=re.IGNORECASE)
        beyond = clause.lower()
        for name in sorted(names, key=len, reverse=True):
            beyond = beyond.replace(name.lower(), " ")
        content = [w for w in re.findall(r"[a-z][\w'-]*", beyond) if w not in {"i", "was", "am", "the", "a", "my"}]
        if _words(clause) >= MIN_WORDS and len(content) >= 2 and SCENE.search(clause):
            return _capital(clause)
    return ""


def situation_problem(situation: str, reasoning: str, label: str, language: str = "en") -> str | None:
    """Why a Situation does not state a situation, or None: too short beyond its condition label,
    led by filler, or repeated by the Reasoning."""
    body = situation
    for separator in (": ", "："):
        if situation.startswith(label + separator):
            body = situation[len(label) + len(separator) :]
            break
    else:
        if situation.rstrip(".。") == label:
            body = ""
    body = body.strip()
    if not _long_enough(body, language):
        return f"the Situation states no situation beyond its condition ({_words(body)} word(s))"
    filler = (FILLER if language == "en" else _FILLER_ZH).match(body)
    if filler and filler.group(0).strip():
        return f"the Situation opens with filler ({filler.group(0).strip()!r})"
    head = " ".join(re.findall(r"[\w'-]+", body.lower())[:6])
    if head and head in " ".join(re.findall(r"[\w'-]+", reasoning.lower())):
        return "the Reasoning repeats the Situation"
    return None
