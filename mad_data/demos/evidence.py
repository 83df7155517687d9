"""A demonstration's style evidence: the cues of its own style that the unit's text states, each
quoted with its language and character span, for the provenance (issue 22 point 3).

A negated cue ("don't cut in", 不往里切) weighs nothing and is no evidence; a unit with no cue of
its style is chosen on its driver's label alone, and its evidence list is empty."""

from __future__ import annotations

from mad_data.core.options.demos import DemosSection
from mad_data.demos.cues import find_cues
from mad_data.demos.lexicon import lexicon
from mad_data.interviews.model import InterviewUnit


def style_evidence(unit: InterviewUnit, style: str, options: DemosSection | None = None) -> tuple[dict, ...]:
    """The ``style`` cues of ``unit`` (English text first, then Chinese), as
    ``{"cue", "language", "start", "end"}`` with the quote exactly as the text writes it."""
    options = options or DemosSection()
    table = lexicon().style_table
    found = []
    for language, text in (("en", unit.text_en), ("zh", unit.text_zh)):
        if text is None:  # no such translation: no cue in it
            continue
        for hit in find_cues(text, language, table, options, alone=language == "zh" and not unit.text_en):
            if hit.label == style and hit.weight > 0:
                found.append(
                    {"cue": text[hit.start : hit.end], "language": language, "start": hit.start, "end": hit.end}
                )
    return tuple(found)
