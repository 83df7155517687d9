"""One reader battery (``tests/reader_battery.py``) per CAN log format the toolkit reads, each
subclass saying what its format holds, as python-can's format tests do; and the check that no
registered format is left without one."""

from __future__ import annotations

import base64
import csv
import gzip
import inspect
import time
from pathlib import Path

import pytest
from reader_battery import ReaderBattery

from mad_data.can.readers import READERS, Reader, asc, blf, candump, csvlog, generic, iter_chunks
from mad_data.can.readers.base import ReadChunks
from mad_data.core.errors import InputError

can = pytest.importorskip("can")

TEXT_SIZES = (1 << 20, 4096, 700, 97)  # bytes per block: down to a block shorter than a line


class TestBlf(ReaderBattery):
    suffix = ".blf"
    channel_base = 1  # BLF numbers channels from 1, python-can from 0
    gzip = False
    binary = True
    chunk_knobs = ((blf, "BUFFER_BYTES", (4 << 20, 2048, 256)),)

    def write(self, path, messages):
        # small containers: objects cut between them, several containers per parse batch
        with can.BLFWriter(str(path), max_container_size=1500) as writer:
            for message in messages:
                writer.on_message_received(message)
        return path


class TestAsc(ReaderBattery):
    suffix = ".asc"
    channel_base = 1  # ASC numbers channels from 1, python-can from 0
    chunk_knobs = ((asc, "BLOCK_BYTES", TEXT_SIZES),)


class TestCandump(ReaderBattery):
    suffix = ".log"
    chunk_knobs = ((candump, "BLOCK_BYTES", TEXT_SIZES),)


class TestPythonCanCsv(ReaderBattery):
    suffix = ".csv"
    channels = False  # python-can's CSV layout has no channel column
    chunk_knobs = ((generic, "CHUNK_FRAMES", (1 << 18, 64, 1)),)


class TestTrc(ReaderBattery):
    suffix = ".trc"
    fd = remote = error = False  # python-can's TRC writer keeps classic data frames only
    channel_base = 1  # PEAK buses count from 1: python-can writes channel 0 as bus 1
    python_can_channel_base = 0  # and reads bus 1 as channel "1"
    chunk_knobs = ((generic, "CHUNK_FRAMES", (1 << 18, 64, 1)),)


class TestSqlite(ReaderBattery):
    suffix = ".db"
    channels = False  # python-can's SQLite table has no channel column
    gzip = False
    binary = True
    chunk_knobs = ((generic, "CHUNK_FRAMES", (1 << 18, 64, 1)),)

    def write(self, path, messages):
        # python-can's SqliteWriter inserts from a thread and drops what it has not inserted
        # when stopped (python-can 4.6): wait until every message is in the table
        writer = can.SqliteWriter(str(path))
        for message in messages:
            writer.on_message_received(message)
        deadline = time.monotonic() + 30
        while writer.num_frames < len(messages) and time.monotonic() < deadline:
            time.sleep(0.02)
        writer.stop()
        assert writer.num_frames == len(messages)
        return path


class TestMf4(ReaderBattery):
    suffix = ".mf4"
    remote = error = False  # python-can's MF4 writer stores data frames only
    gzip = False
    binary = True


class TestPandaCsv(ReaderBattery):
    """The panda/strym layout (``Time,Bus,MessageID,Message,MessageLength``), which python-can
    neither writes nor reads: written here as openpilot's tools write it."""

    suffix = ".csv"
    remote = error = False
    extended_flag = False  # an id above 0x7FF is extended; no flag says so below it
    python_can_reads = False
    chunk_knobs = ((csvlog, "BLOCK_BYTES", (8 << 20, 4096, 1024)),)

    def write(self, path, messages):
        with open(path, "w", newline="") as handle:
            out = csv.writer(handle)
            out.writerow(csvlog.PANDA)
            for m in messages:
                out.writerow([repr(m.timestamp), m.channel, m.arbitration_id, bytes(m.data).hex(), len(m.data)])
        return path


