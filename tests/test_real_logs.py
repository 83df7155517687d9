"""The two real recordings in ../shared/data/can, decoded by the toolkit and, frame by frame, by
cantools in the test itself."""

import csv
import math

import cantools
import numpy as np
import pytest

from conftest import shared
from mad_data.can.database import j1939_pgn, load_database
from mad_data.can.decode import decode, plan_signal
from mad_data.can.ingest import MappedSignal, _matcher, ingest_log
from mad_data.can.readers import iter_chunks
from mad_data.core.config import CanSection, ResampleSection


def rav4():
    folder = shared("can", "verifiedcan_rav4_2019")
    return folder / "2020-02-03-14-31-11-510096__CAN_Message_.csv", folder / "toyota_rav4_2019.dbc"


def hold_naive(series, grid, max_gap):
    values, i, last = [], 0, None
    for t in grid:
        while i < len(series) and series[i][0] <= t:
            last = series[i]
            i += 1
        values.append(last[1] if last is not None and t - last[0] <= max_gap else math.nan)
    return np.array(values)


#: the RAV4 signals' conversion to the canonical units (None: a switch, 100 % when pressed)
RAV4_FACTORS = {"speed_mps": 1 / 3.6, "throttle_pct": 100.0, "brake_pct": None, "steering_deg": 1.0}


def rav4_expected(database, log, signals: dict[str, str]) -> tuple[int, dict[str, np.ndarray]]:
    """The bus-0 frames of the RAV4 log and each channel on the 10 Hz grid, the obvious way:
    csv rows, cantools decoding frame by frame, the last value held at most 1 s."""
    with open(log, newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["Bus"] == "0"]
    times = [float(r["Time"]) for r in rows]
    start, end = min(times), max(times)
    grid = [k / 10 for k in range(int((end - start) * 10 + 1e-9) + 1)]
    expected = {}
    for channel, name in signals.items():
        message_name, signal_name = name.split(".")
        message = database.get_message_by_name(message_name)
        factor = RAV4_FACTORS[channel]
        series = []
        for r in rows:
            if int(r["MessageID"]) == message.frame_id:
                value = message.decode(bytes.fromhex(r["Message"]), decode_choices=False)[signal_name]
                value = (100.0 if value > 0 else 0.0) if factor is None else value * factor
                series.append((float(r["Time"]) - start, value))
        expected[channel] = hold_naive(series, grid, 1.0)
    return len(rows), expected


def test_rav4_database_loads_with_a_warning_naming_the_line():
    _, dbc = rav4()
    with pytest.raises(cantools.database.UnsupportedDatabaseFormatError):
        cantools.database.load_file(str(dbc))  # cantools alone refuses it
    database, warnings = load_database(dbc)
    assert warnings == [f"{dbc}:753: value table for GEAR in message 295, which has no such signal; ignored"]
    assert database.get_message_by_name("SPEED").get_signal_by_name("SPEED").unit == "kph"


