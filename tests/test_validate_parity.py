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