BATTERIES = [TestBlf, TestAsc, TestCandump, TestPythonCanCsv, TestTrc, TestSqlite, TestMf4, TestPandaCsv]


def test_every_registered_format_has_a_battery():
    assert sorted(READERS) == sorted({battery.suffix for battery in BATTERIES})


def test_the_dispatcher_and_every_reader_take_limits_and_keep_by_keyword_only(tmp_path):
    """The arguments came in two orders (``(path, keep, limits)`` in the dispatcher,
    ``(path, limits, keep)`` in the readers): now neither can be passed by position."""
    path = tmp_path / "x.log"
    path.write_text("(1717405200.250000) can0 123#DEADBEEF\n")
    for read in [iter_chunks, *(entry.read for entry in READERS.values())]:
        with pytest.raises(TypeError):
            read(path, None)
    assert [len(chunk) for chunk in iter_chunks(path, keep=None)] == [1]


def test_reader_protocol_is_runtime_checkable():
    assert all(isinstance(entry, Reader) for entry in READERS.values())
    assert not isinstance(object(), Reader)
    assert list(inspect.signature(ReadChunks.__call__).parameters) == ["self", "path", "limits", "keep"]


def test_battery_module_is_not_collected_itself():
    assert not Path(__file__).with_name("reader_battery.py").name.startswith("test_")


# --- what the battery found, each pinned to its exact words -------------------------------------


def test_a_gzipped_binary_log_is_refused_saying_to_gunzip_it(tmp_path):
    path = tmp_path / "bus.blf.gz"
    path.write_bytes(gzip.compress(b"LOGG" + bytes(140)))
    with pytest.raises(InputError) as caught:
        list(iter_chunks(path))
    assert str(caught.value) == (
        f"{path}: offset 0: BLF logs are read uncompressed (only text logs may be .gz); gunzip it first"
    )


def test_a_panda_csv_cut_inside_its_last_line_names_that_line(tmp_path):
    path = tmp_path / "cut.csv"
    rows = [f"1717405200.{k:06d},0,{0x100 + k},00112233,4" for k in range(50)]
    path.write_text("Time,Bus,MessageID,Message,MessageLength\n" + "\n".join(rows) + "\n1717405200.9,1,2047,b9a6")
    with pytest.raises(InputError) as caught:
        list(iter_chunks(path))
    assert str(caught.value) == f"{path}:52: 4 fields, expected 5 (Time,Bus,MessageID,Message,MessageLength)"


def test_python_can_csv_frame_of_a_can_fd_length_is_a_frame(tmp_path):
    """python-can's CSV layout has no FD flag: a 12-byte payload is a CAN FD frame, 10 bytes none."""
    path = tmp_path / "fd.csv"
    twelve = base64.b64encode(bytes(range(12))).decode()
    ten = base64.b64encode(bytes(10)).decode()
    path.write_text(
        "timestamp,arbitration_id,extended,remote,error,dlc,data\n"
        f"1717405200.25,0x123,0,0,0,9,{twelve}\n1717405200.26,0x124,0,0,0,10,{ten}\n"
    )
    (chunk,) = list(iter_chunks(path))
    assert chunk.length.tolist() == [12] and chunk.data[0, :12].tobytes() == bytes(range(12))
    assert [str(e) for e in chunk.bad] == [f"{path}:3: bad frame: 10 data bytes; a classic CAN frame holds at most 8"]


def test_a_trc_log_without_frames_has_no_bad_line(tmp_path):
    path = tmp_path / "header.trc"
    path.write_text(";$FILEVERSION=2.1\n;$STARTTIME=45446.375\n;$COLUMNS=N,O,T,B,I,d,R,L,D\n;---+-- ------+\n")
    empty = tmp_path / "empty.trc"
    empty.write_bytes(b"")
    for log in (path, empty):
        chunks = list(iter_chunks(log))
        assert sum(len(c) for c in chunks) == 0 and [str(e) for c in chunks for e in c.bad] == []