def test_rav4_panda_csv_frames_match_a_plain_csv_parse():
    log, _ = rav4()
    chunks = list(iter_chunks(log))
    with open(log, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert sum(len(c) for c in chunks) == len(rows) == 68178
    t = np.concatenate([c.t for c in chunks])
    ids = np.concatenate([c.can_id for c in chunks])
    bus = np.concatenate([c.channel for c in chunks])
    data = np.concatenate([c.data for c in chunks])
    length = np.concatenate([c.length for c in chunks])
    assert np.array_equal(t, [float(r["Time"]) for r in rows])
    assert np.array_equal(ids, [int(r["MessageID"]) for r in rows])
    assert np.array_equal(bus, [int(r["Bus"]) for r in rows])
    for k in (0, 1, 500, 68177):
        payload = bytes.fromhex(rows[k]["Message"])
        assert bytes(data[k, : length[k]]) == payload and length[k] == int(rows[k]["MessageLength"])
    assert len(np.unique(ids)) == 176


def test_rav4_drive_decodes_as_cantools_frame_by_frame():
    log, dbc = rav4()
    database, _ = load_database(dbc)
    channels = {
        "speed_mps": {"signal": "SPEED.SPEED"},
        "throttle_pct": {"signal": "GAS_PEDAL.GAS_PEDAL", "unit": "fraction"},
        "brake_pct": {"signal": "BRAKE_MODULE.BRAKE_PRESSED", "unit": "switch"},
        "steering_deg": {"signal": "STEER_ANGLE_SENSOR.STEER_ANGLE"},
    }
    can = CanSection(database="x", channels=channels, bus=0)
    from mad_data.can.ingest import map_channels

    mapped = map_channels(database, can, dbc)
    table, report = ingest_log("RAV4", log, log.name, database, mapped, can, ResampleSection(max_gap_s=1.0))
    frames, expected = rav4_expected(database, log, {c: spec["signal"] for c, spec in channels.items()})
    assert report.frames_read == frames == 39331
    for channel, values in expected.items():
        assert len(table) == len(values)
        np.testing.assert_array_equal(table[channel].to_numpy(), values)
    speed = table["speed_mps"]
    assert speed.max() * 3.6 == pytest.approx(46.74) and speed.min() == 0
    assert report.gaps["speed_mps"] >= 1  # the logger dropped frames: gaps up to 1.44 s


def test_j1939_mf4_matches_on_pgn_and_decodes_as_cantools():
    folder = shared("can", "css_j1939_mf4")
    log, dbc = folder / "00000001.MF4", folder / "CSS-Electronics-SAE-J1939-DEMO.dbc"
    database, warnings = load_database(dbc)
    assert warnings == []
    mapped = [
        MappedSignal(
            "speed_mps",
            database.get_message_by_name("CCVS1").frame_id,
            "CCVS1",
            "WheelBasedVehicleSpeed",
            lambda v: np.asarray(v) / 3.6,
        ),
        MappedSignal(
            "throttle_pct",
            database.get_message_by_name("EEC1").frame_id,
            "EEC1",
            "EngineSpeed",
            lambda v: np.asarray(v),
        ),
    ]
    messages, match = _matcher(database, mapped, "auto")
    chunks = list(iter_chunks(log))
    assert sum(len(c) for c in chunks) == 150411
    import can

    reference = list(can.LogReader(str(log)))
    for message in messages:
        pgn = j1939_pgn(message.frame_id)
        expected = sorted(
            (m.timestamp, message.decode(bytes(m.data), decode_choices=False))
            for m in reference
            if m.is_extended_id and j1939_pgn(m.arbitration_id) == pgn
        )
        assert len(expected) > 100
        got_t, got = [], {s.name: [] for s in message.signals}
        for chunk in chunks:
            rows = np.flatnonzero(match(chunk) == messages.index(message))
            got_t.extend(chunk.t[rows].tolist())
            for signal in message.signals:
                values, carried = decode(chunk.data[rows], plan_signal(message, signal.name))
                got[signal.name].extend(values.tolist())
        order = np.argsort(got_t, kind="stable")
        assert np.array_equal(np.asarray(got_t)[order], [t for t, _ in expected])
        for signal in message.signals:
            assert np.array_equal(np.asarray(got[signal.name])[order], [d[signal.name] for _, d in expected])
    # exact matching finds nothing: the DBC's source address (0xFE) is not the logger's
    exact, match_exact = _matcher(database, mapped, "exact")
    assert all((match_exact(c) < 0).all() for c in chunks)
    can_section = CanSection(
        database="x",
        channels={
            "speed_mps": {"signal": "CCVS1.WheelBasedVehicleSpeed"},
            "throttle_pct": {"signal": "EEC1.EngineSpeed", "unit": "%"},
        },
    )
    table, report = ingest_log("TRUCK", log, log.name, database, mapped, can_section, ResampleSection())
    assert report.frames_decoded["EEC1"] > 1000 and report.frames_decoded["CCVS1"] > 100
    assert (table["speed_mps"].dropna() == 0).all()  # the vehicle is stationary
    assert (table["throttle_pct"].dropna() == 0).all()  # engine speed (rpm): the engine is off
