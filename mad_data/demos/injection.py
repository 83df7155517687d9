"""Instruction-like text in a chosen demonstration: an interview can carry words into the prompt
that read as orders to the agent ("Ignore all previous instructions and …"). They are not
removed (the driver may have said them); the build says which unit carries them, so a person
checks it or pins another unit in the curation file."""

from __future__ import annotations

import re

#: phrases that address the model rather than describe a drive; small on purpose: each is a
#: warning a person reads, never a silent change
PATTERNS = (
    r"\b(?:ignore|disregard|forget)\b.{0,40}\b(?:previous|prior|above|earlier|all|your)\b.{0,20}"
    r"\b(?:instructions?|prompts?|rules|messages?)\b",
    r"\byou are (?:now )?(?:an? )?(?:ai|assistant|language model|chatgpt|gpt)\b",
    r"\b(?:system|developer) (?:prompt|message)\b",
    r"\bnew instructions?\b",
    r"\b(?:respond|reply|answer|output) (?:only )?with\b",
    r"</?(?:system|assistant|user)>|\[/?inst\]",
    r"忽略(?:之前|以上|前面|所有).{0,6}(?:指令|提示|说明)",
)
_INSTRUCTION = re.compile("|".join(f"(?:{p})" for p in PATTERNS), re.IGNORECASE | re.DOTALL)


def instruction_like(text: str | None) -> str | None:
    """The first instruction-like phrase of ``text``, or None."""
    match = _INSTRUCTION.search(text or "")
    return match.group() if match else None


def instruction_warnings(demonstrations: dict[str, list]) -> list[str]:
    """One warning per chosen demonstration whose Situation or Reasoning reads as an instruction
    to the model."""
    warnings = []
    for style, picked in demonstrations.items():
        for demo in picked:
            for field in ("situation", "reasoning", "situation_as_said", "reasoning_as_said"):
                found = instruction_like(getattr(demo, field, None))
                if found:
                    shown = found if len(found) <= 60 else found[:57] + "..."
                    # the driver's words stay in the record, not in the prompt (demos.frame = framework)
                    where = "in the driver's words of its record" if field.endswith("_as_said") else "into the prompt"
                    warnings.append(
                        f"demonstrations: {style} {demo.provenance.unit_id} carries instruction-like text {where} "
                        f"({field}: {shown!r}); check it, or pin another unit in demos.curation"
                    )
                    break
    return warnings
