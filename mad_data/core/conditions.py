"""The study's conditions: alignment method × driving style, as two-letter codes.

Eight are run: DC DN DR FC FN FR MC MR. There is no MN: multi-alignment always aligns to a
style. A folder may be named by the code (``DC``, any case) or spelled out as
``<method>-<style>`` (``demonstrations-cautious``, ``multi-alignment-risky``, ``feedback-not-aligned``).
"""

from __future__ import annotations

import re

METHODS = {"D": "demonstrations", "F": "feedback", "M": "multi-alignment"}
STYLES = {"C": "cautious", "N": "not-aligned", "R": "risky"}
#: the study's conditions, in the order tables and figures use
CONDITIONS = ("DC", "DN", "DR", "FC", "FN", "FR", "MC", "MR")

_METHOD_WORDS = {
    "d": "D",
    "demo": "D",
    "demos": "D",
    "demonstration": "D",
    "demonstrations": "D",
    "f": "F",
    "feedback": "F",
    "m": "M",
    "multi": "M",
    "multialignment": "M",
    "multi-alignment": "M",
    "multi_alignment": "M",
}
_STYLE_WORDS = {
    "c": "C",
    "cautious": "C",
    "careful": "C",
    "r": "R",
    "risky": "R",
    "n": "N",
    "notaligned": "N",
    "not-aligned": "N",
    "not_aligned": "N",
    "none": "N",
}


def parse_condition(name: str) -> str | None:
    """The code of a condition named ``name`` (``DC``, ``dc``, ``demonstrations-cautious``), or
    None when it names none of the study's conditions."""
    text = name.strip()
    if text.upper() in CONDITIONS:
        return text.upper()
    match = re.fullmatch(r"(.+?)[-_ ]+((?:not[-_ ]?aligned)|[a-z]+)", text.lower())
    if not match:
        return None
    method = _METHOD_WORDS.get(match.group(1))
    style = _STYLE_WORDS.get(match.group(2).replace(" ", "-"))
    if method is None or style is None:
        return None
    code = method + style
    return code if code in CONDITIONS else None


def method_of(code: str) -> str:
    return METHODS[code[0]]


def style_of(code: str) -> str:
    return STYLES[code[1]]


def condition_order(code: str) -> int:
    return CONDITIONS.index(code)


def expected_names() -> str:
    return ", ".join(CONDITIONS) + " (or <method>-<style>, e.g. demonstrations-cautious)"
