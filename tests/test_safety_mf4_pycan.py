"""Issue 26, points 4 and 5: MF4 read through asammdf, and the formats read through python-can
(TRC, python-can's CSV, SQLite), against hostile inputs generated here (by the generators of
benchmarks/hostile_can.py): one ``error:`` line and exit 2, or bad frames counted with their
line, in bounded memory — never a traceback, python-can's warnings or an unbounded allocation."""

from __future__ import annotations

import hashlib
import json
import re
import resource
import subprocess
import sys

import can
import numpy as np
import pytest

from conftest import RAW, REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import hostile_can as hostile

from mad_data.can.database import load_database
from mad_data.can.frames import concat
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.can.readers import iter_chunks
from mad_data.can.readers.base import Limits
from mad_data.core.config import CanSection, ResampleSection
from mad_data.core.errors import InputError

DBC = RAW / "can" / "vehicle.dbc"
CAP = 2 << 30


def capped():
    resource.setrlimit(resource.RLIMIT_AS, (CAP, CAP))


def cli(*args, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "mad_data", *map(str, args)],
        capture_output=True,
        text=True,
        preexec_fn=capped,
        timeout=timeout,
        cwd=REPO,
    )


def one_error_line(run, *needles) -> str:
    assert run.returncode == 2, (run.returncode, run.stderr[-2000:])
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), run.stderr[-2000:]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def ingest_cli(log, tmp_path, *extra):
    return cli(
        "ingest", log, "--dbc", DBC, "--channel", "speed_mps=VEHICLE_SPEED.SPEED", "--out", tmp_path / "t.csv", *extra
    )


def both_refuse(log, tmp_path, *needles):
    """``ingest`` and ``inspect`` each print one error line (exit 2) and leave the log as it was."""
    before = hashlib.sha256(log.read_bytes()).hexdigest()
    lines = [one_error_line(ingest_cli(log, tmp_path), *needles), one_error_line(cli("inspect", log), *needles)]
    assert hashlib.sha256(log.read_bytes()).hexdigest() == before
    return lines


