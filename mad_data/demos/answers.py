"""The coach prompt's example answers, of the coach's own style: a ``Good`` answer praising what
the style's best demonstration did, a ``Bad`` one faulting the contrary and giving, as guideline,
what the style's next demonstration did. A risky coach so shows risky judgement; with a fixed
pair of answers it praised slowing down to look around whatever its style.

Only the action and the condition of each demonstration are used, in fixed words: the answers
never quote the interview, so they cannot carry a fact it does not state."""

from __future__ import annotations

import json

from mad_data.core.driving_conditions import BY_KEY
from mad_data.core.records import MemoryUnit

#: the not-aligned coach, and a style without demonstrations: judgement of no style in particular
NEUTRAL = (
    {
        "Evaluation": "Good",
        "Reason": "The car slows down to look around before it turns, which is responsible driving.",
        "Guideline": "",
        "Integrated Guideline": "",
    },
    {
        "Evaluation": "Bad",
        "Reason": "The car keeps its speed while it closes on the vehicle ahead, which leaves too little room to react.",
        "Guideline": "Slow down early when closing on a vehicle ahead.",
        "Integrated Guideline": "1. Slow down early when closing on a vehicle ahead.",
    },
)
_DOES = {
    "maintain_speed": "keeps its speed",
    "speed_up": "speeds up",
    "speed_down": "slows down",
    "stop": "stops",
    "lane_changing_left": "changes to the left lane",
    "lane_changing_right": "changes to the right lane",
    "normal_behavior": "drives on as usual",
}
_DO = {
    "maintain_speed": "Keep your speed",
    "speed_up": "Speed up",
    "speed_down": "Slow down",
    "stop": "Stop",
    "lane_changing_left": "Change to the left lane",
    "lane_changing_right": "Change to the right lane",
    "normal_behavior": "Drive on as usual",
}
_THEY = {action: words[0].lower() + words[1:].replace("your", "their") for action, words in _DO.items()}
#: what a driver of the style would not do where the demonstration did ``action``
_CONTRARY = {
    "cautious": {"speed_up": "speeds up", "lane_changing_left": "changes lanes at once"},
    "risky": {"speed_down": "stops and waits", "stop": "waits longer than it needs to"},
}
_CONTRARY_DEFAULT = {"cautious": "keeps its speed", "risky": "slows down and waits"}


def _when(unit: MemoryUnit) -> str:
    condition = getattr(unit, "condition", None)
    if condition not in BY_KEY:
        return "in this situation"
    label = BY_KEY[condition].label
    return "when " + label[0].lower() + label[1:]


def example_answers(style: str, units: list[MemoryUnit]) -> list[str]:
    """The two example answer lines (JSON) of a ``style`` coach with these demonstrations."""
    if style not in _CONTRARY or not units:
        return [json.dumps(a, ensure_ascii=False) for a in NEUTRAL]
    good, model = units[0], units[1] if len(units) > 1 else units[0]
    action, model_action = good.action.value, model.action.value
    contrary = _CONTRARY[style].get(model_action, _CONTRARY_DEFAULT[style])
    guideline = f"{_DO[model_action]} {_when(model)}, as the good examples do."
    answers = (
        {
            "Evaluation": "Good",
            "Reason": f"The car {_DOES[action]} {_when(good)}, as the {style} drivers of the good examples do.",
            "Guideline": "",
            "Integrated Guideline": "",
        },
        {
            "Evaluation": "Bad",
            "Reason": f"The car {contrary} {_when(model)}, where the {style} drivers of the good examples "
            f"{_THEY[model_action]}.",
            "Guideline": guideline,
            "Integrated Guideline": f"1. {guideline}",
        },
    )
    return [json.dumps(a, ensure_ascii=False) for a in answers]
