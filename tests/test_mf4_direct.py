"""Issue 25, point 1: MF4 bus-logging records read straight from the data blocks give the frames
the asammdf path gives (the oracle), on the real CANedge J1939 recording and on files asammdf
writes (DZ-free, deflate, transposed deflate); a layout not read directly goes to asammdf; a
corrupt block is one InputError naming its offset."""

from __future__ import annotations

import struct
import sys

import numpy as np
import pytest

from conftest import REPO

sys.path.insert(0, str(REPO / "benchmarks"))
import hostile_can as hostile

from mad_data.can.frames import concat
from mad_data.can.readers import mf4
from mad_data.can.readers.base import DEFAULT_LIMITS
from mad_data.core.errors import InputError

J1939 = REPO.parent / "shared" / "data" / "can" / "css_j1939_mf4" / "00000001.MF4"


def ordered(chunk):
    order = np.lexsort((chunk.can_id, chunk.t))
    return chunk.take(order)


def assert_same(direct, oracle):
    a, b = ordered(direct), ordered(oracle)
    assert len(a) == len(b) > 0
    for name in ("t", "can_id", "extended", "channel", "length", "data"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def both(path):
    return concat(list(mf4.iter_chunks(path))), concat(list(mf4._through_asammdf(path, DEFAULT_LIMITS)))


@pytest.fixture(scope="module")
def messages():
    return hostile.sample_messages(3000)


def test_real_canedge_recording_reads_directly_as_asammdf_reads_it():
    if not J1939.exists():
        pytest.skip(f"{J1939} is absent (see shared/data/README.md)")
    assert mf4.why_asammdf(J1939) is None  # an unfinished, unsorted CANedge file is read directly
    direct, oracle = both(J1939)
    assert len(direct) == 150411
    assert_same(direct, oracle)


@pytest.mark.parametrize("compression", [0, 1, 2])
def test_written_files_read_directly_as_asammdf_reads_them(tmp_path, messages, compression):
    path = hostile.mf4_can_log(tmp_path / f"c{compression}.mf4", messages, compression=compression)
    assert mf4.why_asammdf(path) is None
    assert (b"##DZ" in path.read_bytes()) == (compression > 0)
    direct, oracle = both(path)
    assert_same(direct, oracle)


def test_a_layout_not_read_directly_goes_to_asammdf(tmp_path, messages, monkeypatch):
    path = hostile.mf4_can_log(tmp_path / "s.mf4", messages)
    expected = concat(list(mf4.iter_chunks(path)))

    def refuse(data, size):
        raise mf4.Unsupported("conversion type 9")

    monkeypatch.setattr(mf4, "bus_layout", refuse)
    monkeypatch.setattr(mf4, "_direct", None)  # must not be reached
    assert mf4.why_asammdf(path) == "conversion type 9"
    assert_same(concat(list(mf4.iter_chunks(path))), expected)


def test_a_corrupt_data_list_link_names_the_file_and_offset(tmp_path, messages):
    path = hostile.mf4_can_log(tmp_path / "s.mf4", messages, compression=0)
    data = bytearray(path.read_bytes())
    dg = data.index(b"##DG")
    struct.pack_into("<Q", data, dg + 24 + 16, 72)  # the data link points inside the header block
    path.write_bytes(bytes(data))
    with pytest.raises(InputError) as caught:
        list(mf4.iter_chunks(path))
    assert caught.value.path == str(path) and caught.value.field == "offset 72"
    assert str(caught.value) == (
        f"{path}: offset 72: cannot open as MDF: expected a ##DT or ##DZ or ##DL or ##HL or ##DV or ##DI block, "
        "found 'h\\x00\\x00\\x00'"
    )


def test_the_reader_name_says_when_asammdf_reads_the_file(tmp_path, messages, monkeypatch):
    from mad_data.can.readers import reader_name

    path = hostile.mf4_can_log(tmp_path / "s.mf4", messages)
    assert reader_name(path) == "mad-data mf4"
    monkeypatch.setattr(mf4, "bus_layout", lambda data, size: (_ for _ in ()).throw(mf4.Unsupported("DV blocks")))
    assert reader_name(path) == "asammdf (DV blocks)"


@pytest.mark.parametrize(("layout", "compression"), [("sorted", 0), ("sorted", 2), ("unsorted", 0), ("unsorted", 1)])
def test_two_can_groups_sorted_and_unsorted_read_directly_as_asammdf_reads_them(tmp_path, layout, compression):
    import mf4_speed

    size = 1 << 18  # data blocks of 256 KB: several, in DL lists (records cut across them)
    if layout == "sorted":
        path = mf4_speed.write_sorted(tmp_path / "two.mf4", 7, 60_000, compression, mf4_speed.MIXES[2], fragment=size)
    else:
        path = mf4_speed.write_unsorted(tmp_path / "two.mf4", 7, 60_000, compression, mf4_speed.MIXES[2], leaf=size)
    data = path.read_bytes()
    assert data.count(b"##DL") >= 1 and data.count(b"##DZ" if compression else b"##DT") >= 4
    assert mf4.why_asammdf(path) is None
    direct, oracle = both(path)
    assert len(direct) == 60_000
    assert set(np.unique(direct.channel).tolist()) == {1, 2}
    assert_same(direct, oracle)
