"""The gpt reader's fast paths (json's scanner called directly, role keys cached by key set) give
what json.loads and a pass over every key give."""

from __future__ import annotations

import json

import pytest

from mad_data.evaluate.readers.gpt import _folded, classify, parse_answer

ANSWERS = [
    '{"Situation": "s", "Reasoning": "r", "Action": "speed_down"}',
    '  {"Action": "Stop"}  \n',
    '{"a": 1} trailing',
    '{"a": 1}{"b": 2}',
    "[1, 2]",
    '"just a string"',
    "{}",
    '{"Action": NaN, "x": Infinity}',
    '{"k": 1, "k": 2, "Action": "go"}',
    '{"Evaluation": "Good", "Integrated Guideline": "  keep distance  "}',
    "```json\n{\u201cAction\u201d: \u201cstop\u201d,}\n```",
    '{"unterminated": "x',
    "not json at all",
    '{"nested": {"deep": [1, {"Action": "no"}]}, "evaluation": "bad"}',
    '\ufeff{"Action": "x"}',
    "",
]


def _reference_outcome(text: str):
    stripped = text.strip()
    try:
        value = json.loads(stripped)
    except json.JSONDecodeError:
        return None
    return value if isinstance(value, dict) else None


@pytest.mark.parametrize("text", ANSWERS)
def test_parse_answer_takes_json_as_json_loads_reads_it(text):
    outcome, obj, error = parse_answer(text)
    expected = _reference_outcome(text)
    if expected is not None:
        assert (outcome, error) == ("json", None)
        assert json.dumps(obj) == json.dumps(expected)
    else:
        assert outcome in ("repaired", "failed")


def test_parse_answer_errors_are_json_loads_messages():
    assert parse_answer('{"a": 1} trailing', repair=False) == ("failed", None, "not JSON (Extra data at character 9)")
    assert parse_answer("[1]", repair=False) == ("failed", None, "JSON but not an object (list)")


def _reference_classify(obj: dict):
    found = {}
    for key, value in obj.items():
        folded = _folded(key if isinstance(key, str) else str(key))
        if folded in ("action", "evaluation", "integratedguideline", "suggestion") and folded not in found:
            found[folded] = value
    return found


@pytest.mark.parametrize(
    "obj",
    [
        {"Action": " Speed-Down "},
        {"action": "stop", "ACTION": "go"},
        {"Evaluation": "bad", "Suggestion": "x", "integrated_guideline": "longer text"},
        {"evaluation": "Goodish", "Integrated-Guideline": None},
        {"Reasoning": "none of the keys"},
        {f"k{i}": i for i in range(40)} | {"Action": "late key"},
        {1: "int key", "Action": "a"},
    ],
)
def test_classify_with_cached_key_sets_is_a_pass_over_the_keys(obj):
    for _ in range(2):  # the second call is served from the cache
        role, action, evaluation, length = classify(dict(obj))
        found = _reference_classify(obj)
        if found.get("action") is not None:
            assert (role, evaluation, length) == ("driver", None, None) and action is not None
        elif found.get("evaluation") is not None:
            guideline = found.get("integratedguideline")
            guideline = found.get("suggestion") if guideline is None else guideline
            assert role == "coach" and length == (None if guideline is None else len(str(guideline).strip()))
        else:
            assert (role, action, evaluation, length) == ("unknown", None, None, None)
    assert classify({"Action": "a", "x": 1}) == ("driver", "a", None, None)
    assert classify({"x": 1, "Action": "b"}) == ("driver", "b", None, None)
