"""The bilingual cue lexicon, as data: ``lexicon.toml`` beside this module.

Each cue is a regular expression with an action (or a style) and a weight; the clause patterns
say when a cue's weight is scaled down (conditional, motive, another road user, hedge) or up (a
conclusion). The file is read and compiled once, on first use (:func:`lexicon`), so importing
the demonstrations package costs no regex compilation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Literal

from mad_data.core.errors import InputError
from mad_data.core.files import parse_toml
from mad_data.core.records import Action

STYLES = ("cautious", "risky")
ACTIONS = tuple(a.value for a in Action)
UNMAPPED = "unmapped"
LEXICON_FILE = "lexicon.toml"
_LANGUAGES = ("en", "zh")
_SCOPES = ("alone", "beside")


@dataclass(frozen=True)
class Cue:
    label: str  # an action, "observe", "position" or "signal" (action lexicon); "risky"/"cautious" (style)
    pattern: str
    weight: float
    language: Literal["en", "zh"]
    priority: int = 1  # 0: negated/specific phrases, matched first; 1: phrases; 2: single words
    #: "alone": the cue counts only in Chinese read alone (a Chinese-only unit), "beside": only in Chinese
    #: read beside its English translation (the bilingual units, whose English reading is kept as
    #: measured); "": always
    scope: str = ""


#: a lexicon table: each cue with its compiled pattern, in the file's order
CueTable = list[tuple[Cue, re.Pattern]]


@dataclass(frozen=True)
class Lexicon:
    action_cues: tuple[Cue, ...]
    style_cues: tuple[Cue, ...]
    action_table: CueTable
    style_table: CueTable
    #: name (``clause``, ``conditional``, ``motive``, ...) → language → compiled pattern
    patterns: dict[str, dict[str, re.Pattern]]
    prepositions: frozenset[str]
    determiners: frozenset[str]
    objects_zh: tuple[str, ...]
    #: driving words added to the Chinese segmenter's dictionary (mad_data.demos.clauses)
    zh_segmenter: tuple[str, ...]
    #: condition key → the action its question usually asks about
    condition_priors: dict[str, str]


def _cues(rows: list, macros: dict[str, str]) -> tuple[Cue, ...]:
    cues = []
    for label, language, pattern, weight, priority, *scope in rows:
        for name, piece in macros.items():
            pattern = pattern.replace("{" + name + "}", piece)
        if scope and scope[0] not in _SCOPES:
            raise ValueError(f"cue {pattern!r}: scope {scope[0]!r}, expected one of {', '.join(_SCOPES)}")
        cues.append(Cue(label, pattern, float(weight), language, priority, scope[0] if scope else ""))
    return tuple(cues)


def compiled(cues: tuple[Cue, ...]) -> CueTable:
    """English cues match case-insensitively (the text is lower-cased too); Chinese as written."""
    return [(cue, re.compile(cue.pattern, re.IGNORECASE if cue.language == "en" else 0)) for cue in cues]


def parse_lexicon(text: str, source: str = LEXICON_FILE) -> Lexicon:
    """A lexicon from the text of a lexicon file; a malformed one raises InputError."""
    data = parse_toml(text, source, error=InputError)
    try:
        macros = data["macros"]
        action_cues = _cues(data["cues"]["action"], macros)
        style_cues = _cues(data["cues"]["style"], macros)
        patterns = {
            name: {language: re.compile(by_language[language]) for language in _LANGUAGES}
            for name, by_language in data["patterns"].items()
        }
        words = data["words"]
        return Lexicon(
            action_cues=action_cues,
            style_cues=style_cues,
            action_table=compiled(action_cues),
            style_table=compiled(style_cues),
            patterns=patterns,
            prepositions=frozenset(words["prepositions"]),
            determiners=frozenset(words["determiners"]),
            objects_zh=tuple(words["objects_zh"]),
            zh_segmenter=tuple(words.get("zh_segmenter", ())),
            condition_priors=dict(data["condition_priors"]),
        )
    except (KeyError, TypeError, ValueError, re.error) as exc:
        raise InputError(source, f"not a cue lexicon: {exc!r}") from None


@cache
def lexicon() -> Lexicon:
    """The package's lexicon, read and compiled once."""
    text = resources.files(__package__).joinpath(LEXICON_FILE).read_text(encoding="utf-8")
    return parse_lexicon(text)
