"""The framework's third-person frame: a driver's "I slowed down" as "the agent car slowed down".

The alignment framework's own demonstrations speak of the car it drives in the third person
("The agent car is preparing to turn right, …"). :func:`agent_frame` rewrites an English
Situation or Reasoning from the driver's first person into that frame by rule:

* the driver as subject (``I``, ``we``) becomes "the agent car" at its first mention in a
  sentence and "it" after that; ``me`` / ``us`` → "it", ``my`` / ``our`` → "its" (at the
  sentence's first mention "the agent car's": "My speed drops" → "The agent car's speed drops"), ``myself`` →
  "itself", ``mine`` → "its own";
* contractions are opened: ``I'm`` → "is", ``I've`` → "has", ``I'll`` → "will", ``I'd`` →
  "would" (or "had" before a past participle);
* a present-tense verb after the subject (past the adverbs in between: ``I usually look``) agrees
  with it: ``am`` → "is", ``have`` → "has", ``do`` → "does", ``don't`` → "doesn't", ``go`` →
  "goes", ``look`` → "looks", ``try`` → "tries"; past tenses, modals and ``was`` stay;
* quoted speech ("You go first, I'll follow.") is left as it was said.

Only the words the driver said about themselves change; everything else is kept byte for byte.
"""

from __future__ import annotations

import re

AGENT = "the agent car"

_ADVERBS = frozenset(
    "always usually often generally typically normally first then also just never only still mainly primarily "
    "actively constantly continually habitually really simply immediately quickly slowly gently carefully "
    "definitely probably sometimes rarely seldom basically actually even already again further directly "
    "slightly certainly personally intentionally automatically".split()
)
_MODALS = frozenset("can could will would shall should may might must".split())
PAST_IRREGULAR = frozenset(
    "was were had did went saw came took made got kept held let put felt thought knew left drove gave found "
    "told began ran sat stood set cut hit brought bought caught taught fought chose rode spent lost meant met "
    "paid sent built understood became broke spoke woke wrote threw drew grew flew swung stuck led read "
    "heard slowed could would should might".split()
)
#: verbs a driver joins to the first with "and" / "then": "I signal and then stop"
VERBS = frozenset(
    "stop slow brake look check signal turn wait accelerate go move change merge keep drive let yield pass press "
    "ease release follow observe watch glance proceed continue overtake return start try make take use give stay "
    "pull steer switch decide see lift put cover hold maintain adjust scan assess judge enter leave approach begin "
    "reduce speed edge coast rely focus decelerate tend proceed gauge wait return honk inch merge wish prefer keep "
    " pay judge estimate determine confirm ensure glance".split()
)
#: the driver's body is not the car's: "my foot" → "the driver's foot"
_BODY = frozenset("foot feet hand hands head eyes eye shoulder shoulders body leg legs arm arms neck".split())
#: the first words of a phrase that leads into the sentence's subject ("After checking my mirrors, I …")
_LEADING_PHRASE = frozenset("after before while when whenever upon on once with without having as".split())
_PREPOSITIONS = frozenset("of to in on at behind beside near from with for by past around into onto ahead".split())
_SUBORDINATORS = frozenset("when if because that which who as while until unless since so whether where".split())
_PRESENT_IRREGULAR = {"am": "is", "have": "has", "do": "does", "go": "goes", "are": "is", "don't": "doesn't"}
_PRESENT_IRREGULAR |= {"don’t": "doesn’t"}
#: present tenses that end like a past one: "I proceed there"
_PRESENT_IN_ED = frozenset("proceed exceed succeed need speed feed heed bleed breed embed shed".split())
_PARTICIPLE = re.compile(r"^(?:\w+ed|been|done|gone|seen|taken|made|got|kept|had|felt|left|driven|given)$")
_TOKEN = re.compile(r"[A-Za-z]+(?:['’][A-Za-z]+)?|[^A-Za-z]+")
#: quoted speech, left as it was said
QUOTED = re.compile(r"\"[^\"]*\"|“[^”]*”")
_SENTENCE_END = re.compile(r"[.!?;:]\s*$")


def _third_person(verb: str) -> str:
    lowered = verb.lower()
    if lowered in _PRESENT_IRREGULAR:
        return _keep_case(verb, _PRESENT_IRREGULAR[lowered])
    if re.search(r"(?:s|sh|ch|x|z|o)$", lowered):
        return verb + "es"
    if re.search(r"[^aeiou]y$", lowered):
        return verb[:-1] + "ies"
    return verb + "s"


def _agent(start: bool) -> str:
    """The agent car's name, capitalised at a sentence's start."""
    return AGENT[0].upper() + AGENT[1:] if start else AGENT


def _keep_case(original: str, replacement: str) -> str:
    return replacement[0].upper() + replacement[1:] if original[:1].isupper() else replacement


