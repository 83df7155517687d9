"""Values that cannot be true (issue 21, point 2) and units (point 3).

A DBC whose ids match the log but whose layout does not (here: the sample's speed signal read
little-endian) decodes without an error into impossible speeds; the samples outside the range the
DBC states, and outside the channel's physical bounds, are counted in the ingest report and warned
about by ``ingest``, ``build`` and ``validate``. A unit that cannot be converted is one error line
naming the file and line with the accepted units; ``full_scale`` is honoured or refused, never ignored.
"""

from __future__ import annotations

import json
import re
import shutil

import can
import cantools
import numpy as np
import pandas as pd
import pytest

from conftest import RAW, cli_runner
from mad_data.can.database import load_database
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.can.tools import inspect_log
from mad_data.cli import app
from mad_data.core.options.can import CanSection, ResampleSection

LOG = RAW / "can" / "D01.blf"
SPEED_SG = ' SG_ SPEED : 7|16@0+ (0.01,0) [0|250] "km/h" CLUSTER'


def wrong_dbc(tmp_path):
    """The sample's DBC with VEHICLE_SPEED.SPEED little-endian from bit 0: the ids still match."""
    text = (RAW / "can" / "vehicle.dbc").read_text()
    assert SPEED_SG in text
    path = tmp_path / "wrong.dbc"
    path.write_text(text.replace(SPEED_SG, SPEED_SG.replace("7|16@0+", "0|16@1+")))
    return path


def cantools_speeds(dbc) -> np.ndarray:
    """The speed each VEHICLE_SPEED frame of D01 decodes to, frame by frame through cantools (km/h)."""
    db = cantools.database.load_file(str(dbc))
    message = db.get_message_by_name("VEHICLE_SPEED")
    return np.array(
        [message.decode(f.data)["SPEED"] for f in can.LogReader(str(LOG)) if f.arbitration_id == message.frame_id]
    )


@pytest.fixture(scope="module")
def expected(tmp_path_factory):
    dbc = wrong_dbc(tmp_path_factory.mktemp("dbc"))
    kmh = cantools_speeds(dbc)
    return {
        "samples": kmh.size,
        "outside_dbc": int(np.count_nonzero(kmh > 250)),
        "outside_bounds": int(np.count_nonzero(kmh / 3.6 > 100)),
        "max_kmh": float(kmh.max()),
    }


def signal_line(log, dbc, expected) -> str:
    return (
        f"{log}: VEHICLE_SPEED.SPEED: {expected['outside_dbc']} of {expected['samples']} samples outside the "
        f"range {dbc} states, [0, 250] km/h (observed 0 to {expected['max_kmh']:.6g}); another car's database, "
        "or a wrong byte order, scale or offset?"
    )


def channel_line(log, expected) -> str:
    return (
        f"{log}: speed_mps: {expected['outside_bounds']} of {expected['samples']} samples outside the physical "
        f"bounds [0, 100] m/s (can.bounds.speed_mps; observed 0 to {expected['max_kmh'] / 3.6:.6g})"
    )


def test_a_wrong_byte_order_is_counted_and_warned_about_by_ingest(tmp_path, expected):
    dbc = wrong_dbc(tmp_path)
    assert expected["outside_dbc"] > 1000 and expected["outside_bounds"] > 1000  # the layout really is wrong
    args = ["ingest", str(LOG), "--dbc", str(dbc), "--channel", "speed_mps=VEHICLE_SPEED.SPEED"]
    result = cli_runner().invoke(app, args + ["--out", str(tmp_path / "t.csv")])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stdout.splitlines() if line.startswith("warning:")]
    assert warnings == [
        f"warning: {signal_line('D01.blf', dbc, expected)}",
        f"warning: {channel_line('D01.blf', expected)}",
    ]
    report = json.loads(cli_runner().invoke(app, args + ["--out", str(tmp_path / "t.csv"), "--json", "--force"]).stdout)
    signal = report["signal_ranges"]["VEHICLE_SPEED.SPEED"]
    assert (signal["minimum"], signal["maximum"], signal["unit"]) == (0, 250, "km/h")
    assert (signal["samples"], signal["outside"]) == (expected["samples"], expected["outside_dbc"])
    assert signal["observed_max"] == pytest.approx(expected["max_kmh"])
    channel = report["channel_ranges"]["speed_mps"]
    assert (channel["samples"], channel["outside"], channel["source"]) == (
        expected["samples"],
        expected["outside_bounds"],
        "can.bounds.speed_mps",
    )


