"""Ingested telemetry against cantools applied frame by frame, written out the slow, obvious way."""

from pathlib import Path

import can
import cantools
import numpy as np
import pandas as pd
import pytest

from conftest import RAW
from mad_data.can.database import load_database
from mad_data.can.readers.asc import asc_start
from mad_data.can.reference import read_frames
from mad_data.core.errors import InputError

CHANNELS = {
    "speed_mps": ("VEHICLE_SPEED", "SPEED", 1 / 3.6),
    "throttle_pct": ("PEDALS", "THROTTLE", 1.0),
    "brake_pct": ("PEDALS", "BRAKE", 1.0),
    "steering_deg": ("STEERING", "STEER_ANGLE", 1.0),
}


def expected_telemetry(log: Path) -> pd.DataFrame:
    db = cantools.database.load_file(str(RAW / "can" / "vehicle.dbc"))
    frames = list(can.LogReader(str(log)))
    start = frames[0].timestamp
    end = max(f.timestamp for f in frames)
    grid = [k / 10 for k in range(int((end - start) * 10 + 1e-9) + 1)]
    out = {"t_s": grid}
    for channel, (message, signal, factor) in CHANNELS.items():
        series = [
            (f.timestamp - start, db.decode_message(f.arbitration_id, f.data)[signal] * factor)
            for f in frames
            if f.arbitration_id == db.get_message_by_name(message).frame_id
        ]
        values, i, last = [], 0, None
        for t in grid:
            while i < len(series) and series[i][0] <= t:
                last = series[i]
                i += 1
            values.append(last[1] if last is not None and t - last[0] <= 1.0 else float("nan"))
        out[channel] = values
    return pd.DataFrame(out)


@pytest.mark.parametrize("driver,log", [("D01", "D01.blf"), ("D02", "D02.asc.gz"), ("D03", "D03.log.gz")])
def test_telemetry_equals_cantools_frame_by_frame(built, driver, log):
    ours = pd.read_parquet(built / "telemetry" / f"driver={driver}" / "part-0.parquet")
    expected = expected_telemetry(RAW / "can" / log)
    assert list(ours.columns) == ["driver_id", *expected.columns]
    assert len(ours) == len(expected)
    assert set(ours["driver_id"]) == {driver}
    np.testing.assert_allclose(ours["t_s"], expected["t_s"], rtol=0, atol=1e-12)
    for channel in CHANNELS:
        np.testing.assert_allclose(ours[channel], expected[channel], rtol=1e-12, atol=1e-12, equal_nan=True)


def test_ingest_report_counts_frames(built):
    import json

    report = json.loads((built / "ingest" / "D01.json").read_text())
    frames = list(can.LogReader(str(RAW / "can" / "D01.blf")))
    assert report["frames_read"] == len(frames)
    ids = pd.Series([f.arbitration_id for f in frames]).value_counts()
    assert report["frames_decoded"] == {"PEDALS": ids[0x2C1], "STEERING": ids[0x025], "VEHICLE_SPEED": ids[0x0B4]}
    assert report["unknown_ids"] == {
        "0x18FEF100": ids[0x18FEF100],
        "0x1A0": ids[0x1A0],
        "0x3E1": ids[0x3E1],
        "0x3F1": ids[0x3F1],
    }
    assert report["bad_frames"] == 0 and report["start_unix_s"] == pytest.approx(frames[0].timestamp, abs=1e-6)


def test_asc_start_is_read_as_utc_with_milliseconds():
    # The sample's D02 drive starts on 3 June 2024 at 09:50:00.250 UTC (start_time(1), in ms)
    assert asc_start(RAW / "can" / "D02.asc.gz") == 1717408200.25
    frames = read_frames(RAW / "can" / "D02.asc.gz")
    first = [f.timestamp for f in can.LogReader(str(RAW / "can" / "D02.asc.gz"))][0]  # relative to the header
    assert frames.t[0] == pytest.approx(1717408200.25 + first, abs=1e-6)
    assert 0 <= first < 0.001


def test_unknown_log_format_is_an_input_error(tmp_path):
    path = tmp_path / "drive.xyz"
    path.write_text("nothing")
    with pytest.raises(InputError, match=r"unknown CAN log format '\.xyz'"):
        read_frames(path)


def test_broken_database_names_the_file(tmp_path):
    dbc = tmp_path / "broken.dbc"
    dbc.write_text('VERSION ""\nBO_ 100 M: 8 X\n SG_ S : 0|8@1+ (1,0) [0|255] "" X\nBO_ oops\n')
    with pytest.raises(InputError) as caught:
        load_database(dbc)
    assert caught.value.path == str(dbc)
    assert "cannot load signal database" in caught.value.message
