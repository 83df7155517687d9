"""``[evaluate] steps = false``: the per-step dataset is left out and every other output is the
same, byte for byte (metrics.json differs only in the option itself)."""

from __future__ import annotations

import hashlib
import json

import pytest

from mad_data.evaluate.api import evaluate, load_options, run_evaluation
from mad_data.sample.runs import write_runs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sample") / "runs"
    write_runs(folder)
    return folder


def _tree(folder):
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _without_option(text: str):
    """metrics.json with the ``steps`` option taken out, wherever the options are recorded, and
    the digest of the options (which the option changes)."""

    def strip(value):
        if isinstance(value, dict):
            return {
                k: strip(v)
                for k, v in value.items()
                if not (k == "steps" and isinstance(v, bool)) and k != "config_sha256"
            }
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return strip(json.loads(text))


def test_steps_false_leaves_out_the_step_dataset_and_nothing_else(runs, tmp_path):
    options, config = load_options(None, runs)
    assert options.steps is True  # the default writes it
    with_steps, without = tmp_path / "with", tmp_path / "without"
    run_evaluation(runs, with_steps, options, jobs=2, config_file=config)
    result = run_evaluation(runs, without, options.model_copy(update={"steps": False}), jobs=2, config_file=config)
    full, lean = _tree(with_steps), _tree(without)
    step_files = sorted(k for k in full if k.startswith("steps/"))
    # the sample's 24 runs: every run with samples has its part (the failed ones have none)
    assert len(step_files) == result.status_counts["ok"] + result.status_counts["partial"]
    assert not any(k.startswith("steps/") for k in lean)
    assert not (without / "steps").exists()
    rest = {k: v for k, v in full.items() if not k.startswith("steps/")}
    assert set(lean) == set(rest)
    # figures embed no date and CSVs no option: all the same bytes but the record of the options
    differ = sorted(k for k in rest if rest[k] != lean[k])
    assert differ == [".mad-data-output.json", "metrics.json"], differ
    # the folder's marker lists what it holds: the same files, less the parts
    marker = json.loads((with_steps / ".mad-data-output.json").read_text())
    marker["files"] = [f for f in marker["files"] if not f.startswith("steps/")]
    assert json.loads((without / ".mad-data-output.json").read_text()) == marker
    assert _without_option((with_steps / "metrics.json").read_text()) == _without_option(
        (without / "metrics.json").read_text()
    )


def test_steps_false_in_the_library_gives_an_empty_step_table(runs):
    options, config = load_options(None, runs)
    lean = evaluate(runs, options.model_copy(update={"steps": False}), jobs=1, config_file=config)
    full = evaluate(runs, options, jobs=1, config_file=config)
    assert lean.steps.empty and list(lean.steps.columns) == list(full.steps.columns)
    assert len(full.steps) > 0
    assert [r["mean_speed_mps"] for r in lean.runs] == [r["mean_speed_mps"] for r in full.runs]
