"""The loader, the framework's rendering of a unit, the short-term memory, and the documented
example."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

import mad_data
from conftest import RAW, REPO, shared
from mad_data.core.errors import InputError
from mad_data.core.records import MemoryUnit
from mad_data.demos.loader import (
    Demonstrations,
    ShortTermMemory,
    coach_examples,
    few_shot,
    load_demonstrations,
)
from mad_data.demos.prompts import extract
from mad_data.demos.stage import stage_demonstrations

LABELS = {"D03": "risky", "D11": "risky", "D17": "risky", "D08": "cautious", "D20": "cautious"}


@pytest.fixture(scope="module")
def processed(tmp_path_factory) -> Path:
    """A processed/ folder holding the sample study's demonstrations."""
    root = tmp_path_factory.mktemp("site")
    work = root / "work"
    work.mkdir()
    ids = [f"D{n:02d}" for n in range(1, 25)]
    pd.DataFrame({"driver_id": ids, "label": [LABELS.get(i, "unlabelled") for i in ids]}).to_parquet(
        work / "drivers.parquet"
    )
    stage_demonstrations(str(RAW), str(work), str(root / "processed"))
    return root / "processed"


def test_load_from_a_folder_or_a_file(processed):
    cautious = load_demonstrations("cautious", processed)
    assert isinstance(cautious, Demonstrations) and len(cautious) == 4
    assert all(isinstance(d, MemoryUnit) and d.style == "cautious" for d in cautious)
    assert [d.rank for d in cautious] == [1, 2, 3, 4]
    same = load_demonstrations("cautious", processed / "demonstrations" / "cautious.jsonl")
    assert same == cautious == load_demonstrations("cautious", processed / "demonstrations")
    assert load_demonstrations("not-aligned", processed) == []
    first = cautious[0]
    assert (first.driver_id, first.condition, first.provenance.source) == ("D20", "turning", "interviews/D20.txt")


def test_to_prompt_json_is_the_framework_line(processed):
    text = shared("peer-prompts", "demonstration_cautious.txt").read_text(encoding="utf-8")
    for item in extract(text):
        assert item.raw == mad_data.demos.loader.prompt_json(item.unit) + ","
    risky = load_demonstrations("risky", processed)
    line = risky[0].to_prompt_json()
    assert list(json.loads(line)) == ["Situation", "Reasoning", "Action"]
    assert line == (
        '{"Situation": "The agent car is preparing to turn, and there are pedestrians.", "Reasoning": '
        '"The pedestrians were far enough away that the agent car could get round before they reached its '
        'side. The agent car held the same speed and didn\'t touch the brake.", "Action": "maintain_speed"}'
    )
    zh = MemoryUnit(Situation="转弯：路口有行人", Reasoning="所以我停下来等着。", Action="stop")
    assert (
        mad_data.demos.loader.prompt_json(zh)
        == '{"Situation": "转弯：路口有行人", "Reasoning": "所以我停下来等着。", "Action": "stop"}'
    )


def test_few_shot_and_coach_examples(processed):
    cautious = load_demonstrations("cautious", processed)
    lines = cautious.few_shot(2).split("\n")
    assert lines == [cautious[0].to_prompt_json() + ",", cautious[1].to_prompt_json() + ","]
    assert few_shot(cautious) == cautious.few_shot() and len(cautious.few_shot().split("\n")) == 4
    assert few_shot(cautious, 0) == ""
    coach = cautious.coach_examples().split("\n")
    assert coach[0] == f"Good example (01): {cautious[0].to_prompt_json()},"
    assert coach[3].startswith("Good example (04): ")
    assert coach_examples(cautious) == cautious.coach_examples()
    prompt = (processed / "prompts" / "feedback_cautious.txt").read_text(encoding="utf-8")
    assert cautious.coach_examples() in prompt
    assert cautious.few_shot() in (processed / "prompts" / "demonstration_cautious.txt").read_text(encoding="utf-8")
    with pytest.raises(ValueError):
        few_shot(cautious, -1)


def test_short_term_memory_newest_in_oldest_out():
    units = [MemoryUnit(Situation=f"s{n}", Reasoning=f"r{n}", Action="maintain_speed") for n in range(6)]
    memory = ShortTermMemory()
    assert memory.capacity == 4 and len(memory) == 0
    assert memory.driver_message() == "null" and memory.coach_message() == "[]"
    evicted = [memory.add(u) for u in units]
    assert evicted == [None, None, None, None, units[0], units[1]]
    assert memory.units == tuple(units[2:]) and memory.full
    assert json.loads(memory.driver_message())[0] == {"Situation": "s2", "Reasoning": "r2", "Action": "maintain_speed"}
    assert memory.coach_message().startswith("[{'Situation': 's2', 'Reasoning': 'r2', 'Action': 'maintain_speed'}")
    memory.add({"Situation": "s9", "Reasoning": "r9", "Action": "stop"})  # as the driver's answer parses
    assert [u.situation for u in memory] == ["s3", "s4", "s5", "s9"]
    assert memory.to_prompt().split("\n")[-1] == '{"Situation": "s9", "Reasoning": "r9", "Action": "stop"}'
    two = ShortTermMemory(2, units)
    assert two.units == tuple(units[4:])
    with pytest.raises(ValueError):
        ShortTermMemory(0)
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        memory.add({"Situation": "s", "Reasoning": "r", "Action": "fly"})
    memory.clear()
    assert len(memory) == 0


def test_loader_errors_name_the_line(tmp_path):
    path = tmp_path / "risky.jsonl"
    path.write_text(
        '{"Situation": "a", "Reasoning": "b", "Action": "speed_up"}\n\n{"Situation": "a", "Action": "x"}\n',
        encoding="utf-8",
    )
    with pytest.raises(InputError) as info:
        load_demonstrations("risky", path)
    assert info.value.line == 3
    path.write_text('{"Situation": "a", "Reasoning": "b", "Action": "fly"}\n', encoding="utf-8")
    with pytest.raises(InputError, match="Input should be") as info:
        load_demonstrations("risky", path)
    assert (info.value.line, info.value.field) == (1, "Action")
    with pytest.raises(InputError, match="unknown style"):
        load_demonstrations("careful", path)
    with pytest.raises(InputError, match="demonstrations not found"):
        load_demonstrations("risky", tmp_path / "nowhere")
    path.write_text('{"Situation": "a", "Reasoning": "b", "Action": "speed_up"}\n', encoding="utf-8")
    assert [u.action.value for u in load_demonstrations("risky", path)] == ["speed_up"]


def test_a_cautious_record_in_the_risky_file_is_refused(processed, tmp_path):
    line = (processed / "demonstrations" / "cautious.jsonl").read_text(encoding="utf-8").splitlines()[0]
    (tmp_path / "risky.jsonl").write_text(line + "\n", encoding="utf-8")
    with pytest.raises(InputError, match="a cautious demonstration in the risky file"):
        load_demonstrations("risky", tmp_path)


def test_the_documented_example_runs(processed, monkeypatch, capsys):
    text = (REPO / "docs" / "demonstrations.md").read_text(encoding="utf-8")
    block = re.search(r"## Loading demonstrations\n\n```python\n(.*?)```", text, re.S).group(1)
    if not hasattr(mad_data, "load_demonstrations"):  # until mad_data/__init__.py exports it
        monkeypatch.setattr(mad_data, "load_demonstrations", load_demonstrations, raising=False)
    monkeypatch.chdir(processed.parent)
    exec(compile(block, "docs/demonstrations.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith('{"Situation": "The agent car is preparing to turn, ')
    assert out[2].endswith(",") and out[4].startswith("Good example (01): ")
