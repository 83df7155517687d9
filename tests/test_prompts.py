"""The framework's prompt files: extraction from the six real ones, byte-exact re-injection,
insertion into and removal from not-aligned prompts, rendering, and ``mad-data prompts``."""

from __future__ import annotations

import json

import pytest

from conftest import shared
from mad_data.cli import prompts_cli
from mad_data.core.errors import InputError
from mad_data.core.records import MemoryUnit
from mad_data.demos.answers import example_answers
from mad_data.demos.prompts import (
    builtin_template,
    extract,
    inject,
    parse_prompt,
    parse_unit,
    render,
    unit_json,
)

REAL = (
    "demonstration_cautious.txt",
    "demonstration_risky.txt",
    "demonstration_not-aligned.txt",
    "feedback_cauitous.txt",
    "feedback_risky.txt",
    "feedback_not-aligned.txt",
)
UNITS = [
    MemoryUnit(
        Situation="Turning at a junction: a cyclist came up on the right.",
        Reasoning="He rides fast and may not look, so I let him go first.",
        Action="stop",
    ),
    MemoryUnit(
        Situation="Entering the main road: a gap of two car lengths.",
        Reasoning="“Quick” is fine here; I put my foot down.",
        Action="speed_up",
    ),
]


def real(name: str) -> str:
    return shared("peer-prompts", name).read_bytes().decode("utf-8")


def canonical(text: str) -> bool:
    """Every demonstration line is exactly what rendering its unit gives."""
    kind = parse_prompt(text).kind
    found = extract(text)
    return bool(found) and all(
        not e.repairs
        and e.raw == (f"Good example ({n:02d}): " if kind == "coach" else "") + unit_json(e.unit) + e.suffix
        for n, e in enumerate(found, 1)
    )


@pytest.mark.parametrize(
    "name, count, kind",
    [
        ("demonstration_cautious.txt", 4, "driver"),
        ("demonstration_risky.txt", 4, "driver"),
        ("demonstration_not-aligned.txt", 0, "driver"),
        ("feedback_cauitous.txt", 4, "coach"),
        ("feedback_risky.txt", 4, "coach"),
        ("feedback_not-aligned.txt", 0, "coach"),
    ],
)
def test_extracts_the_units_of_the_real_files(name, count, kind):
    text = real(name)
    assert parse_prompt(text).kind == kind
    found = extract(text, name)
    assert len(found) == count
    if count:
        assert [e.line for e in found] == ([61, 62, 63, 64] if kind == "driver" else [7, 8, 9, 10])


def test_real_files_actions_and_repairs():
    cautious = [e.unit.action.value for e in extract(real("demonstration_cautious.txt"))]
    assert cautious == ["speed_down", "stop", "stop", "stop"]
    risky = extract(real("demonstration_risky.txt"))
    assert [e.unit.action.value for e in risky] == ["speed_up"] * 4
    # line 61 is valid JSON, only not spaced as json.dumps spaces it: nothing to repair
    assert [e.repairs for e in risky] == [
        (),
        (),
        ("curly opening quote of Reasoning", "missing closing quote of Action"),
        (),
    ]
    assert risky[2].unit.reasoning.startswith("The agent car is aiming to merge")
    assert [e.suffix for e in risky] == [",", ",", ",", ""]
    coach = extract(real("feedback_risky.txt"))
    assert coach[0].repairs[0] == "curly quotes around a key" and "curly closing quote of Action" in coach[0].repairs
    assert coach[0].unit.situation == "The agent car is driving on the road with no obstructions ahead."
    assert coach[0].unit.reasoning.endswith("10 meter distance to the next car")
    # the driver and coach prompts of a style carry the same demonstrations
    assert [e.unit.situation for e in coach] == [e.unit.situation for e in risky]
    assert [e.unit for e in extract(real("feedback_cauitous.txt"))] == [
        e.unit for e in extract(real("demonstration_cautious.txt"))
    ]


def test_reinjecting_own_units_gives_back_the_exact_bytes():
    checked = 0
    for name in REAL:
        text = real(name)
        units = [e.unit for e in extract(text)]
        if not units:
            assert inject(text, [], "cautious") == text
            assert inject(text, [], "not-aligned") == text
            continue
        if canonical(text):
            assert inject(text, units, "cautious") == text, name
            checked += 1
    assert checked == 2  # the two cautious files are well-formed; the risky ones need repairs
    assert not canonical(real("demonstration_risky.txt"))


