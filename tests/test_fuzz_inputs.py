"""Fuzzing every other parser: the study config, the roster, MDSI files, interview transcripts
and spreadsheets, framework prompt files and the framework's agent logs. A parser may refuse an
input only with an InputError (the evaluator: by giving the run a status and a reason); any other
exception is a bug."""

import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_fuzz_can import mutate

from conftest import RAW, SHARED_DATA
from mad_data.core.errors import InputError

FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def only_input_errors(call, *args, **kwargs):
    try:
        return call(*args, **kwargs)
    except InputError as exc:
        assert exc.message
        return None


@FUZZ
@given(data=st.data())
def test_config(tmp_path, data):
    from mad_data.study_plan.config import load_config

    (tmp_path / "mad-data.toml").write_bytes(mutate((RAW / "mad-data.toml").read_bytes(), data.draw))
    only_input_errors(load_config, tmp_path)


@FUZZ
@given(data=st.data())
def test_roster(tmp_path, data):
    from mad_data.core.roster import check_drivers
    from mad_data.study_plan.config import load_config

    for name in ("mad-data.toml", "drivers.csv"):
        shutil.copy(RAW / name, tmp_path / name)
    (tmp_path / "drivers.csv").write_bytes(mutate((RAW / "drivers.csv").read_bytes(), data.draw))
    problems = check_drivers(tmp_path, load_config(RAW))
    assert all(isinstance(p, InputError) for p in problems)


@FUZZ
@given(data=st.data(), which=st.sampled_from(["key", "answers"]))
def test_mdsi(tmp_path, data, which):
    from mad_data.survey.mdsi import read_answers, read_key, score_driver

    key_path, answers_path = tmp_path / "key.csv", tmp_path / "answers.csv"
    shutil.copy(RAW / "mdsi" / "key.csv", key_path)
    shutil.copy(RAW / "mdsi" / "answers.csv", answers_path)
    target = key_path if which == "key" else answers_path
    target.write_bytes(mutate(target.read_bytes(), data.draw))
    key = only_input_errors(read_key, key_path)
    if key is not None:
        answers = only_input_errors(read_answers, answers_path, key)
        for driver, row in answers.rows.items() if answers else []:
            score_driver(driver, row, key, 0.75)


@FUZZ
@given(data=st.data(), name=st.sampled_from(["D01.txt", "D02.txt"]))
def test_transcripts(tmp_path, data, name):
    from mad_data.interviews import read_interview_file

    path = tmp_path / name
    path.write_bytes(mutate((RAW / "interviews" / name).read_bytes(), data.draw))
    only_input_errors(read_interview_file, path)


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=15)
@given(data=st.data())
def test_interview_spreadsheet(tmp_path, data):
    from mad_data.interviews import read_interview_file

    real = SHARED_DATA / "driving-thinking" / "driving-thinking.xlsx"
    if not real.exists():
        pytest.skip("../shared/data is absent")
    path = tmp_path / "broken.xlsx"
    raw = real.read_bytes()
    kind = data.draw(st.sampled_from(["truncate", "flip"]))
    if kind == "truncate":
        raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    else:
        raw = bytearray(raw)
        for _ in range(data.draw(st.integers(1, 6))):
            raw[data.draw(st.integers(0, len(raw) - 1))] ^= 0xFF
        raw = bytes(raw)
    path.write_bytes(raw)
    only_input_errors(read_interview_file, path)


def prompt_seeds():
    files = sorted((SHARED_DATA / "peer-prompts").glob("*.txt")) if SHARED_DATA.exists() else []
    return files or sorted(Path(RAW.parent / "processed" / "prompts").glob("*.txt"))


@FUZZ
@given(data=st.data(), index=st.integers(0, 5))
def test_prompt_files(data, index):
    from mad_data.demos.prompts import extract, inject, parse_unit

    seeds = prompt_seeds()
    text = mutate(seeds[index % len(seeds)].read_bytes(), data.draw).decode("utf-8", "replace")
    units = only_input_errors(extract, text, "fuzz.txt")
    if units:
        only_input_errors(
            inject, text, [u.unit for u in units] if hasattr(units[0], "unit") else [], "cautious", "fuzz.txt"
        )
    only_input_errors(parse_unit, text[:400], "fuzz.txt")


@settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=25)
@given(data=st.data(), pattern=st.sampled_from(["canbus_log*", "collision*", "times*", "gpt_log*"]))
def test_framework_logs(tmp_path, data, pattern):
    """A damaged log gives its run a status and a reason, never an exception."""
    import tempfile

    from mad_data.evaluate import evaluate, load_options

    runs = Path(tempfile.mkdtemp(dir=tmp_path)) / "runs"
    shutil.copytree(RAW / "runs" / "MR", runs / "MR")
    shutil.copy(RAW / "runs" / "mad-data.toml", runs / "mad-data.toml")
    target = sorted((runs / "MR" / "run-01").glob(pattern))[0]
    target.write_bytes(mutate(target.read_bytes(), data.draw))
    options, _ = load_options(None, runs)
    result = only_input_errors(evaluate, runs, options)
    if result is not None:
        statuses = {run.run_id: run.status for run in result.metrics.runs}
        assert set(statuses.values()) <= {"ok", "partial", "failed"} and len(statuses) == 3