def _is_present(word: str) -> bool:
    lowered = word.lower()
    if lowered in _PRESENT_IRREGULAR:
        return True
    if lowered in _MODALS or lowered in PAST_IRREGULAR or lowered in _ADVERBS:
        return False
    if lowered in _PRESENT_IN_ED:
        return True
    if lowered.endswith(("ed", "ing", "ly")) or not lowered.isalpha():
        return False
    return True


_SUBJECTS = {"i": "", "we": "", "i'm": " is", "we're": " is", "i've": " has", "we've": " has", "i'll": " will"}
_SUBJECTS |= {"we'll": " will", "i'd": " \x00d", "we'd": " \x00d"}  # \x00d: would / had, by the next word
_POSSESSIVES = {"me": "it", "us": "it", "myself": "itself", "ourselves": "itself", "mine": "its own", "ours": "its own"}


class _Rewriter:
    """One pass over a stretch of text outside quotes, token by token."""

    def __init__(self, tokens: list[str], mentioned: bool, sentence_start: bool) -> None:
        self.tokens = tokens
        self.out: list[str] = []
        self.mentioned = mentioned  # "the agent car" said in this sentence: "it" from now on
        self.sentence_start = sentence_start
        self.agree = False  # the next verb agrees with a third-person subject
        self.coordinated = False  # a verb agreed: "… and then stop" agrees too
        # a clause of its own ("judges if the car is far away", "waits for it to pass") suspends the
        # agreement; the comma that closes it gives it back: "…, and then accelerate" agrees
        self.suspended = False
        self.said = mentioned  # the agent car named in this sentence (up to its full stop, past any ';')

    def run(self) -> str:
        for index, token in enumerate(self.tokens):
            if not token:  # blanked by a phrase rewritten whole (:func:`_covered`)
                continue
            if not token[0].isalpha():
                self.out.append(token)
                if _SENTENCE_END.search(token):
                    self.mentioned, self.sentence_start, self.coordinated = False, True, False
                    self.suspended = False
                    self.said = self.said and not re.search(r"[.!?]", token)
                elif "," in token and self.suspended:
                    self.coordinated, self.suspended = True, False
                continue
            start, self.sentence_start = self.sentence_start, False
            word = token.lower().replace("’", "'")
            self._settle_would(word)
            self.out.append(self._word(index, token, word, start))
        return "".join(self.out).replace(" \x00d", " would")

    def _settle_would(self, word: str) -> None:
        last = next((i for i in range(len(self.out) - 1, -1, -1) if self.out[i].strip()), None)
        if last is not None and self.out[last].endswith(" \x00d"):
            self.out[last] = self.out[last][:-3] + (" had" if _PARTICIPLE.match(word) else " would")

    def _word(self, index: int, token: str, word: str, start: bool) -> str:
        if word in _SUBJECTS:
            subject = "it" if self.mentioned else AGENT
            self.mentioned, self.said, self.agree = True, True, word in ("i", "we")
            return (subject[0].upper() + subject[1:] if start else subject) + _SUBJECTS[word]
        if word in ("me", "us") and not self.said:  # "A slow car makes me impatient": "it" has no referent yet
            self.mentioned = self.said = True
            return _agent(start)
        if word in _POSSESSIVES:
            return _keep_case(token, _POSSESSIVES[word])
        if word in ("my", "our"):
            return self._possessive(index, token, start)
        if self.agree:
            if word in _ADVERBS or (word.endswith("ly") and len(word) > 4):
                return token
            self.agree = False
            if _is_present(token):
                self.coordinated = True
                return _third_person(token)
        if self.coordinated and word in VERBS and self._after_conjunction():
            return _third_person(token)
        if word in _SUBORDINATORS or word in ("he", "she", "they", "it", "you", "there", "to"):
            # another clause, with a subject of its own, or an infinitive ("tries to brake and slow down")
            self.suspended = self.suspended or self.coordinated
            self.coordinated = False
        return token

    def _possessive(self, index: int, token: str, start: bool) -> str:
        """``my`` / ``our``: the agent car's, its, itself, or a phrase rewritten whole."""
        following = self.tokens[index + 2].lower() if index + 2 < len(self.tokens) else ""
        if following in ("foot", "feet") and (covered := _covered(self.tokens, index)):
            return covered
        if following == "foot" and (floored := self._foot_down(index)):
            return floored
        if following in ("car", "vehicle") and index + 1 < len(self.tokens) and self.tokens[index + 1] == " ":
            # "my car" is the agent car itself, not a car it owns
            self.tokens[index + 1] = self.tokens[index + 2] = ""
            previous = next((t.strip().lower() for t in reversed(self.out) if t.strip()), "")
            own = "it" if previous in _PREPOSITIONS or previous in _SUBORDINATORS else "itself"
            subject = own if self.said else _agent(start)
            self.mentioned = self.said = True
            return subject
        if following in _BODY:
            return _keep_case(token, "the driver's")
        if not self.mentioned and self._subject_follows(index):
            # "After checking my mirrors, I moved over": "its mirrors, the agent car moved over"
            return _keep_case(token, "its")
        if not self.mentioned:  # "My speed also decreases": "its" would have no referent yet
            self.mentioned = True
            return _agent(start) + "'s"
        return _keep_case(token, "its")

    def _foot_down(self, index: int) -> str | None:
        """``put my foot down`` (accelerated hard) as "pressed hard on the accelerator", in the
        tense of the verb it is joined to ("… and slipped into the gap"); the phrase's tokens go."""
        if "".join(self.tokens[index + 3 : index + 5]) != " down":
            return None
        last = next((i for i in range(len(self.out) - 1, -1, -1) if self.out[i].strip()), None)
        if last is None or self.out[last].lower() not in ("put", "puts", "putting"):
            return None
        put = self.out[last].lower()
        rest = [t.lower() for t in self.tokens[index + 5 :] if t.strip() and t[0].isalpha()]
        joined = rest[1] if len(rest) > 1 and rest[0] in ("and", "then") else ""
        if joined:
            past = joined.endswith("ed") or joined in PAST_IRREGULAR
        else:  # the tense of the clause's other verbs; said alone, a narrative past
            past = not any(w in ("is", "are", "am", "do", "does", "have", "has") for w in rest)
        past = put == "put" and past
        verb = {"puts": "presses", "putting": "pressing"}.get(put, "pressed" if past else "presses")
        self.coordinated = self.coordinated or verb == "presses"  # "… and go" agrees too
        self.out[last] = _keep_case(self.out[last], verb)
        for position in range(index + 1, index + 5):
            self.tokens[position] = ""
        return "hard on the accelerator"

    def _subject_follows(self, index: int) -> bool:
        """Whether the driver is the subject later in the same clause, after a comma: the
        possessive before it can point forward."""
        opening = ""
        for token in reversed(self.out):
            if _SENTENCE_END.search(token):
                break
            if token.strip() and token[0].isalpha():
                opening = token.lower()
        if not (opening in _LEADING_PHRASE or opening.endswith("ing")):
            return False  # "My mirror shows a car, so I wait": the possessive is the sentence's own subject
        comma = False
        for token in self.tokens[index + 1 :]:
            if _SENTENCE_END.search(token):
                return False
            comma = comma or "," in token
            if comma and token.lower() in ("i", "we"):
                return True
        return False

    def _after_conjunction(self) -> bool:
        words = [t.strip().lower() for t in self.out if t.strip()]
        while words and words[-1] in _ADVERBS:
            words.pop()
        return bool(words) and words[-1] in ("and", "or", "then", "but", ",")