def test_injection_changes_only_the_block():
    text = real("demonstration_risky.txt")
    out = inject(text, UNITS, "risky")
    before, after = text.splitlines(keepends=True), out.splitlines(keepends=True)
    assert before[:60] == after[:60] and before[64:] == after[62:]
    assert after[60:62] == [unit_json(UNITS[0]) + ",\n", unit_json(UNITS[1]) + "\n"]  # the file's comma habit
    assert [e.unit for e in extract(out)] == UNITS
    coach = real("feedback_cauitous.txt")
    out = inject(coach, UNITS, "cautious")
    assert out.splitlines()[6:8] == [
        f"Good example (01): {unit_json(UNITS[0])},",
        f"Good example (02): {unit_json(UNITS[1])},",
    ]
    assert out.splitlines()[8] == "[PART 3] COACH TASK" and not out.endswith("\n")


def test_not_aligned_driver_prompt_gets_an_example_section():
    cautious, not_aligned = real("demonstration_cautious.txt"), real("demonstration_not-aligned.txt")
    units = [e.unit for e in extract(cautious)]
    assert inject(not_aligned, units, "cautious") == cautious  # inserted before FORMAT, which becomes PART 5
    assert inject(cautious, units, "not-aligned") == not_aligned  # and removed again
    out = inject(not_aligned, UNITS, "risky")
    headers = [line for line in out.splitlines() if line.startswith("[PART")]
    assert headers[3:] == ["[PART 4] EXAMPLE", "[PART 5] FORMAT"]


def test_not_aligned_coach_prompt_gets_a_criteria_section():
    text = real("feedback_not-aligned.txt")
    out = inject(text, UNITS, "cautious")
    headers = [line for line in out.splitlines() if line.startswith("[PART")]
    assert headers == [
        "[PART 1] INFORMATION",
        "[PART 2] CRITERIA",
        "[PART 3] COACH TASK",
        "[PART 4] FORMAT",
        "[PART 5] EXAMPLES",
    ]
    assert [e.unit for e in extract(out)] == UNITS
    assert inject(out, [], "not-aligned") == text


def test_tolerant_unit_parser():
    unit, repairs = parse_unit("{“Situation”: “a” , “Reasoning”: “b”, “Action”: “Speed_Down”}")
    assert (unit.situation, unit.reasoning, unit.action.value) == ("a", "b", "speed_down")
    assert "action 'Speed_Down' read as 'speed_down'" in repairs
    unit, repairs = parse_unit('{"Situation": "say \\"go\\"", "Reasoning": "r", "Action": "stop"},')
    assert unit.situation == 'say "go"' and repairs == ()
    with pytest.raises(InputError, match="unknown action 'fly'") as info:
        parse_unit('{"Situation": "a", "Reasoning": "b", "Action": "fly"}', "p.txt", 3)
    assert (info.value.path, info.value.line) == ("p.txt", 3)
    with pytest.raises(InputError, match="expected the keys"):
        parse_unit('{"Situation": "a", "Action": "stop"}')
    with pytest.raises(InputError, match="no \\[PART n\\] sections"):
        extract("just text\n")


def test_render_from_the_project_templates():
    for kind in ("driver", "coach"):
        template = builtin_template(kind)
        assert "{{" in template
        for style in ("cautious", "risky"):
            text = render(kind, style, UNITS)
            assert "{{" not in text and [e.unit for e in extract(text)] == UNITS
            assert inject(text, UNITS, style) == text  # its own units give its exact bytes back
            headers = [line.split("]")[0] + "]" for line in text.splitlines() if line.startswith("[PART")]
            assert headers == [f"[PART {n}]" for n in range(1, 6)]
        bare = render(kind, "not-aligned", UNITS)
        assert extract(bare) == [] and "[PART 5]" not in bare and "[PART 4]" in bare
        aligned = render(kind, "cautious", UNITS)
        for own, neutral in zip(example_answers("cautious", UNITS), example_answers("not-aligned", UNITS), strict=True):
            aligned = aligned.replace(own, neutral)  # the not-aligned coach's answers are of no style
        assert bare == inject(aligned, [], "not-aligned").replace(
            "Judge whether the PREVIOUS DRIVING BEHAVIORS agree with the good examples in CRITERIA: 'Good' or 'Bad'.",
            "Judge the PREVIOUS DRIVING BEHAVIORS as 'Good' or 'Bad'.",
        ).replace(
            "give a guideline drawn from the good examples and from your reason",
            "give a guideline drawn from your reason",
        )
    driver = render("driver", "cautious", UNITS).splitlines()
    assert driver[driver.index("[PART 4] EXAMPLE") + 1] == unit_json(UNITS[0]) + ","
    with pytest.raises(InputError, match="unknown placeholder"):
        render("driver", "cautious", UNITS, builtin_template("driver") + "{{oops}}\n")


def test_the_templates_are_the_projects_own_words():
    """Structure shared with the framework, wording not: no line of a real prompt file longer
    than a heading appears in the templates."""
    ours = set(builtin_template("driver").splitlines()) | set(builtin_template("coach").splitlines())
    for name in REAL:
        for line in real(name).splitlines():
            if len(line) > 40 and not line.startswith(("{", "Good example")):
                assert line not in ours, line


