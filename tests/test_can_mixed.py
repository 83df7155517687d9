"""Mixed-layout logs (issue 25): several channels, extended ids, CAN FD of every length, remote
and error frames, short payloads, CANoe's trailers, read by the fast readers exactly as python-can
reads them, and their defined messages decoded as cantools decodes them.

The logs are written by ``benchmarks/can_logs.py`` from seeds and mixes the readers were not
tuned on (the held-out mixes and seeds of its own), in small blocks so that every layout change
crosses block boundaries."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mad_data.can.database import load_database
from mad_data.can.decode import decode, plan_signal
from mad_data.can.frames import concat
from mad_data.can.readers import asc, candump, iter_chunks
from mad_data.can.reference import read_frames

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
import can_logs  # noqa: E402

DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"
DEFINED = {ident for ident, _ in can_logs.DEFINED}
#: layouts of every format on mixes and seeds no reader was tuned on
CASES = [
    ("canoe.asc", can_logs.write_asc_canoe, 101, "h1"),
    ("pycan.asc", can_logs.write_pycan, 102, "h2"),
    ("canoe-fd.asc", can_logs.write_asc_canoe, 103, "h2"),
    ("native.log", can_logs.write_candump_native, 104, "h1"),
    ("pycan.log", can_logs.write_pycan, 105, "h2"),
    ("pycan.blf", can_logs.write_pycan, 106, "h1"),
    ("pycan-fd.blf", can_logs.write_pycan, 107, "h2"),
]


def keep(ids, extended):
    return np.isin(ids, list(DEFINED)) & ~extended


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mixed")
    out = {}
    for name, writer, seed, mix in CASES:
        frames = can_logs.bus(5000, seed=seed, mixed=can_logs.MIXES[mix][1])
        out[name] = (writer(folder / name, frames), frames)
    return out


@pytest.fixture()
def small_blocks(monkeypatch):
    monkeypatch.setattr(asc, "BLOCK_BYTES", 16 << 10)
    monkeypatch.setattr(candump, "BLOCK_BYTES", 16 << 10)


def widened(data: np.ndarray, width: int) -> np.ndarray:
    return np.pad(data, ((0, 0), (0, width - data.shape[1])))


@pytest.mark.parametrize("name", [case[0] for case in CASES])
def test_mixed_frames_are_python_cans(logs, small_blocks, name):
    path, frames = logs[name]
    ours = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    kinds = frames["kind"]
    assert (kinds == 1).any() and (kinds == 2).any() and (kinds == 3).any()  # remote, error and FD frames
    assert len(np.unique(frames["channel"])) >= 2 and frames["ext"].any()
    assert ours.bad == [] and len(ours) == len(reference) > 3000
    for field in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(ours, field), getattr(reference, field)), field
    offset = np.unique(ours.channel.astype(np.int64) - reference.channel)
    assert offset.size == 1  # the same buses (python-can counts ASC channels from 0, the toolkit from 1)
    assert len(np.unique(ours.channel)) == len(np.unique(frames["channel"]))
    width = max(ours.data.shape[1], reference.data.shape[1])
    assert width == 64 and np.array_equal(widened(ours.data, width), widened(reference.data, width))


@pytest.mark.parametrize("name", [case[0] for case in CASES])
def test_mixed_frames_with_keep_stay_eight_bytes_wide_and_decode_as_cantools_does(logs, small_blocks, name):
    """With ``keep`` (what ingest passes) the CAN FD frames nobody decodes keep their length but
    no payload, so the chunks stay 8 bytes wide; the defined messages' values are cantools'."""
    path, _ = logs[name]
    chunks = list(iter_chunks(path, keep=keep))
    assert all(chunk.data.shape[1] == 8 for chunk in chunks)
    ours = concat(chunks)
    reference = read_frames(path)
    assert np.array_equal(ours.can_id, reference.can_id) and np.array_equal(ours.length, reference.length)
    database, _ = load_database(DBC)
    checked = 0
    for ident in sorted(DEFINED):
        rows = np.flatnonzero((ours.can_id == ident) & ~ours.extended)
        assert rows.size and np.array_equal(ours.data[rows], reference.data[rows, :8])
        message = database.get_message_by_frame_id(ident)
        for signal in message.signals:
            values, carried = decode(ours.data[rows], plan_signal(message, signal.name))
            for row in np.flatnonzero(carried)[:200].tolist():
                expected = database.decode_message(ident, bytes(reference.data[rows[row], :8]), decode_choices=False)
                assert values[row] == pytest.approx(expected[signal.name]), (ident, signal.name, row)
                checked += 1
    assert checked > 1000


def test_held_out_mixes_differ_from_the_tuning_mix():
    """The benchmark's held-out logs are other seeds and mixes than the one tuned on."""
    tune_seed, tune = can_logs.MIXES["tune"]
    for key in ("h1", "h2"):
        seed, mix = can_logs.MIXES[key]
        assert seed != tune_seed and mix != tune
    assert can_logs.MIXES["h1"][1].channels != tune.channels != can_logs.MIXES["h2"][1].channels
    held = {name for table in can_logs.LAYOUTS.values() for name, entry in table.items() if entry[2] in ("h1", "h2")}
    assert {"canoe-h1", "pycan-h2", "native-h1", "pycan-h1"} <= held


