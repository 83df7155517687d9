"""``mad-data validate`` and ``mad-data build`` run the same checks (issue 24, point 2): anything the
build refuses, validate reports first, with the same one-line error naming the same file and line.

Each test gives one bad option to a copy of the sample study and runs both commands on it."""

import shutil
import subprocess
import sys

import pytest

from conftest import RAW


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True, timeout=300
    )


def one_error(result):
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


@pytest.fixture
def study(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "humaneval"))
    return raw


def append(raw, text):
    """Append ``text`` to the study's mad-data.toml; return the line number of its first line."""
    path = raw / "mad-data.toml"
    old = path.read_text(encoding="utf-8")
    old += "" if old.endswith("\n") else "\n"
    path.write_text(old + text, encoding="utf-8")
    return old.count("\n") + 1


def replace(raw, old, new):
    path = raw / "mad-data.toml"
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return text[: text.index(old)].count("\n") + 1


def both(raw, tmp_path):
    """The one error line of ``validate``, and that of ``build`` (which must be the same)."""
    checked = one_error(run("validate", raw, "-q", "-j", "1"))
    built = one_error(run("build", "--raw", raw, "--out", tmp_path / "processed", "-q", "-j", "1"))
    assert checked == built
    assert not (tmp_path / "processed").exists()
    return checked


def test_bad_per_driver_channel_override_is_found_by_validate_at_its_line(study, tmp_path):
    # the bug of issue 24: validate mapped the study's channels for every driver and said "no
    # problems found"; the build mapped D07's own and named the study's line 12 instead of this one
    line = append(study, '[can.drivers.D07.channels.speed_mps]\nsignal = "VEHICLE_SPEED.SPEDE"\n') + 1
    error = both(study, tmp_path)
    assert f"mad-data.toml:{line}" in error
    assert "can.drivers.D07.channels.speed_mps.signal: message VEHICLE_SPEED has no signal 'SPEDE'" in error
    assert "closest: VEHICLE_SPEED.SPEED," in error


@pytest.mark.parametrize(
    ("stage", "old", "new", "expected"),
    [
        # ingest/<driver>: a unit the channel cannot take, in a driver's own channel table
        (
            "ingest",
            None,
            '[can.drivers.D03.channels.speed_mps]\nsignal = "VEHICLE_SPEED.SPEED"\nunit = "furlong"\n',
            "can.drivers.D03.channels.speed_mps.unit: ",
        ),
        (
            "drivers",
            'speed_test = "esd"',
            'speed_test = "median"',
            "style.speed_test: Input should be 'esd', 'z' or 'iqr'",
        ),
        (
            "report",
            "[interviews]",
            "[report]\ndecimals = -1\n\n[interviews]",
            "report.decimals: Input should be greater",
        ),
        ("dataset", "synthetic = true", 'synthetic = "yes"', "dataset.synthetic: Input should be a valid boolean"),
    ],
)
def test_a_bad_option_of_each_stage_is_the_same_error_in_validate_and_build(study, tmp_path, stage, old, new, expected):
    first = append(study, new) if old is None else replace(study, old, new)
    error = both(study, tmp_path)
    assert expected in error, error
    # an option's own line (a named file that is missing: the test below)
    bad = next(n for n, text in enumerate(new.splitlines()) if expected.split(": ")[0].split(".")[-1] in text)
    assert f"mad-data.toml:{first + bad}: " in error, error


def test_logs_without_a_can_section_are_the_plans_own_error_in_validate_and_build(study, tmp_path):
    path = study / "mad-data.toml"
    text = path.read_text(encoding="utf-8")
    start, end = text.index("[can]"), text.index("[resample]")
    path.write_text(text[:start] + text[end:], encoding="utf-8")
    error = both(study, tmp_path)
    assert "mad-data.toml: can: drivers.csv names CAN logs (can/D01" in error
    assert "but there is no [can] section" in error


@pytest.mark.parametrize(
    ("old", "new", "field", "message"),
    [
        # the roster (every stage), the signal database (ingest), the MDSI files (drivers), the
        # interview folder and the [demos] files (demonstrations): each named and missing
        ('drivers = "drivers.csv"', 'drivers = "nope.csv"', "study.drivers", "roster 'nope.csv' not found"),
        (
            'database = "can/vehicle.dbc"',
            'database = "can/nope.dbc"',
            "can.database",
            "signal database 'can/nope.dbc' not found",
        ),
        ('answers = "mdsi/answers.csv"', 'answers = "mdsi/nope.csv"', "mdsi.answers", "'mdsi/nope.csv' not found"),
        ('key = "mdsi/key.csv"', 'key = "mdsi/nope.csv"', "mdsi.key", "'mdsi/nope.csv' not found"),
        ('folder = "interviews"', 'folder = "nope"', "interviews.folder", "interview folder 'nope' not found"),
        (
            "[interviews]",
            '[demos]\ncuration = "curation.jsonl"\n\n[interviews]',
            "demos.curation",
            "'curation.jsonl' not found",
        ),
        (
            "[interviews]",
            '[demos]\ndriver_template = "mine/driver.txt"\n\n[interviews]',
            "demos.driver_template",
            "'mine/driver.txt' not found",
        ),
        (
            "[interviews]",
            '[demos]\ncoach_template = "coach.txt"\n\n[interviews]',
            "demos.coach_template",
            "'coach.txt' not found",
        ),
    ],
)
def test_a_named_path_that_is_missing_is_refused_at_its_line_by_validate_and_build(
    study, tmp_path, old, new, field, message
):
    # before: the same error from both, but naming mad-data.toml (or the missing file) with no line;
    # the signal database was even two errors (validate: "signal database not found", the build:
    # "input of stage ingest/D01 is missing")
    first = replace(study, old, new)
    line = first + next(n for n, text in enumerate(new.splitlines()) if field.split(".")[-1] in text)
    assert both(study, tmp_path) == f"error: {study / 'mad-data.toml'}:{line}: {field}: {message}"