#: "my foot on the brake": the agent has no foot, it covers the pedal
_FOOT_ON = re.compile(r"(?:resting |hovering |lightly |gently )?(?:on|over) the (brake|accelerator|gas pedal|gas)\b")


def _covered(tokens: list[str], index: int) -> str | None:
    """``my foot on the brake`` after ``keeping`` / ``with`` as "light pressure on the brake" (``my foot
    resting on the brake``: "the brake covered"); the tokens it replaces are blanked."""
    before = "".join(tokens[max(0, index - 2) : index]).strip().lower()
    if before not in ("keep", "keeping", "keeps", "kept", "with"):
        return None
    rest = "".join(tokens[index + 3 :])
    lead = len(rest) - len(rest.lstrip())
    match = _FOOT_ON.match(rest[lead:])
    if not match:
        return None
    consumed, position = lead + match.end(), index + 3
    while consumed > 0 and position < len(tokens):  # blank the tokens the phrase covers
        consumed -= len(tokens[position])
        tokens[position] = ""
        position += 1
    tokens[index + 1] = tokens[index + 2] = ""
    if match.group(0).startswith(("resting", "hovering")):  # a foot at rest on the pedal covers it
        return f"the {match.group(1)} covered"
    return f"light pressure on the {match.group(1)}"


def _rewrite_plain(text: str, mentioned: bool) -> tuple[str, bool]:
    rewriter = _Rewriter(_TOKEN.findall(text), mentioned, not mentioned and not text[:1].isspace())
    return rewriter.run(), rewriter.mentioned


def agent_frame(text: str) -> str:
    """``text`` with the driver's first person rewritten into "the agent car" (see the module doc)."""
    if not text:
        return text
    pieces: list[str] = []
    position = 0
    mentioned = False
    for quote in QUOTED.finditer(text):
        plain, mentioned = _rewrite_plain(text[position : quote.start()], mentioned)
        pieces.extend([plain, quote.group(0)])
        position = quote.end()
    plain, _ = _rewrite_plain(text[position:], mentioned)
    pieces.append(plain)
    return "".join(pieces)


def agent_situation(situation: str, label: str) -> str:
    """A Situation in the agent frame: the condition label kept, the circumstances rewritten."""
    prefix = label + ": "
    if situation.startswith(prefix):
        body = agent_frame(situation[len(prefix) :])
        return prefix + (body[:1].upper() + body[1:])
    return agent_frame(situation)