def test_asc_fd_lines_in_padded_columns_are_read_by_column_and_odd_ones_left(tmp_path):
    """python-can's and CANoe's CAN FD lines fit learnt column layouts (an 8-digit extended id,
    one column wider, a second); a line with a symbolic name or a bad byte is left over for the
    tokenizer and the line-by-line parser, which say what is wrong."""
    from mad_data.can.readers.asc_fd import fd_layout_lines
    from mad_data.can.readers.text import block_lines

    pad = " " * 32
    lines = [
        f"   0.100000 CANFD   1 Rx      2C1  {pad} 1 0 9 12 05 00 07 00 01 00 00 00 AA BB CC DD",
        f"   0.200000 CANFD   2 Tx 18FEF100x  {pad} 1 0 f 64 " + " ".join(["7F"] * 64),
        f"   0.300000 CANFD   3 Rx      1A0  {pad} 0 1 4  4 01 02 03 04",
        f"   0.400000 CANFD   1 Rx      1A0  {pad} 0 1 0  0",  # no data: python-can's remote frame
        "   0.500000 CANFD   1 Rx      1A0  EngineData                       0 1 4  4 01 02 03 04",
        f"   0.600000 CANFD   1 Rx      1A0  {pad} 0 1 4  4 01 0G 03 04",
    ]
    block = ("\n".join(lines) + "\n").encode()
    buf, start, end = block_lines(block)
    layouts: list = []
    chunk, left = fd_layout_lines(buf, start, end, np.arange(len(lines)), np.arange(1, 7), 10.0, layouts)
    assert len(layouts) == 2 and left.tolist() == [4, 5]
    assert chunk.can_id.tolist() == [0x2C1, 0x18FEF100, 0x1A0] and chunk.extended.tolist() == [False, True, False]
    assert chunk.channel.tolist() == [1, 2, 3] and chunk.length.tolist() == [12, 64, 4]
    assert chunk.t.tolist() == pytest.approx([10.1, 10.2, 10.3]) and chunk.where.tolist() == [1, 2, 3]
    assert chunk.data[0, :12].tobytes() == bytes.fromhex("050007000100000" + "0AABBCCDD")
    assert chunk.data[1].tobytes() == b"\x7f" * 64 and chunk.data[2, :5].tobytes() == b"\x01\x02\x03\x04\x00"
    path = tmp_path / "fd.asc"
    trailer = "   102203  130   303000 b0000a80 46500250 460a0250 20011736 20010205"
    body = "\n".join(line + trailer for line in lines[:5])
    head = ["date Mon Jun 03 09:00:00.250 am 2024", "base hex  timestamps absolute", "internal events logged"]
    head += ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024", "   0.000000 Start of measurement"]
    path.write_text("\n".join(head) + "\n" + body + "\nEnd TriggerBlock\n")
    ours, reference = concat(list(iter_chunks(path))), read_frames(path)
    assert ours.can_id.tolist() == reference.can_id.tolist() == [0x2C1, 0x18FEF100, 0x1A0, 0x1A0]
    assert np.array_equal(ours.data, reference.data)


