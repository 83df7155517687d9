"""Issue 12, CAN ingest: hostile inputs are refused quickly, in bounded memory, with one
InputError naming the file, the line (or frame) and the limit — never a traceback.

The inputs are generated here (by the generators of benchmarks/hostile_can.py), at sizes the
configured limits make small; benchmarks/hostile_can.py runs them at full size."""

from __future__ import annotations

import gzip
import subprocess
import sys

import pytest

from conftest import RAW, REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import hostile_can as hostile

from mad_data.can.database import load_database
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.can.readers import iter_chunks
from mad_data.can.readers.base import MIN_INFLATED_BYTES, Limits
from mad_data.core.config import CanSection, ResampleSection
from mad_data.core.errors import InputError

CHANNELS = {"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}, "throttle_pct": {"signal": "PEDALS.THROTTLE"}}


def ingest(path, database=RAW / "can" / "vehicle.dbc", resample=None, **options):
    db, _ = load_database(database)
    can = CanSection(database="can/vehicle.dbc", channels=CHANNELS, **options)
    return ingest_log("D", path, path.name, db, map_channels(db, can, database), can, resample or ResampleSection())


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def assert_one_error_line(run, *needles):
    assert run.returncode == 2, run.stderr
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr
    assert "Traceback" not in run.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def build(tmp_path, log, extra=None, database=None):
    raw = hostile.study(tmp_path, log, extra, database)
    return cli("build", "--raw", raw, "--out", tmp_path / "out", "--quiet", "--jobs", "2")


# --- 1. BLF zlib bomb ---------------------------------------------------------------------------


def test_blf_container_inflating_past_its_stated_size_is_refused(tmp_path):
    path = hostile.blf_bomb(tmp_path / "bomb.blf", 16 << 20)  # says 128 KiB, holds 16 MiB
    with pytest.raises(InputError) as caught:
        list(iter_chunks(path))
    assert caught.value.path == str(path)
    assert "container at byte 144 inflates to more than the 131072 bytes its header states" in str(caught.value)


def test_blf_containers_past_the_inflate_limit_are_refused(tmp_path):
    path = hostile.blf_bomb(tmp_path / "bomb.blf", 8 << 20, claimed=8 << 20, containers=12)
    with pytest.raises(InputError, match=r"inflate to more than 67108864 bytes \(the least"):
        list(iter_chunks(path))
    with pytest.raises(InputError, match=r"can.max_inflated_bytes = 20000000"):
        list(iter_chunks(path, limits=Limits(max_inflated_bytes=20_000_000)))


def test_blf_bomb_from_the_command_line(tmp_path):
    run = build(tmp_path, hostile.blf_bomb(tmp_path / "bomb.blf", 4 << 20))
    assert_one_error_line(run, "bomb.blf", "decompression bomb")


# --- 2. gzip text logs: no newline, blank lines, one huge line -----------------------------------


def test_gz_without_newline_is_refused_at_the_line_limit(tmp_path):
    path = hostile.gz_repeated(tmp_path / "bomb.asc.gz", b"A", 32 << 20)
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert (caught.value.path, caught.value.line) == (str(path), 1)
    assert "can.max_line_bytes = 65536" in str(caught.value)
    with pytest.raises(InputError, match="can.max_line_bytes = 1000"):
        ingest(path, max_line_bytes=1000)


def test_one_long_line_inside_a_log_names_its_line(tmp_path):
    path = hostile.asc_long_token(tmp_path / "token.asc", 70_000)
    with pytest.raises(InputError, match="line longer than can.max_line_bytes = 65536 bytes") as caught:
        ingest(path)
    assert caught.value.line == next(i for i, line in enumerate(path.read_text().splitlines(), 1) if len(line) > 65536)
    candump = hostile.candump_lines()
    candump[99] = candump[99].rstrip("\n") + "F" * 5000 + "\n"
    (tmp_path / "long.log").write_text("".join(candump))
    with pytest.raises(InputError, match="can.max_line_bytes = 4096") as caught:
        ingest(tmp_path / "long.log", max_line_bytes=4096)
    assert caught.value.line == 100


def test_gz_past_the_inflate_ratio_is_refused_naming_the_limit(tmp_path):
    path = hostile.gz_repeated(tmp_path / "blank.log.gz", b"\n", 200 << 20)  # ~200 KB inflating 1000x
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert caught.value.path == str(path)
    assert f"inflates to more than {MIN_INFLATED_BYTES} bytes" in str(caught.value)
    with pytest.raises(InputError, match=r"can.max_inflated_bytes = 1000000;"):
        ingest(path, max_inflated_bytes=1_000_000)
    with pytest.raises(InputError, match=r"bytes = can.max_inflate_ratio \(500\) x the \d+ compressed bytes"):
        ingest(path, max_inflate_ratio=500)


def test_blank_lines_are_skipped_cheaply_and_keep_line_numbers(tmp_path):
    lines = hostile.candump_lines()
    blank = "\n" * 3_000_000
    bad = "garbage\n"
    (tmp_path / "blank.log").write_text("".join(lines[:10]) + blank + bad + "\n\r\n" * 1000 + "".join(lines[10:]))
    with pytest.raises(InputError) as caught:
        ingest(tmp_path / "blank.log")
    assert caught.value.line == 10 + 3_000_000 + 1
    table, report = ingest(tmp_path / "blank.log", on_bad_frame="skip")
    reference, _ = ingest(RAW / "can" / "D03.log.gz")
    assert report.bad_frames == 1 and table.equals(reference)


def test_gz_bomb_from_the_command_line(tmp_path):
    run = build(tmp_path, hostile.gz_repeated(tmp_path / "bomb.asc.gz", b"A", 8 << 20))
    assert_one_error_line(run, "bomb.asc.gz:1:", "can.max_line_bytes = 65536")


# --- 3. DBC: unused VAL_ lines, loaded once ------------------------------------------------------


def test_unused_value_tables_load_in_linear_time_and_once_per_process(tmp_path, monkeypatch):
    import cantools

    path = hostile.unused_val_dbc(tmp_path / "v.dbc", 5000)
    parses = []
    real = cantools.database.load_string
    monkeypatch.setattr(cantools.database, "load_string", lambda *a, **k: parses.append(1) or real(*a, **k))
    database, warnings = load_database(path)
    # cantools 45.1+: the strict try fails, then all 5,000 unused VAL_ lines are set aside in one
    # pass; earlier cantools load the file as it is (one parse) and the lines are found by a scan
    assert len(parses) in (1, 2)
    parsed = len(parses)
    assert len(warnings) == 5000 and warnings[0].startswith(f"{path}:")
    again, warnings_again = load_database(path)
    assert again is database and warnings_again == warnings and len(parses) == parsed
    path.write_text(path.read_text() + "\n")  # new content: loaded again
    assert load_database(path)[0] is not database


def test_a_database_of_too_many_messages_is_refused_before_parsing(tmp_path, monkeypatch):
    from mad_data.can import database as module

    path = hostile.many_messages_dbc(tmp_path / "many.dbc", module.MAX_DATABASE_MESSAGES + 10)
    with pytest.raises(InputError, match=r"many.dbc: defines 20015 messages \(BO_ lines\), more than the 20000"):
        load_database(path)
    monkeypatch.setattr(module, "MAX_DATABASE_MESSAGES", 30_000)
    assert len(load_database(path)[0].messages) == 20015  # under the limit it loads


# --- 4. resampling: grid bounded in samples; timestamp jumps -------------------------------------


def test_grid_is_bounded_in_samples(tmp_path):
    path = hostile.candump_moved(tmp_path / "moved.log", 80_000)
    with pytest.raises(InputError) as caught:
        ingest(path, resample=ResampleSection(rate_hz=1000, max_jump_s=1e9))
    assert caught.value.path == str(path)
    assert "more than resample.max_samples = 10000000" in str(caught.value)
    path = hostile.candump_moved(tmp_path / "century.log", 100 * 365.25 * 86400)
    with pytest.raises(InputError, match="resample.max_samples = 10000000"):
        ingest(path, resample=ResampleSection(max_duration_s=1e10, max_jump_s=1e12))
    with pytest.raises(InputError, match="resample.max_samples = 1000"):
        ingest(RAW / "can" / "D03.log.gz", resample=ResampleSection(max_samples=1000))


def test_one_timestamp_far_off_names_its_line(tmp_path):
    path = hostile.candump_moved(tmp_path / "moved.log", 80_000, line=2000)
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert (caught.value.path, caught.value.line) == (str(path), 2000)
    assert "jumps +80000 s" in str(caught.value) and "resample.max_jump_s = 3600" in str(caught.value)
    moved = hostile.candump_moved(tmp_path / "m.log", 80_000, line=2000)
    run = build(tmp_path, moved)
    assert_one_error_line(run, "m.log:2000:", "resample.max_jump_s")


def test_blf_timestamp_jump_names_the_frame(tmp_path):
    with pytest.raises(InputError, match=r"resample.max_jump_s = 0.0005;") as caught:
        ingest(RAW / "can" / "D01.blf", resample=ResampleSection(max_jump_s=0.5 / 1000))
    assert caught.value.field == "frame 1" and "from the frame before (frame 0)" in str(caught.value)


# --- 5. one line instead of a traceback ----------------------------------------------------------


def test_signal_longer_than_its_message(tmp_path):
    dbc = hostile._long_signal_dbc(tmp_path / "v.dbc")
    database, _ = load_database(dbc)
    can = CanSection(database="v.dbc", channels=CHANNELS)
    with pytest.raises(InputError) as caught:
        map_channels(database, can, dbc)
    assert (caught.value.path, caught.value.line) == (str(dbc), 22)
    assert "VEHICLE_SPEED.SPEED (big-endian, start bit 3, 64 bits) does not fit in the message's 8 bytes" in str(
        caught.value
    )
    run = build(tmp_path, RAW / "can" / "D01.blf", database=dbc)
    assert_one_error_line(run, "vehicle.dbc:22:", "does not fit")


@pytest.mark.parametrize(
    "name, make, expected",
    [
        ("cut.asc.gz", hostile._truncated_gz, "truncated gzip"),
        ("crc.log.gz", hostile._bad_crc_gz, "not a valid gzip file"),
        (
            "plain.asc.gz",
            lambda p: hostile._write(p, b"date Mon Jun 3 09:00:00 2024\n" * 10),
            "not a valid gzip file [(]BadGzipFile",
        ),
        ("random.log.gz", lambda p: hostile._write(p, b"\x1f\x8b" + bytes(range(256)) * 4), "not a valid gzip file"),
    ],
)
def test_broken_gzip(tmp_path, name, make, expected):
    path = make(tmp_path / name)
    with pytest.raises(InputError, match=expected) as caught:
        ingest(path)
    assert caught.value.path == str(path)


def test_truncated_gzip_from_the_command_line(tmp_path):
    run = build(tmp_path, hostile._truncated_gz(tmp_path / "cut.asc.gz"))
    assert "Aborted" not in run.stderr
    assert_one_error_line(run, "cut.asc.gz", "truncated gzip")


def test_sqlite_log_with_a_text_timestamp(tmp_path):
    path = hostile.sqlite_text_timestamp(tmp_path / "log.db")
    with pytest.raises(InputError, match="timestamp 'yesterday' is not a number") as caught:
        ingest(path)
    assert caught.value.path == str(path) and caught.value.field == "frame 10"


def test_mf4_with_garbage_after_its_magic_gives_one_line(tmp_path):
    path = hostile.mf4_garbage(tmp_path / "junk.mf4")
    code = (
        "import sys; from pathlib import Path; from mad_data.can.readers import iter_chunks\n"
        "from mad_data.core.errors import InputError\n"
        f"try:\n    list(iter_chunks(Path({str(path)!r})))\nexcept InputError as e:\n    print(e)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "cannot open as MDF" in run.stdout and str(path) in run.stdout
    assert run.stderr == ""  # no asammdf __del__ traceback at exit


def test_huge_asc_token_is_never_a_frame(tmp_path):
    path = hostile.asc_long_token(tmp_path / "token.asc", 200_000)
    with pytest.raises(InputError, match="can.max_line_bytes"):
        ingest(path, on_bad_frame="error")
    with pytest.raises(InputError, match="can.max_line_bytes"):
        ingest(path, on_bad_frame="skip")  # a limit, not a bad frame to count


def test_panda_csv_bad_value_names_its_line(tmp_path):
    path = hostile.panda_csv_bad(tmp_path / "bad.csv", bad_line=100)
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert (caught.value.path, caught.value.line, caught.value.field) == (str(path), 100, "MessageID")
    assert "'abc' is not a int64 value" in str(caught.value)
    from mad_data.can.readers import csvlog

    big = hostile.panda_csv_bad(tmp_path / "big.csv", bad_line=40_000, rows=50_000)
    with pytest.raises(InputError) as caught:
        list(csvlog.iter_panda_chunks(big, block_size=1 << 16))
    assert caught.value.line == 40_000


# --- 6. validate: a few lines per file, and what the file looks like ----------------------------


def test_validate_caps_problems_per_file_and_says_what_a_file_looks_like(tmp_path):
    raw = hostile.study(tmp_path, hostile._write(tmp_path / "random.asc", bytes(range(1, 256)) * 4000))
    drivers = (raw / "drivers.csv").read_text().splitlines(keepends=True)
    (raw / "drivers.csv").write_text("".join(drivers[:5]))  # four drivers: a quick validate
    blf = raw / "can" / "D04.asc"
    blf.write_bytes((RAW / "can" / "D04.blf").read_bytes())
    drivers = (raw / "drivers.csv").read_text().replace("can/D04.blf", "can/D04.asc")
    (raw / "drivers.csv").write_text(drivers)
    run = cli("validate", raw, "--quiet", "--jobs", "1")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    lines = run.stderr.splitlines()
    random_lines = [line for line in lines if "random.asc" in line]
    assert len(random_lines) == 1 and "looks like a binary file" in random_lines[0]
    blf_lines = [line for line in lines if "D04.asc" in line]
    assert blf_lines == [f"error: {blf}: offset 0: looks like BLF (by its first bytes), not what its name '.asc' says"]


def test_disguised_files_are_refused_by_the_readers_too(tmp_path):
    path = hostile._write(tmp_path / "x.asc", (RAW / "can" / "D01.blf").read_bytes())
    with pytest.raises(InputError, match="looks like BLF"):
        ingest(path)
    path = hostile._write(tmp_path / "x.blf", gzip.compress(b"abc"))
    with pytest.raises(InputError, match="looks like gzip"):
        ingest(path)
    path = hostile._write(tmp_path / "x.log", b"(1.0) can0 123#00\x00\x00\n")
    with pytest.raises(InputError, match="looks like a binary file"):
        ingest(path)


def test_limit_defaults_agree_and_stay_out_of_the_digests():
    can = CanSection(
        database="x", channels={**CHANNELS, "brake_pct": {"signal": "A.B"}, "steering_deg": {"signal": "A.C"}}
    )
    assert Limits.of(can) == Limits()
    assert "max_line_bytes" not in can.model_dump() and "max_samples" not in ResampleSection().model_dump()
    assert ResampleSection(max_samples=5).model_dump()["max_samples"] == 5


def test_validate_lists_a_few_malformed_lines_then_one_summary(tmp_path):
    from mad_data.study_plan.validate import MAX_PROBLEMS_PER_FILE, _check_log

    raw = hostile.study(tmp_path, hostile._write(tmp_path / "garbage.asc", b"garbage that is no frame\n" * 1500))
    problems = _check_log(str(raw), "D01", "can/garbage.asc")
    assert len(problems) == MAX_PROBLEMS_PER_FILE + 1 == 4
    assert [p.line for p in problems[:3]] == [1, 2, 3]
    assert "1500 malformed lines in all, 1497 more not listed" in str(problems[-1])
