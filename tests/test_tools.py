"""The single-log tools: ``mad-data ingest``, ``inspect``, ``init``, and the suggestions of a
wrong ``MESSAGE.SIGNAL``."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from test_real_logs import rav4, rav4_expected

from conftest import cli_runner
from mad_data.can.database import load_database
from mad_data.can.ingest import closest_signals, map_channels
from mad_data.can.tools import init_study, inspect_log
from mad_data.cli import app
from mad_data.core.errors import InputError
from mad_data.core.options.can import CanSection
from mad_data.study_plan.config import load_config

DBC = """VERSION ""

BO_ 256 SPEED: 8 ECU
 SG_ SPEED : 0|16@1+ (0.01,0) [0|655.35] "kph" X
 SG_ ENCODER : 16|8@1+ (1,0) [0|255] "" X

BO_ 512 PEDALS: 8 ECU
 SG_ GAS_PEDAL : 0|8@1+ (0.005,0) [0|1] "" X
"""


def small_log(tmp_path, bad=True):
    """A candump log: 0x100 (SPEED) 5 frames at 10 Hz on can0, 0x200 (PEDALS) 2 frames on can1,
    0x7FF (unknown) 3 frames on can0, one malformed line."""
    lines = []
    for k in range(5):
        speed = int(36.0 * (k + 1) / 0.01)  # 36, 72, ... km/h
        payload = speed.to_bytes(2, "little") + bytes([k, 0, 0, 0, 0, 0])
        lines.append(f"({k * 0.1:.6f}) can0 100#{payload.hex().upper()}")
    lines += [f"({0.05 + k * 0.2:.6f}) can1 200#C800000000000000" for k in range(2)]
    lines += [f"({0.02 + k * 0.1:.6f}) can0 7FF#00" for k in range(3)]
    if bad:
        lines.append("(0.3) can0 XYZ#zz")
    lines.sort(key=lambda line: float(line[1:].split(")")[0]) if line[1].isdigit() else 0)
    log, dbc = tmp_path / "drive.log", tmp_path / "car.dbc"
    log.write_text("\n".join(lines) + "\n")
    dbc.write_text(DBC)
    return log, dbc


def test_inspect_counts_frames_buses_and_ids_of_a_small_log(tmp_path):
    log, dbc = small_log(tmp_path)
    found = inspect_log(log, dbc)
    assert found.frames == 10 and found.bad_frames == 1
    assert found.duration_s == pytest.approx(0.4)
    assert found.buses == {0: 8, 1: 2}
    assert [(i.hex, i.frames, i.buses, i.message) for i in found.ids] == [
        ("0x100", 5, (0,), "SPEED"),
        ("0x200", 2, (1,), "PEDALS"),
        ("0x7FF", 3, (0,), None),
    ]
    assert found.ids[0].signals == ("SPEED", "ENCODER") and found.ids[0].rate_hz == pytest.approx(12.5)
    assert [i.hex for i in found.unknown] == ["0x7FF"]
    result = cli_runner().invoke(app, ["inspect", str(log), "--dbc", str(dbc), "--json"])
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["unknown_ids"] == ["0x7FF"] and data["ids"][1]["signals"] == ["GAS_PEDAL"]


def test_inspect_without_a_database_lists_ids_only(tmp_path):
    log, _ = small_log(tmp_path)
    result = cli_runner().invoke(app, ["inspect", str(log)])
    assert result.exit_code == 0
    assert "10 frame(s) over 0.400 s, 3 id(s); frames per bus: 0: 8, 1: 2; 1 bad frame(s)" in result.stdout
    assert "SPEED" not in result.stdout


def test_ingest_writes_the_tidy_telemetry_of_a_small_log(tmp_path):
    log, dbc = small_log(tmp_path, bad=False)
    out = tmp_path / "t.csv"
    args = ["ingest", str(log), "--dbc", str(dbc), "--channel", "speed_mps=SPEED.SPEED", "--out", str(out)]
    result = cli_runner().invoke(
        app, args + ["--channel", "throttle_pct=PEDALS.GAS_PEDAL", "--unit", "throttle_pct=fraction"]
    )
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out)
    assert table["t_s"].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert table["speed_mps"].tolist() == pytest.approx([10.0, 20.0, 30.0, 40.0, 50.0])
    assert table["throttle_pct"].tolist()[1:] == pytest.approx([100.0] * 4) and math.isnan(table["throttle_pct"][0])
    assert "SPEED: 5 frame(s) decoded" in result.stdout
    result = cli_runner().invoke(app, args + ["--json", "--bus", "0"])
    assert result.exit_code == 2 and "exists; the telemetry would replace it. Pass --force" in result.stderr
    result = cli_runner().invoke(app, args + ["--json", "--bus", "0", "--force"])
    report = json.loads(result.stdout)
    assert report["frames_decoded"] == {"SPEED": 5} and report["bus"] == 0 and report["samples"] == 5


def test_ingest_bad_input_is_one_error_line_and_nothing_written(tmp_path):
    log, dbc = small_log(tmp_path)
    out = tmp_path / "t.parquet"
    result = cli_runner().invoke(
        app, ["ingest", str(log), "--dbc", str(dbc), "--channel", "speed_mps=SPEED.SPED", "--out", str(out)]
    )
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        f"error: {dbc}: message SPEED has no signal 'SPED'; closest: SPEED.SPEED (from can.channels.speed_mps.signal)"
    )
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["car.dbc", "drive.log"]
    result = cli_runner().invoke(
        app, ["ingest", str(log), "--dbc", str(dbc), "--channel", "speed=SPEED.SPEED", "--out", str(out)]
    )
    assert result.exit_code == 2 and result.stderr.startswith("error: --channel: unknown channel 'speed'")
    result = cli_runner().invoke(
        app,
        ["ingest", str(log), "--dbc", str(dbc), "--channel", "speed_mps=SPEED.SPEED", "--out", str(tmp_path / "t.txt")],
    )
    assert result.exit_code == 2 and "expected a .parquet or .csv output file" in result.stderr


def test_wrong_message_signal_names_the_toml_line_and_suggests_names(tmp_path):
    _, dbc = small_log(tmp_path)
    database, _ = load_database(dbc)
    toml = tmp_path / "mad-data.toml"
    toml.write_text(
        '[can]\ndatabase = "car.dbc"\n\n[can.channels]\nspeed_mps = { signal = "SPEED.SPEED" }\nthrottle_pct = { signal = "PEDAL.GAS_PEDAL" }\n'
    )
    can = CanSection(channels={"speed_mps": {"signal": "SPEED.SPEED"}, "throttle_pct": {"signal": "PEDAL.GAS_PEDAL"}})
    with pytest.raises(InputError) as caught:
        map_channels(database, can, dbc, config_file=toml)
    assert str(caught.value) == (
        f"{toml}:6: can.channels.throttle_pct.signal: no message 'PEDAL' in car.dbc; closest: PEDALS.GAS_PEDAL, SPEED.SPEED, SPEED.ENCODER"
    )
    assert closest_signals(database, "SPEED.SPEDE") == ["SPEED.SPEED", "SPEED.ENCODER"]
    assert closest_signals(database, "SPED.SPEED")[0] == "SPEED.SPEED"
    assert closest_signals(database, "NOTHING_LIKE_IT.X") == []


def test_init_writes_a_study_that_loads_and_refuses_a_non_empty_folder(tmp_path):
    study = tmp_path / "study"
    written = init_study(study)
    assert [p.name for p in written] == ["can", "drivers.csv", "interviews", "mad-data.toml", "mdsi"]
    assert (study / "drivers.csv").read_text() == "driver_id,group,can_log,label\n"
    assert all(not any((study / d).iterdir()) for d in ("can", "mdsi", "interviews"))
    text = (study / "mad-data.toml").read_text()
    assert "# [can]" in text and "mad-data inspect" in text
    config = load_config(study)
    assert config.study.name == "study" and config.can is None
    result = cli_runner().invoke(app, ["init", str(study)])
    assert result.exit_code == 2
    assert (
        result.stderr.strip()
        == f"error: {study}: folder is not empty; mad-data init starts a study only in a new or empty folder"
    )


def test_validate_explains_a_fresh_study(tmp_path):
    study = tmp_path / "study"
    init_study(study)
    result = cli_runner().invoke(app, ["validate", str(study)])
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert result.exit_code in (0, 2)
    assert all(line.startswith(("error: ", "warning: ")) for line in result.stderr.splitlines())


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_ingest_of_the_real_rav4_drive_matches_cantools_frame_by_frame(tmp_path, suffix):
    log, dbc = rav4()
    out = tmp_path / f"rav4{suffix}"
    channels = {
        "speed_mps": "SPEED.SPEED",
        "throttle_pct": "GAS_PEDAL.GAS_PEDAL",
        "brake_pct": "BRAKE_MODULE.BRAKE_PRESSED",
        "steering_deg": "STEER_ANGLE_SENSOR.STEER_ANGLE",
    }
    args = ["ingest", str(log), "--dbc", str(dbc), "--bus", "0", "--out", str(out), "--json"]
    args += [f"--channel={c}={s}" for c, s in channels.items()]
    args += ["--unit", "throttle_pct=fraction", "--unit", "brake_pct=switch"]
    result = cli_runner().invoke(app, args)
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    table = pd.read_parquet(out) if suffix == ".parquet" else pd.read_csv(out)
    database, _ = load_database(dbc)
    frames, expected = rav4_expected(database, log, channels)
    assert report["frames_read"] == frames == 39331
    for channel, values in expected.items():
        assert len(table) == len(values) == report["samples"]
        if suffix == ".parquet":
            np.testing.assert_array_equal(table[channel].to_numpy(), values)
        else:  # the CSV writer's stable float format: six decimals
            np.testing.assert_allclose(table[channel].to_numpy(), values, rtol=0, atol=5e-7)


def test_inspect_of_the_real_rav4_drive_lists_its_ids_against_the_dbc():
    log, dbc = rav4()
    found = inspect_log(log, dbc)
    assert found.frames == 68178 and found.buses == {0: 39331, 1: 28847} and len(found.ids) == 176
    by_id = {i.can_id: i for i in found.ids}
    assert by_id[180].message == "SPEED" and "SPEED" in by_id[180].signals and by_id[180].frames == 1202
    assert by_id[37].message == "STEER_ANGLE_SENSOR" and by_id[705].message == "GAS_PEDAL"
    assert len(found.known) == 84 and len(found.unknown) == 92