def test_the_right_dbc_gives_no_range_warning_and_both_paths_count_alike(tmp_path, expected):
    dbc = wrong_dbc(tmp_path)
    reports = {}
    for reader in ("fast", "python-can"):
        section = CanSection(
            database=str(dbc), reader=reader, channels={"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}}
        )
        database, _ = load_database(dbc)
        mapped = map_channels(database, section, dbc)
        _, reports[reader] = ingest_log("D01", LOG, "can/D01.blf", database, mapped, section, ResampleSection())
    assert reports["fast"].signal_ranges == reports["python-can"].signal_ranges
    assert reports["fast"].channel_ranges == reports["python-can"].channel_ranges
    assert (
        reports["fast"].warnings
        == reports["python-can"].warnings
        == [
            signal_line("can/D01.blf", dbc, expected),
            channel_line("can/D01.blf", expected),
        ]
    )
    right = RAW / "can" / "vehicle.dbc"
    section = CanSection(database=str(right), channels={"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}})
    database, _ = load_database(right)
    _, report = ingest_log(
        "D01", LOG, "D01.blf", database, map_channels(database, section, right), section, ResampleSection()
    )
    assert report.warnings == [] and report.signal_ranges["VEHICLE_SPEED.SPEED"].outside == 0
    assert report.channel_ranges["speed_mps"].samples == expected["samples"]


def wrong_study(tmp_path, channels: str = "") -> tuple:
    """A one-driver study of D01 read with the wrong DBC."""
    raw = tmp_path / "raw"
    (raw / "can").mkdir(parents=True)
    shutil.copy(LOG, raw / "can" / "D01.blf")
    shutil.copy(wrong_dbc(tmp_path), raw / "can" / "vehicle.dbc")
    (raw / "drivers.csv").write_text("driver_id,group,can_log\nD01,ordinary,can/D01.blf\n")
    (raw / "mad-data.toml").write_text(
        '[study]\nname = "wrong byte order"\n\n[can]\ndatabase = "can/vehicle.dbc"\n\n[can.channels]\n'
        'speed_mps = { signal = "VEHICLE_SPEED.SPEED" }\n'
        + (channels or 'throttle_pct = { signal = "PEDALS.THROTTLE" }\n')
    )
    return raw


def test_build_and_validate_warn_and_the_report_counts(tmp_path, expected):
    raw = wrong_study(tmp_path)
    lines = [
        f"warning: D01: {signal_line('can/D01.blf', 'can/vehicle.dbc', expected)}",
        f"warning: D01: {channel_line('can/D01.blf', expected)}",
    ]
    result = cli_runner().invoke(app, ["validate", str(raw), "-j", "1"])
    assert result.exit_code == 0, result.output
    assert [line for line in result.stderr.splitlines() if "D01:" in line] == lines
    out = tmp_path / "processed"
    result = cli_runner().invoke(app, ["build", "--raw", str(raw), "--out", str(out), "-j", "1"])
    assert result.exit_code == 0, result.output
    assert [line for line in result.stderr.splitlines() if "D01:" in line] == lines
    report = json.loads((out / "ingest" / "D01.json").read_text())
    assert report["signal_ranges"]["VEHICLE_SPEED.SPEED"]["outside"] == expected["outside_dbc"]
    assert report["channel_ranges"]["speed_mps"]["outside"] == expected["outside_bounds"]
    assert report["warnings"] == [line.removeprefix("warning: D01: ") for line in lines]


def test_the_bounds_are_options(tmp_path, expected):
    raw = wrong_study(tmp_path)
    with open(raw / "mad-data.toml", "a") as handle:
        handle.write("\n[can.bounds]\nspeed_mps = [0, 200]\n")
    result = cli_runner().invoke(app, ["validate", str(raw), "-j", "1"])
    assert result.exit_code == 0, result.output
    assert "speed_mps:" not in result.stderr and "VEHICLE_SPEED.SPEED:" in result.stderr  # 181 m/s is under 200
    with open(raw / "mad-data.toml", "a") as handle:
        handle.write("steering_deg = [10, -10]\n")
    result = cli_runner().invoke(app, ["validate", str(raw), "-j", "1"])
    assert result.exit_code == 2
    assert re.fullmatch(
        rf"error: {re.escape(str(raw / 'mad-data.toml'))}:\d+: can\.bounds\.steering_deg: .*expected \[least, greatest\], "
        r"got \[10, -10\]\n",
        result.stderr,
    ), result.stderr


# ---- point 3: units


PEDAL_DBC = """VERSION ""

BO_ 256 SPEED: 8 ECU
 SG_ SPEED : 0|16@1+ (0.01,0) [0|250] "km/h" X

BO_ 512 PEDALS: 8 ECU
 SG_ BRAKE : 0|8@1+ (1,0) [0|255] "%" X
 SG_ GAS : 8|8@1+ (1,0) [0|255] "" X
"""


def pedal_log(tmp_path):
    """A candump log: SPEED at 36 km/h, and a brake pedal counting 0, 51, ..., 255 (a DBC that calls it %)."""
    lines = []
    for k in range(6):
        lines.append(f"({k * 0.1:.6f}) can0 200#{51 * k:02X}{51 * k:02X}000000000000")
        lines.append(f"({k * 0.1 + 0.01:.6f}) can0 100#{(3600).to_bytes(2, 'little').hex().upper()}000000000000")
    log, dbc = tmp_path / "drive.log", tmp_path / "car.dbc"
    log.write_text("\n".join(lines) + "\n")
    dbc.write_text(PEDAL_DBC)
    return log, dbc


def test_full_scale_is_honoured_by_ingest_whatever_the_unit_says(tmp_path):
    log, dbc = pedal_log(tmp_path)
    out = tmp_path / "t.csv"
    args = ["ingest", str(log), "--dbc", str(dbc), "--channel", "brake_pct=PEDALS.BRAKE", "--out", str(out)]
    result = cli_runner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert pd.read_csv(out)["brake_pct"].max() == 255.0  # what the DBC's "%" says: impossible, and told
    assert [line for line in result.stdout.splitlines() if line.startswith("warning")] == [
        "warning: drive.log: brake_pct: 4 of 6 samples outside the physical bounds [0, 100] % "
        "(can.bounds.brake_pct; observed 0 to 255)"  # 102, 153, 204, 255
    ]
    result = cli_runner().invoke(app, args + ["--full-scale", "brake_pct=255", "--force"])
    assert result.exit_code == 0, result.output
    assert pd.read_csv(out)["brake_pct"].tolist() == pytest.approx([0.0, 20.0, 40.0, 60.0, 80.0, 100.0])
    assert "warning" not in result.stdout
    result = cli_runner().invoke(app, args + ["--full-scale", "brake_pct=-3", "--force"])
    assert result.exit_code == 2
    assert result.stderr == "error: --full-scale: brake_pct: expected a number > 0, got '-3'\n"
    result = cli_runner().invoke(
        app, args + ["--channel", "speed_mps=SPEED.SPEED", "--full-scale", "speed_mps=100", "--force"]
    )
    assert result.exit_code == 2
    assert result.stderr == (
        "error: --full-scale speed_mps: full_scale applies to throttle_pct and brake_pct only, "
        "not speed_mps (its unit: km/h)\n"
    )


ACCEPTED_PEDAL = (
    "%, pct, percent; fraction, 1, 0-1 (0-1, times 100); switch, bool, on/off (any value > 0 is 100 %, else 0); "
    "with full_scale (the value that counts as 100 %): any unit but a switch, such as the pressures bar, kpa, "
    "mpa, pa, psi, a raw count, counts, raw, or none"
)


def test_a_unit_that_cannot_be_converted_names_the_file_and_line_and_lists_the_units(tmp_path):
    log, dbc = pedal_log(tmp_path)
    result = cli_runner().invoke(
        app,
        [
            "ingest",
            str(log),
            "--dbc",
            str(dbc),
            "--channel",
            "throttle_pct=PEDALS.GAS",
            "--out",
            str(tmp_path / "t.csv"),
        ],
    )
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: {dbc}:8: SG_ GAS: cannot convert unit none (the database states no unit) into throttle_pct; "
        f"accepted: {ACCEPTED_PEDAL} (set --unit throttle_pct=UNIT to override the database's unit)\n"
    )
    raw = wrong_study(tmp_path, 'throttle_pct = { signal = "PEDALS.BRAKE_SWITCH" }\n')
    result = cli_runner().invoke(app, ["validate", str(raw), "-j", "1"])
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: {raw / 'mad-data.toml'}:9: can.channels.throttle_pct.unit: cannot convert unit none (the "
        f"database states no unit) into throttle_pct; accepted: {ACCEPTED_PEDAL} (the unit vehicle.dbc:34 gives "
        "PEDALS.BRAKE_SWITCH; set `unit` to override it)\n"
    )


def test_full_scale_in_a_study_is_honoured_or_refused_at_its_line(tmp_path):
    raw = wrong_study(tmp_path, 'throttle_pct = { signal = "PEDALS.THROTTLE", unit = "%", full_scale = 50 }\n')
    database, _ = load_database(raw / "can" / "vehicle.dbc")
    section = CanSection(
        channels={
            "speed_mps": {"signal": "VEHICLE_SPEED.SPEED"},
            "throttle_pct": {"signal": "PEDALS.THROTTLE", "unit": "%", "full_scale": 50},
        }
    )
    mapped = {m.channel: m for m in map_channels(database, section, raw / "can" / "vehicle.dbc")}
    assert mapped["throttle_pct"].convert(np.array([25.0]))[0] == 50.0  # 25 of a full scale of 50
    raw = wrong_study(tmp_path / "b", 'throttle_pct = { signal = "PEDALS.THROTTLE" }\n')
    text = (raw / "mad-data.toml").read_text()
    (raw / "mad-data.toml").write_text(
        text.replace('"VEHICLE_SPEED.SPEED" }', '"VEHICLE_SPEED.SPEED", full_scale = 250 }')
    )
    result = cli_runner().invoke(app, ["validate", str(raw), "-j", "1"])
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: {raw / 'mad-data.toml'}:8: can.channels.speed_mps.full_scale: full_scale applies to throttle_pct "
        "and brake_pct only, not speed_mps (its unit: km/h)\n"
    )


def test_inspect_shows_each_signals_unit_range_scale_and_observed_values(tmp_path):
    log, dbc = pedal_log(tmp_path)
    found = inspect_log(log, dbc)
    brake = found.ids[1].details[0]
    assert (brake.name, brake.unit, brake.minimum, brake.maximum, brake.scale, brake.offset) == (
        "BRAKE",
        "%",
        0,
        255,
        1.0,
        0.0,
    )
    assert (brake.samples, brake.observed_min, brake.observed_max, brake.outside) == (6, 0.0, 255.0, 0)
    result = cli_runner().invoke(app, ["inspect", str(log), "--dbc", str(dbc)])
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert "              SPEED: km/h, range [0, 250], scale 0.01, offset 0; 6 sample(s), observed 36 to 36" in lines
    assert "              GAS: no unit, range [0, 255], scale 1, offset 0; 6 sample(s), observed 0 to 255" in lines
    data = json.loads(cli_runner().invoke(app, ["inspect", str(log), "--dbc", str(dbc), "--json"]).stdout)
    assert data["ids"][0]["signal_details"] == [
        {
            "name": "SPEED",
            "unit": "km/h",
            "minimum": 0,
            "maximum": 250,
            "scale": 0.01,
            "offset": 0.0,
            "samples": 6,
            "outside": 0,
            "observed_min": 36.0,
            "observed_max": 36.0,
        }
    ]