# --- mad-data prompts ------------------------------------------------------------------------------


def write_demos(path, units):
    path.write_text(
        "".join(
            json.dumps(
                {"Situation": u.situation, "Reasoning": u.reasoning, "Action": u.action.value}, ensure_ascii=False
            )
            + "\n"
            for u in units
        ),
        encoding="utf-8",
    )


def test_cli_injects_and_extracts(tmp_path, capsysbinary):
    template = shared("peer-prompts", "demonstration_not-aligned.txt")
    demos = tmp_path / "cautious.jsonl"
    write_demos(demos, [e.unit for e in extract(real("demonstration_cautious.txt"))])
    out = tmp_path / "out" / "prompt.txt"
    assert prompts_cli(template, "cautious", demos, out, False) == 2  # no folder out/: refused, not made
    assert not out.parent.exists()
    capsysbinary.readouterr()
    out.parent.mkdir()
    assert prompts_cli(template, "cautious", demos, out, False) == 0
    assert out.read_text(encoding="utf-8") == real("demonstration_cautious.txt")
    assert prompts_cli(shared("peer-prompts", "demonstration_risky.txt"), None, None, None, True) == 0
    captured = capsysbinary.readouterr()
    lines = captured.out.decode("utf-8").splitlines()
    assert len(lines) == 4 and json.loads(lines[2])["Action"] == "speed_up"
    assert captured.err.decode("utf-8").splitlines() == [
        f"warning: {shared('peer-prompts', 'demonstration_risky.txt')}:63: repaired: curly opening quote of Reasoning",
        f"warning: {shared('peer-prompts', 'demonstration_risky.txt')}:63: repaired: missing closing quote of Action",
    ]
    # the default demonstrations file is processed/demonstrations/<style>.jsonl
    (tmp_path / "processed" / "demonstrations").mkdir(parents=True)
    write_demos(tmp_path / "processed" / "demonstrations" / "risky.jsonl", UNITS)
    assert prompts_cli(template, "risky", None, None, False, processed=tmp_path / "processed") == 0
    assert [e.unit for e in extract(capsysbinary.readouterr().out.decode("utf-8"))] == UNITS
    assert prompts_cli(shared("peer-prompts", "demonstration_cautious.txt"), "not-aligned", None, None, False) == 0
    assert capsysbinary.readouterr().out.decode("utf-8") == real("demonstration_not-aligned.txt")


def test_cli_bad_input_is_one_error_line(tmp_path, capsys):
    template = tmp_path / "prompt.txt"
    template.write_text("[PART 1] INFORMATION\nx\n[PART 2] FORMAT\ny\n", encoding="utf-8")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"Situation": "a", "Reasoning": "b", "Action": "stop"}\n{"Situation": "a"\n', encoding="utf-8")
    cases = [
        (
            dict(template=tmp_path / "missing.txt", style="cautious", demos=bad),
            f"error: {tmp_path / 'missing.txt'}: file not found",
        ),
        (dict(template=template, style="careful", demos=bad), "error: --style: unknown style 'careful'"),
        (dict(template=template, style=None, demos=bad), "error: --style: --style is required to inject"),
        (dict(template=template, style="cautious", demos=bad), f"error: {bad}:2: not valid JSON"),
        (
            dict(template=template, style="risky", demos=tmp_path / "none.jsonl"),
            f"error: {tmp_path / 'none.jsonl'}: demonstrations not found",
        ),
    ]
    for kwargs, message in cases:
        assert prompts_cli(out=None, extract=False, **kwargs) == 2
        err = capsys.readouterr().err
        assert err.startswith(message) and err.count("\n") == 1 and "Traceback" not in err
    plain = tmp_path / "plain.txt"
    plain.write_text("no sections\n", encoding="utf-8")
    assert prompts_cli(plain, "cautious", None, None, True) == 2
    assert capsys.readouterr().err == f"error: {plain}:1: not a framework prompt file: no [PART n] sections\n"
    broken = tmp_path / "broken.txt"
    broken.write_text(
        '[PART 1] X\n[PART 2] EXAMPLE\n{"Situation": "a", "Reasoning": "b", "Action": "fly"},\n', encoding="utf-8"
    )
    assert prompts_cli(broken, "cautious", None, None, True) == 2
    assert capsys.readouterr().err.startswith(f"error: {broken}:3: Action: unknown action 'fly'")


@pytest.mark.parametrize(
    "text", ['{"Situation": "a", "Reasoning": "b", "Action": ', '{"Situation": "a", "Reasoning": "b", "Action": "']
)
def test_an_empty_or_lone_quote_value_is_bad_input_not_a_crash(text):
    from mad_data.demos.prompts import parse_unit

    with pytest.raises(InputError, match="p.txt:7"):
        parse_unit(text, "p.txt", 7)
