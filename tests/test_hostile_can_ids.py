"""A mapped message the logs never carry, or two messages sharing an id (issue 26, point 10): the
speed was all-NaN for every driver and the build exited 0."""

import shutil
import subprocess
import sys

import pytest

from conftest import RAW


@pytest.fixture
def study(tmp_path):
    raw = tmp_path / "raw"
    shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs", "interviews", "humaneval"))
    return raw


def _dbc(raw, old, new):
    path = raw / "can" / "vehicle.dbc"
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def _validate(raw):
    return subprocess.run(
        [sys.executable, "-m", "mad_data", "validate", str(raw), "-j", "1"], capture_output=True, text=True, timeout=300
    )


def test_a_mapped_message_no_log_carries_is_a_warning_per_log(study):
    _dbc(study, "BO_ 180 VEHICLE_SPEED", "BO_ 181 VEHICLE_SPEED")
    result = _validate(study)
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning: ")]
    assert "warning: D01: no frame of VEHICLE_SPEED (0x0B5) in can/D01.blf: speed_mps is empty" in warnings
    assert sum("no frame of VEHICLE_SPEED" in w for w in warnings) == 24


def test_a_mapped_message_sharing_its_id_is_one_error_naming_both(study):
    _dbc(study, "BO_ 416 ENGINE", "BO_ 180 ENGINE")
    result = _validate(study)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"error: {study}/can/vehicle.dbc: VEHICLE_SPEED: messages VEHICLE_SPEED and ENGINE share the id 0x0B4; "
        "expected one message per id"
    ]
