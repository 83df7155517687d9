"""Issue 26, points 6 and 7: frames that cannot exist are bad frames with their line, and signal
databases that would hang cantools or crash a decoding plan are refused in one line.

Every input is generated here (by benchmarks/hostile_can.py's generators) and run through the
command line in a child process limited to 60 s and a 2 GB address space."""

from __future__ import annotations

import resource
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import RAW, REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import hostile_can as hostile

from mad_data.can import database_checks
from mad_data.can.database import load_database
from mad_data.can.decode import plan_signal
from mad_data.can.frames import concat
from mad_data.can.readers import candump, iter_chunks
from mad_data.core.errors import InputError

DBC = RAW / "can" / "vehicle.dbc"
SPEED = "speed_mps=VEHICLE_SPEED.SPEED"


def _bounded():
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


def cli(*args):
    started = time.perf_counter()
    run = subprocess.run(
        [sys.executable, "-m", "mad_data", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_bounded,
        cwd=REPO,
    )
    run.seconds = time.perf_counter() - started
    return run


def one_error(run) -> str:
    assert run.returncode == 2, run.stderr
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr
    return lines[0]


def ingest(tmp_path, log, dbc=DBC, *extra):
    return cli("ingest", log, "--dbc", dbc, "--channel", SPEED, "--out", tmp_path / "out.parquet", *extra)


# --- 6. frames that cannot exist ---------------------------------------------------------------

IMPOSSIBLE = {
    "id30": "id 2ABCDEF0 has more than 29 bits and is no error frame",
    "id32": "id FFFFFFFF has more than 29 bits and is no error frame",
    "id800": "standard id 800 is above 7FF (11 bits)",
    "fd13": "a CAN FD frame of 13 bytes (CAN FD lengths: 0-8, 12, 16, 20, 24, 32, 48, 64)",
}


@pytest.mark.parametrize("kind", sorted(IMPOSSIBLE))
def test_impossible_candump_frame_is_one_error_naming_its_line(tmp_path, kind):
    log = hostile.candump_impossible(tmp_path / f"{kind}.log", kind, line=100)
    assert one_error(ingest(tmp_path, log)) == f"error: {log}:100: {IMPOSSIBLE[kind]}"
    assert not (tmp_path / "out.parquet").exists()


@pytest.mark.parametrize("kind", sorted(IMPOSSIBLE))
def test_impossible_candump_frame_is_counted_when_skipped(tmp_path, kind):
    log = hostile.candump_impossible(tmp_path / f"{kind}.log", kind, line=100)
    chunks = list(iter_chunks(log))
    assert [(e.line, e.message) for c in chunks for e in c.bad] == [(100, IMPOSSIBLE[kind])]
    assert sum(len(c) for c in chunks) == 45719 - 1  # the sample's D03 has 45,719 frames


def test_impossible_frames_in_bulk_go_through_the_tokenizer_and_are_counted(tmp_path, monkeypatch):
    """More impossible lines in a block than the one-by-one path takes: each still counted."""
    lines = []
    for k in range(3 * candump.ONE_BY_ONE):
        t = 1717405200.0 + k * 0.01
        lines.append(f"({t:.6f}) can0 0B4#0020002300000400")
        lines.append(f"({t + 0.001:.6f}) can0 {('800', 'FFFFFFFF', '3ABCDEF0')[k % 3]}#0011")
        lines.append(f"({t + 0.002:.6f}) can0 20000004#0000000000000000")  # a controller error frame
    log = tmp_path / "bulk.log"
    log.write_text("\n".join(lines) + "\n")
    chunks = list(iter_chunks(log))
    frames = concat(chunks)
    bad = [e for c in chunks for e in c.bad]
    assert len(frames) == 3 * candump.ONE_BY_ONE and set(frames.can_id.tolist()) == {0xB4}
    assert len(bad) == 3 * candump.ONE_BY_ONE
    assert [e.line for e in bad[:3]] == [2, 5, 8]


def test_the_fast_path_stays_vectorised_for_valid_and_error_frames(tmp_path, monkeypatch):
    lines = [f"({k * 0.01:.6f}) can0 {('0B4', '7FF', '1FFFFFFF', '200000B4')[k % 4]}#00112233" for k in range(4000)]
    log = tmp_path / "ok.log"
    log.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(candump, "_slow_lines", None)  # never reached
    monkeypatch.setattr(candump, "_parse_general", None)
    frames = concat(list(iter_chunks(log)))
    assert len(frames) == 3000 and sorted(set(frames.can_id.tolist())) == [0xB4, 0x7FF, 0x1FFFFFFF]


def test_panda_csv_whose_length_says_64_of_8_bytes(tmp_path):
    log = hostile.panda_csv_length_lie(tmp_path / "lie.csv", bad_line=100)
    line = one_error(ingest(tmp_path, log))
    assert line == f"error: {log}:100: MessageLength: says 64 bytes, the payload holds 8"
    chunks = list(iter_chunks(log))
    assert [(e.line, e.field) for c in chunks for e in c.bad] == [(100, "MessageLength")]
    assert sum(len(c) for c in chunks) == 299


def test_panda_csv_impossible_payloads_are_counted_by_line(tmp_path):
    rows = ["Time,Bus,MessageID,Message,MessageLength"]
    rows += [f"{1 + i * 0.01:.2f},0,180,0020002300000400,8" for i in range(20)]
    rows[5] = "1.05,0,180," + "00" * 13 + ",13"  # no CAN FD length
    rows[9] = "1.09,0,180," + "AB" * 100 + ",100"  # 100 bytes
    rows[12] = "1.12,0,536870912,0011,2"  # 2^29
    log = tmp_path / "mixed.csv"
    log.write_text("\n".join(rows) + "\n")
    chunks = list(iter_chunks(log))
    assert [(e.line, e.field) for c in chunks for e in c.bad] == [(6, "Message"), (10, "Message"), (13, "MessageID")]
    assert sum(len(c) for c in chunks) == 17
    assert np.all(concat(chunks).length == 8)


# --- 7. databases that hang or crash -----------------------------------------------------------


@pytest.mark.parametrize(
    "make, expected",
    [
        (
            lambda d: hostile.dbc_long_message(d / "long.dbc"),
            "{path}:50: message HUGE (BO_ 2000) is 99999 bytes long; a CAN frame holds at most 64",
        ),
        (
            lambda d: hostile.kcd_long_message(d / "long.kcd"),
            "{path}: message HUGE (id 0x7D0) is 99999 bytes long; a CAN frame holds at most 64",
        ),
        (
            lambda d: hostile.sym_long_message(d / "long.sym"),
            "{path}:6: message [HUGE] is 99999 bytes long; a CAN frame holds at most 64",
        ),
        (
            lambda d: hostile.dbc_many_signals(d / "many.dbc"),
            "{path}:4147: message MANY (BO_ 2001) has more than 4096 signals",
        ),
    ],
    ids=["dbc-99999", "kcd-99999", "sym-99999", "dbc-400k-signals"],
)
def test_database_bounds_are_checked_before_cantools(tmp_path, make, expected):
    path = make(tmp_path)
    for run in (
        ingest(tmp_path, RAW / "can" / "D03.log.gz", path),
        cli("inspect", RAW / "can" / "D01.blf", "--dbc", path),
    ):
        assert one_error(run) == "error: " + expected.format(path=path)
        assert run.seconds < 30


def test_sym_long_message_is_about_a_hundred_bytes(tmp_path):
    assert 80 <= hostile.sym_long_message(tmp_path / "x.sym").stat().st_size <= 110


def test_garbage_sym_is_refused_by_its_header(tmp_path):
    path = hostile.sym_garbage(tmp_path / "junk.sym")
    line = one_error(ingest(tmp_path, RAW / "can" / "D03.log.gz", path))
    assert line.startswith(f"error: {path}:") and "not a SYM database: its first line is" in line
    assert line.endswith("not `FormatVersion=6.0`")


@pytest.mark.parametrize(
    "kind, line, problem",
    [
        ("negative-start", 32, "message PEDALS, signal THROTTLE: start bit -4 is negative"),
        (
            "scale-1e308",
            22,
            "message VEHICLE_SPEED, signal SPEED: scale 1e+308 and offset 0.0 overflow float64 over the 16-bit raw range",
        ),
        ("float16", 22, "message VEHICLE_SPEED, signal SPEED: a float signal of 16 bits (IEEE floats are 32 or 64)"),
    ],
)
def test_signal_no_plan_can_decode_is_one_error(tmp_path, kind, line, problem):
    path = hostile.dbc_bad_signal(tmp_path / f"{kind}.dbc", kind)
    mapped = ("--channel", "throttle_pct=PEDALS.THROTTLE") if "THROTTLE" in problem else ()
    assert one_error(ingest(tmp_path, RAW / "can" / "D03.log.gz", path, *mapped)) == f"error: {path}:{line}: {problem}"
    database, warnings = load_database(path)  # the database loads; only the mapped signal is refused
    assert warnings == [f"{path}:{line}: {problem} (not decoded)"]


def test_a_signal_no_plan_can_decode_that_no_channel_maps_is_a_warning(tmp_path):
    """ENGINE.ENGINE_RPM as a 16-bit float: no channel maps it, so the log is ingested, the
    warning names it, and inspect lists the message without decoding that signal."""
    path = hostile.dbc_with(tmp_path / "rpm16.dbc", "\nSIG_VALTYPE_ 416 ENGINE_RPM : 1;\n")
    done = ingest(tmp_path, RAW / "can" / "D03.log.gz", path)
    assert done.returncode == 0, done.stderr
    problem = "message ENGINE, signal ENGINE_RPM: a float signal of 16 bits (IEEE floats are 32 or 64) (not decoded)"
    assert f"warning: {path}:27: {problem}" in done.stdout.splitlines()
    assert "Traceback" not in done.stderr
    shown = subprocess.run(
        [sys.executable, "-m", "mad_data", "inspect", str(RAW / "can" / "D03.log.gz"), "--dbc", str(path)],
        capture_output=True,
        text=True,
    )
    assert shown.returncode == 0 and "ENGINE" in shown.stdout and "Traceback" not in shown.stderr


def test_plan_signal_refuses_what_it_cannot_decode(tmp_path):
    import cantools

    path = hostile.dbc_bad_signal(tmp_path / "f16.dbc", "float16")
    database = cantools.database.load_file(str(path))
    with pytest.raises(ValueError, match="message VEHICLE_SPEED, signal SPEED: a float signal of 16 bits"):
        plan_signal(database.get_message_by_name("VEHICLE_SPEED"), "SPEED")


def test_database_file_size_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setattr(database_checks, "MAX_DATABASE_BYTES", 1000)
    with pytest.raises(InputError, match=r"bytes, more than the 1000 a signal database may have here"):
        load_database(DBC)


def test_a_parse_that_runs_too_long_is_stopped(tmp_path, monkeypatch):
    from mad_data.can import database

    def forever(path):
        while True:
            time.sleep(0.01)

    monkeypatch.setattr(database, "_parse", forever)
    monkeypatch.setattr(database_checks, "PARSE_SECONDS", 0.2)
    path = hostile.dbc_with(tmp_path / "slow.dbc")
    started = time.perf_counter()
    with pytest.raises(InputError, match=r"did not finish parsing the signal database within 0.2 s"):
        load_database(path)
    assert time.perf_counter() - started < 5
    import signal

    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0


def test_the_sample_and_real_databases_still_load():
    database, warnings = load_database(DBC)
    assert len(database.messages) == 5 and warnings == []