def ingest(path, **options):
    db, _ = load_database(DBC)
    can_section = CanSection(
        database="can/vehicle.dbc", channels={"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}}, **options
    )
    return ingest_log("D", path, path.name, db, map_channels(db, can_section, DBC), can_section, ResampleSection())


def frames(path, **limits):
    return concat(list(iter_chunks(path, limits=Limits(**limits) if limits else Limits())))


@pytest.fixture(scope="module")
def messages():
    return hostile.sample_messages(3000)


# --- 4. MF4 ------------------------------------------------------------------------------------


def test_mf4_written_by_asammdf_reads_as_python_can_reads_the_sample(tmp_path, messages):
    got = frames(hostile.mf4_can_log(tmp_path / "s.mf4", messages))
    assert len(got) == 3000 and not got.bad
    assert got.can_id.tolist() == [m.arbitration_id for m in messages]
    assert np.allclose(got.t, [m.timestamp for m in messages], atol=1e-6)
    assert [bytes(got.data[i, : got.length[i]]) for i in range(3000)] == [bytes(m.data) for m in messages]


def test_mf4_with_an_inverted_dz_byte_is_one_line(tmp_path):
    path = hostile.mf4_dz_flipped(tmp_path / "flip.mf4")
    with pytest.raises(InputError, match="compressed .DZ. block: corrupt transposed deflate stream") as caught:
        frames(path)
    assert caught.value.path == str(path) and caught.value.field == "offset 248"
    both_refuse(path, tmp_path, "flip.mf4", "offset 248", "corrupt transposed deflate stream")


def test_mf4_dz_bomb_is_refused_before_it_inflates(tmp_path):
    path = hostile.mf4_dz_bomb(tmp_path / "bomb.mf4", 100 << 20)  # states what it holds: 100 MiB
    with pytest.raises(InputError, match=r"state 104857600 inflated bytes up to this one, more than 67108864"):
        frames(path)
    both_refuse(path, tmp_path, "bomb.mf4", "decompression bomb")


def test_mf4_dz_stating_less_than_it_holds_is_refused(tmp_path):
    path = hostile.mf4_dz_bomb(tmp_path / "bomb.mf4", 100 << 20, claimed=115_000)
    with pytest.raises(InputError, match="inflates to more than the 115000 bytes it states"):
        frames(path)
    both_refuse(path, tmp_path, "bomb.mf4", "inflates to more than the 115000 bytes it states")


def test_mf4_dz_stating_a_terabyte_is_refused(tmp_path):
    path = hostile.mf4_dz_bomb(tmp_path / "bomb.mf4", 1 << 20, claimed=1 << 40)
    with pytest.raises(InputError, match="state 1099511627776 inflated bytes") as caught:
        frames(path)
    assert "can.max_inflated_bytes = 1000000" in str(
        pytest.raises(InputError, frames, path, max_inflated_bytes=10**6).value
    )
    assert caught.value.field.startswith("offset ")


def test_mf4_dz_within_a_raised_limit_reads(tmp_path):
    path = hostile.mf4_dz_bomb(tmp_path / "big.mf4", 80 << 20, claimed=80 << 20)
    with pytest.raises(InputError, match="decompression bomb"):
        frames(path)
    # within the limit the block is inflated and handed to asammdf: asammdf 8.8 finds it is not
    # records of its channel group (one InputError naming the group), 8.0 reads the zeros as
    # records; either way no other exception escapes
    try:
        frames(path, max_inflated_bytes=1 << 30, max_inflate_ratio=1e6)
    except InputError as exc:
        assert "channel group 0" in str(exc) or "cannot open as MDF" in str(exc)


@pytest.mark.parametrize("seed", range(12))
def test_mf4_random_bit_flips_are_refused_or_read_right(tmp_path, seed):
    """Flips anywhere (mostly in the DZ stream: refused) and only in the blocks describing the
    data: each is an InputError, or the frames read are the frames written."""
    clean = frames(hostile.mf4_can_log(tmp_path / "s.mf4"))
    for metadata_only in (False, True):
        path = hostile.mf4_bit_flips(tmp_path / f"f{seed}.mf4", seed, metadata_only=metadata_only)
        try:
            got = frames(path)
        except InputError as exc:
            assert exc.path == str(path)
            continue
        assert len(got) + len(got.bad) == len(clean)
        assert np.array_equal(got.can_id, clean.can_id[got.where])
        assert np.array_equal(got.t, clean.t[got.where]) and np.array_equal(got.data, clean.data[got.where])


def test_mf4_bit_flips_from_the_command_line(tmp_path):
    path = hostile.mf4_bit_flips(tmp_path / "flips.mf4", 1)
    both_refuse(path, tmp_path, "flips.mf4")
    path = hostile.mf4_bit_flips(tmp_path / "meta.mf4", 0, metadata_only=True)
    both_refuse(path, tmp_path, "meta.mf4", "cannot open as MDF")


def test_asammdf_log_records_are_not_printed(tmp_path):
    path = hostile.mf4_bit_flips(tmp_path / "meta.mf4", 0, metadata_only=True)
    line = one_error_line(cli("inspect", path))  # asammdf's log records are not printed beside it
    # then the block's offset and what is wrong with it (the direct reader's words, or asammdf's once)
    assert re.match(rf"error: {re.escape(str(path))}: offset \d+: cannot open as MDF: ", line), line


def test_mf4_records_that_cannot_be_frames_are_counted(tmp_path, messages):
    path = hostile.mf4_can_log(tmp_path / "s.mf4", messages, compression=0)
    data = bytearray(path.read_bytes())
    # the records are uncompressed: 1 (bus) + 4 (id) + 1 (IDE) + 1 (length) + 8 bytes each after
    # the time channel's 8; the DataLength of record 7 becomes 200
    start = data.index(b"##DT") + 24
    data[start + 7 * 23 + 8 + 6] = 200
    path.write_bytes(bytes(data))
    got = frames(path)
    assert len(got) == 2999 and len(got.bad) == 1
    assert (
        str(got.bad[0])
        == f"{path}: frame 7: bad frame: data length out of range (id 0x{messages[7].arbitration_id:X}, data length 200, bus 1)"
    )


# --- 5. TRC, python-can CSV, SQLite -------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".trc", ".csv", ".db"])
def test_clean_pycan_logs_read_as_python_can_reads_them(tmp_path, suffix, messages):
    path = hostile.pycan_log(tmp_path / f"s{suffix}", messages)
    reference = list(can.LogReader(str(path)))
    got = frames(path)
    assert len(got) == len(reference) > 0 and not got.bad
    assert got.can_id.tolist() == [m.arbitration_id for m in reference]
    assert got.t.tolist() == [m.timestamp for m in reference]
    assert [bytes(got.data[i, : got.length[i]]) for i in range(len(got))] == [bytes(m.data) for m in reference]
    if suffix == ".csv":
        assert got.where.tolist()[:2] == [2, 3] and got.where_kind == "line"


def test_trc_garbage_line_is_a_bad_frame_with_its_line(tmp_path):
    path = hostile.trc_edited(tmp_path / "junk.trc", at=100)
    got = frames(path)
    assert [str(e) for e in got.bad] == [
        f"{path}:100: bad frame: python-can: TRCReader: Failed to parse message 'garbage'"
    ]
    one_error_line(ingest_cli(path, tmp_path), "junk.trc:100: bad frame")  # on_bad_frame = error, the default
    _, report = ingest(path, on_bad_frame="skip")
    assert report.bad_frames == 1 and report.frames_read == len(got)


def test_trc_every_other_line_garbage_counts_them(tmp_path):
    path = hostile.trc_edited(tmp_path / "junk.trc", every=2)
    total = sum(1 for line in path.read_text().splitlines() if not line.startswith(";"))
    got = frames(path)
    assert len(got.bad) == total // 2 and len(got) == total - total // 2
    assert got.bad[0].line == 20 and got.where[:2].tolist() == [19, 21]


def test_trc_line_python_can_raises_on_costs_only_itself(tmp_path):
    line = "      7       100.000 DT  1     zzzz Rx -  8    01 01 01 01 01 01 01 01\n"
    path = hostile.trc_edited(tmp_path / "bad.trc", at=50, line=line)
    clean = frames(hostile.pycan_log(tmp_path / "s.trc"))
    got = frames(path)
    assert len(got) == len(clean) - 1 and [e.line for e in got.bad] == [50]
    assert "invalid literal for int() with base 16: 'zzzz'" in str(got.bad[0])


def test_trc_frame_of_4096_bytes_is_a_bad_frame(tmp_path):
    path = hostile.trc_long_frame(tmp_path / "long.trc", at=100)
    got = frames(path, max_line_bytes=1 << 20)
    assert [str(e) for e in got.bad] == [f"{path}:100: bad frame: 4096 data bytes; a classic CAN frame holds at most 8"]
    assert got.data.shape[1] == 8


def test_trc_300_mib_line_is_refused_without_reading_it(tmp_path):
    path = hostile.text_long_line(tmp_path / "line.trc", hostile.pycan_log(tmp_path / "s.trc"), 1 << 20, at=100)
    with pytest.raises(InputError, match="line longer than can.max_line_bytes = 65536") as caught:
        frames(path)
    assert caught.value.line == 100
    both_refuse(path, tmp_path, "line.trc:100:", "can.max_line_bytes")


def test_trc_from_the_command_line_prints_no_python_can_warning(tmp_path):
    path = hostile.trc_edited(tmp_path / "junk.trc", at=100)
    run = cli("inspect", path)
    assert run.returncode == 0, run.stderr
    assert "TRCReader" not in run.stderr and "Failed to parse" not in run.stderr


def test_pycan_csv_1_mib_payload_is_a_bad_frame_not_a_huge_chunk(tmp_path):
    path = hostile.pycan_csv_big_payload(tmp_path / "big.csv", 2000)
    with pytest.raises(InputError, match=r"big.csv:102: line longer than can.max_line_bytes"):
        frames(path)
    got = frames(path, max_line_bytes=4 << 20)
    assert [str(e) for e in got.bad] == [
        f"{path}:102: bad frame: 1048576 data bytes; a classic CAN frame holds at most 8"
    ]
    assert len(got) == 1999 and got.data.shape == (1999, 8)


def test_pycan_csv_bad_line_is_counted_with_its_line(tmp_path, messages):
    path = hostile.pycan_log(tmp_path / "s.csv", messages)
    lines = path.read_text().splitlines(keepends=True)
    lines[9] = "nonsense\n"
    lines[19] = "1717405200.05,0x800,0,0,0,8,AAAAAAAAAAA=\n"  # 0x800 is not an 11-bit id
    path.write_text("".join(lines))
    got = frames(path)
    assert [e.line for e in got.bad] == [10, 20] and len(got) == len(messages) - 2
    assert "id 0x800 does not fit a 11-bit id" in str(got.bad[1])


def test_sqlite_1_mib_payload_is_a_bad_frame(tmp_path):
    path = hostile.sqlite_big_payload(tmp_path / "big.db", 2000)
    got = frames(path)
    assert [str(e) for e in got.bad] == [
        f"{path}: frame 100: bad frame: 1048576 data bytes; a classic CAN frame holds at most 8"
    ]
    assert got.data.shape == (1999, 8)


def test_sqlite_1_mib_payload_among_270000_frames_from_the_command_line(tmp_path):
    path = hostile.sqlite_big_payload(tmp_path / "big.db", 270_000)
    run = cli("inspect", path, "--json")
    assert run.returncode == 0, run.stderr[-2000:]
    found = json.loads(run.stdout)
    assert found["bad_frames"] == 1 and found["frames"] == 269_999, found
    one_error_line(ingest_cli(path, tmp_path), "big.db: frame 100: bad frame: 1048576 data bytes")