def test_eight_byte_payload_rows_move_as_one_word_and_stay_the_same_bytes():
    """The uint64 shortcuts of ``payload_rows``, ``merge`` and the BLF chunk give the bytes a
    row-by-row copy gives."""
    from mad_data.can.frames import FrameChunk, merge
    from mad_data.can.readers.text import payload_rows

    rng = np.random.default_rng(5)
    data = rng.integers(0, 256, (1000, 8), dtype=np.uint8)
    rows = np.flatnonzero(rng.random(1000) < 0.7)
    assert np.array_equal(payload_rows(data, rows), data[rows])
    mask = rng.random(1000) < 0.5
    assert np.array_equal(payload_rows(data, mask), data[mask])

    for width in (12, 64):  # CAN FD rows: taken with np.take, a row at a time
        wide = rng.integers(0, 256, (1000, width), dtype=np.uint8)
        assert np.array_equal(payload_rows(wide, rows), wide[rows])
        assert np.array_equal(payload_rows(wide[:, :width], rows[::-1]), wide[rows[::-1]])
    assert payload_rows(data, rows[:0]).shape == (0, 8)
    assert payload_rows(data[::2], rows // 2).tolist() == data[::2][rows // 2].tolist()  # not contiguous

    def chunk(where):
        n = where.size
        return FrameChunk(
            where * 0.1,
            where.astype(np.uint32),
            where % 2 == 0,
            np.zeros(n, np.int32),
            np.full(n, 8, np.int32),
            data[where],
            where,
        )

    a, b = chunk(np.arange(0, 1000, 3)), chunk(np.arange(1, 1000, 3))
    both = merge(a, b)
    order = np.sort(np.concatenate((a.where, b.where)))
    assert both.where.tolist() == order.tolist() and np.array_equal(both.data, data[order])


def test_classic_eight_byte_lines_with_a_bad_byte_or_separator_are_refused_row_by_row():
    """The classic column pass checks a block of 8-byte payloads in two flat passes and falls
    back to row by row only when one of them is malformed: the bad lines, and only they, fail."""
    from mad_data.can.readers.text import block_lines

    good = "   0.%06d 1  2C1             Rx   d 8 05 00 07 00 01 00 00 AA  Length = 222000"
    lines = [good % k for k in range(6)]
    lines[2] = lines[2].replace("07 00", "07 0G")  # not a hex byte
    lines[4] = lines[4].replace("00 01 00", "00 0100 ")  # a missing separator
    block = ("\n".join(lines) + "\n").encode()
    buf, start, end = block_lines(block)
    layout = asc._layout_of(block[: block.index(b"\n")])
    ok, (seconds, channel, ident, extended, dlc, data, frame) = asc._by_layout(buf, start, end, layout)
    assert ok.tolist() == [True, True, False, True, False, True]
    assert ident[ok].tolist() == [0x2C1] * 4 and dlc[ok].tolist() == [8] * 4
    assert data[0].tobytes() == bytes.fromhex("05000700010000AA") and seconds[3] == pytest.approx(0.000003)
    clean = ("\n".join(lines[:2]) + "\n").encode()
    ok, _ = asc._by_layout(*block_lines(clean), layout)
    assert ok.tolist() == [True, True]
