"""The column fast paths of the ASC and candump readers (and the BLF reader) against the python-can
+ cantools reference path, on logs in the layouts real loggers write: python-can's own writers,
CANoe's, minimal padding, ``candump -l``, relative times, several channels, extended ids, mixed
and CAN FD payloads, remote and error frames, comment and event lines among the frames.

The logs come from ``benchmarks/can_logs.py``, which does not use the toolkit's readers."""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from mad_data.can.database import load_database
from mad_data.can.frames import concat
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.can.readers import asc, blf, candump, iter_chunks, text
from mad_data.can.reference import read_frames
from mad_data.core.config import CanSection, ResampleSection
from mad_data.core.errors import InputError

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
import can_logs  # noqa: E402

DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"
CHANNELS = {
    "speed_mps": {"signal": "VEHICLE_SPEED.SPEED"},
    "throttle_pct": {"signal": "PEDALS.THROTTLE"},
    "brake_pct": {"signal": "PEDALS.BRAKE"},
    "steering_deg": {"signal": "STEERING.STEER_ANGLE"},
}
REPORT_FIELDS = ("frames_read", "frames_decoded", "unknown_ids", "gaps", "samples", "start_unix_s", "duration_s")


def ingest(path: Path, reader: str):
    database, _ = load_database(DBC)
    can = CanSection(database="x", reader=reader, channels=CHANNELS)
    return ingest_log("T", path, path.name, database, map_channels(database, can, DBC), can, ResampleSection())


def assert_same_as_reference(path: Path) -> None:
    table, report = ingest(path, "fast")
    expected, reference = ingest(path, "python-can")
    assert len(table) > 10 and table["speed_mps"].notna().sum() > 10
    assert table.equals(expected)
    for name in REPORT_FIELDS:
        assert getattr(report, name) == getattr(reference, name), name


@pytest.fixture(scope="module")
def small_logs(tmp_path_factory):
    return can_logs.write_all(tmp_path_factory.mktemp("layouts"), 6000)


@pytest.fixture()
def small_blocks(monkeypatch):
    """Blocks of 8 KiB, so that a few thousand frames cross many blocks and layout changes."""
    monkeypatch.setattr(asc, "BLOCK_BYTES", 8 << 10)
    monkeypatch.setattr(candump, "BLOCK_BYTES", 8 << 10)


@pytest.mark.parametrize("key", [(fmt, name) for fmt, layouts in can_logs.LAYOUTS.items() for name in layouts])
def test_every_layout_gives_the_reference_telemetry(small_logs, small_blocks, key):
    assert_same_as_reference(small_logs[key])


@pytest.mark.parametrize(
    "key", [("asc", "pycan-mixed"), ("asc", "narrow"), ("candump", "native"), ("candump", "relative-gz")]
)
def test_the_tokenizer_fallback_gives_the_reference_telemetry(small_logs, small_blocks, monkeypatch, key):
    """Lines no layout fits, taken by the block tokenizer rather than one by one."""
    monkeypatch.setattr(asc, "ONE_BY_ONE", 0)
    monkeypatch.setattr(candump, "ONE_BY_ONE", 0)
    monkeypatch.setattr(asc, "_lines_one_by_one", None)  # never reached
    assert_same_as_reference(small_logs[key])


def test_mixed_logs_drop_remote_error_and_keep_fd_frames_as_python_can_does(small_logs):
    path = small_logs["candump", "native"]
    text = path.read_text()
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    assert "20000080#" in text and "#R" in text and "##1" in text
    assert len(frames) == len(reference) == text.count("\n") - text.count("20000080#") - text.count("#R")
    assert np.array_equal(frames.can_id, reference.can_id)
    assert np.array_equal(frames.length, reference.length)
    assert frames.data.shape[1] == 64 and np.array_equal(frames.data, reference.data)
    assert np.array_equal(frames.extended, reference.extended)
    assert np.array_equal(frames.t, reference.t)


def write(tmp_path: Path, name: str, lines: list[str], newline: str = "\n") -> Path:
    path = tmp_path / name
    path.write_bytes((newline.join(lines) + newline).encode())
    return path


ASC_HEAD = ["date Mon Jun 03 09:00:00.250 am 2024", "base hex  timestamps absolute", "internal events logged"]


def asc_frames(count: int, start: float, step: float, id_width: int, time_width: int) -> list[str]:
    """Speed and pedal frames, the id padded to ``id_width``, times right-aligned in ``time_width``."""
    lines = []
    for k in range(count):
        t = start + k * step
        speed = f"{(k * 37) % 256:02X} {(k * 11) % 256:02X}"
        lines.append(f"{t:{time_width}.6f} 1  {'B4':<{id_width}} Rx   d 8 {speed} 00 00 00 00 00 00")
        lines.append(f"{t + step / 2:{time_width}.6f} 2  {'2C1':<{id_width}} Tx   d 8 {speed} 10 00 01 00 00 00")
    return lines


def test_asc_time_growing_in_width_and_id_padding_changing(tmp_path, small_blocks):
    lines = ASC_HEAD + ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024", " 0.000000 Start of measurement"]
    lines += asc_frames(300, 0.01, 0.03, 15, 9)  # 0.01 .. 9: one integer digit, python-can's padding
    lines += asc_frames(300, 9.5, 0.3, 15, 9)  # 9.5 .. 99: the time widens into the leading space
    lines += asc_frames(300, 100.0, 0.1, 8, 11)  # CANoe's right-aligned times, narrower id column
    lines += ["// a comment", "  130.000000 1  Statistic: D 12 R 0 XD 0 XR 0 E 0 O 0 B 0.10%"]
    lines += ["  130.100000 2  ErrorFrame", "  130.200000 1  123x            Rx   r 8"]
    lines += asc_frames(100, 130.3, 0.1, 15, 11) + ["End TriggerBlock"]
    path = write(tmp_path, "widths.asc", lines, "\r\n")
    assert_same_as_reference(path)
    table, report = ingest(path, "fast")
    assert report.frames_read == 2000 and report.frames_decoded["VEHICLE_SPEED"] == 1000


def test_asc_fd_lines_and_extended_ids_among_classic_frames(tmp_path):
    lines = ASC_HEAD + ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024"] + asc_frames(50, 0.0, 0.1, 15, 11)
    lines += [
        "   5.100000 CANFD   1 Rx        2C1                                   1 0 9 12 "
        "05 00 07 00 01 00 00 00 AA BB CC DD        0    0     3000        0        0        0        0        0",
        "   5.200000 1  18FEF100x       Rx   d 8 00 00 00 00 00 00 00 00",
        "   5.300000 1  B4x             Rx   d 8 FF FF 00 00 00 00 00 00",  # extended 0xB4: not the DBC's
    ]
    path = write(tmp_path, "fd.asc", lines + asc_frames(50, 5.4, 0.1, 15, 11))
    assert_same_as_reference(path)
    table, report = ingest(path, "fast")
    assert report.frames_decoded["PEDALS"] == 101 and report.frames_longer_than_database == {"PEDALS": 1}
    assert report.unknown_ids == {"0xB4": 1, "0x18FEF100": 1}


def test_candump_trailers_channels_and_id_widths(tmp_path, small_blocks):
    lines = []
    for k in range(400):
        t = 1717405200.0 + k * 0.01
        lines.append(f"({t:.6f}) can0 0B4#{(k * 7) % 256:02X}{k % 256:02X}000000000000 R")
        lines.append(f"({t + 0.001:.6f}) vcan12 18FEF100#0102 T")
        lines.append(f"({t + 0.002:.6f}) can1 2C1#{k % 256:02X}00{k % 3:02X}0001000000 R")
        lines.append(f"({t + 0.003:.6f}) can0 2C1#R8 R")
        lines.append(f"({t + 0.004:.6f}) can0 20000080#0000000000000000 R")
        lines.append(f"({t + 0.005:.6f}) can0 123# R")
    path = write(tmp_path, "trailers.log", lines, "\r\n")
    assert_same_as_reference(path)
    frames = concat(list(iter_chunks(path)))
    assert len(frames) == 1600 and set(frames.channel.tolist()) == {0, 1, 12}
    assert frames.length[frames.can_id == 0x123].tolist() == [0] * 400


def test_relative_candump_times_of_growing_width(tmp_path):
    lines = [f"({k * 0.05:.6f}) can0 0B4#{k % 256:02x}{(k * 3) % 256:02x}000000000000" for k in range(3000)]
    path = write(tmp_path, "relative.log", lines)
    assert_same_as_reference(path)
    table, report = ingest(path, "fast")
    assert report.start_unix_s == 0.0 and report.duration_s == pytest.approx(149.95)


@pytest.mark.parametrize(
    ("name", "bad", "line"),
    [
        ("hex.asc", "   0.500000 1  B4              Rx   d 8 01 02 0G 00 00 00 00 00", 6),
        ("gap.asc", "   0.500000 1  B 4             Rx   d 8 01 02 03 00 00 00 00 00", 6),
        ("short.asc", "   0.500000 1  B4              Rx   d 8 01 02 03", 6),
        ("hex.log", "(1717405200.500000) can0 0B4#01020G0000000000", 2),
        ("odd.log", "(1717405200.500000) can0 0B4#010203000000000", 2),
        ("width.log", "(1717405200.500000) can0 0B40#0102030000000000", 2),
        ("long.log", "(1717405200.500000) can0 0B4#010203000000000000", 2),
    ],
)
def test_a_line_that_only_looks_aligned_is_refused_by_name_not_decoded(tmp_path, name, bad, line):
    if name.endswith(".asc"):
        lines = ASC_HEAD + ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024"] + asc_frames(1, 0.0, 0.1, 15, 11)
        lines[line - 1 : line - 1] = [bad]
        lines += asc_frames(20, 1.0, 0.1, 15, 11)
    else:
        good = [f"(17174052{k:02d}.000000) can0 0B4#0102030000000000" for k in range(20)]
        lines = good[:1] + [bad] + good[1:]
    path = write(tmp_path, name, lines)
    with pytest.raises(InputError) as caught:
        ingest(path, "fast")
    assert caught.value.line == line


def blf_object(kind: int, stamp: int, body: bytes, version: int = 1, flags: int = 2) -> bytes:
    """One BLF object as Vector documents it: header v1 (32 bytes) or v2 (48), then ``body``."""
    if version == 1:
        header = struct.pack("<LHHQ", flags, 0, 0, stamp)
    else:
        header = struct.pack("<LBBHQ8x", flags, 0, 0, 0, stamp)
    size = 16 + len(header) + len(body)
    return struct.pack("<4sHHLL", b"LOBJ", 16 + len(header), version, size, kind) + header + body


def mixed_blf_stream(count: int, fd_lengths, pad_fd64: bool) -> tuple[bytes, int, float]:
    """Speed/pedal traffic in every frame object kind: CAN_MESSAGE (v1 and v2 headers, 10 µs
    and ns stamps), CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_FD_MESSAGE_64 of ``fd_lengths``, remote
    frames of each kind and CAN_ERROR_EXT objects between them. ``pad_fd64``: FD_64 objects
    padded to 4 bytes (python-can reads them unpadded, as their size says)."""
    rng = np.random.default_rng(5)
    out, t = [], 0.0
    for k in range(count):
        t = k * 0.004
        ns, ident = int(round(t * 1e9)), (0xB4, 0x2C1, 0x25, 0x18FEF100 | 0x80000000)[k % 4]
        payload = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
        choice = k % 9
        if choice == 0:
            obj = blf_object(1, int(round(t * 1e5)), struct.pack("<HBBL8s", 1, 0, 8, ident, payload[:8]), flags=1)
        elif choice == 1:
            obj = blf_object(1, ns, struct.pack("<HBBL8s", 2, 0, 8, ident, payload[:8]), version=2)
        elif choice == 2:
            obj = blf_object(86, ns, struct.pack("<HBBL8sLBBxx", 1, 0, 8, ident, payload[:8], 111, 0, 0))
        elif choice == 3:
            obj = blf_object(1, ns, struct.pack("<HBBL8s", 1, 0x80, 8, ident, bytes(8)))  # remote
        elif choice == 4:
            valid = fd_lengths[k % len(fd_lengths)]
            ident = ident if valid >= 8 else 0x98FEF100
            obj = blf_object(100, ns, struct.pack("<HBBLLBBB5x64s", 1, 0, 15, ident, 0, 0, 1, valid, payload))
        elif choice == 5:
            obj = blf_object(100, ns, struct.pack("<HBBLLBBB5x64s", 1, 0x80, 8, ident, 0, 0, 0, 0, bytes(64)))
        elif choice in (6, 7):
            valid = fd_lengths[(k // 9) % len(fd_lengths)]
            remote = 0x10 if choice == 7 and k % 2 else 0
            ident = ident if valid >= 8 else 0x98FEF100  # short payloads on an id the database lacks
            fixed = struct.pack("<BBBBLLLLLLLHBBL", 1, 15, valid, 0, ident, 0, 0x1000 | remote, 0, 0, 0, 0, 0, 0, 0, 0)
            obj = blf_object(101, ns, fixed + payload[:valid])
            if pad_fd64:
                obj += b"\0" * (-len(obj) % 4)
        else:
            obj = blf_object(73, ns, bytes(64))  # CAN_ERROR_EXT: not a frame
        out.append(obj + b"\0" * (len(obj) % 4 if obj[12] != 101 else 0))
    return b"".join(out), count, t


@pytest.mark.parametrize(
    ("fd_lengths", "pad_fd64"),
    [((12, 16, 20, 24, 32, 48, 64), True), ((0, 5, 8, 12, 33, 64), False)],
    ids=["aligned", "unaligned"],
)
def test_blf_of_every_frame_object_kind_gives_the_reference_frames(tmp_path, monkeypatch, fd_lengths, pad_fd64):
    """Objects of every kind and size in one stream, cut across containers and parse batches."""
    monkeypatch.setattr(blf, "BUFFER_BYTES", 16 << 10)
    stream, count, end = mixed_blf_stream(6000, fd_lengths, pad_fd64)
    path = can_logs.write_blf_stream(tmp_path / "kinds.blf", stream, count, can_logs.START + end, step=5000)
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    dropped = sum(k % 9 in (3, 5, 8) or (k % 9 == 7 and k % 2 == 1) for k in range(6000))  # remote, error
    assert len(frames) == len(reference) == 6000 - dropped
    for name in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(frames, name), getattr(reference, name)), name
    width = max(frames.data.shape[1], reference.data.shape[1])
    padded = [np.pad(f.data, ((0, 0), (0, width - f.data.shape[1]))) for f in (frames, reference)]
    assert np.array_equal(*padded)
    assert sorted(set(frames.length.tolist())) == sorted({8, *fd_lengths})
    assert_same_as_reference(path)


def asc_fd_line(t: float, ident: str, dlc: int, payload: bytes, name: str = "", sep: str = " ") -> str:
    data = sep.join(f"{b:02X}" for b in payload)
    return (
        f"{t:11.6f} CANFD   2 Rx {ident:>10}  {name:>32} 1 0 {dlc:x} {len(payload):2d} {data}"
        "   102203  130   303000 b0000a80 46500250 460a0250 20011736 20010205"
    )


def test_asc_fd_lines_of_every_length_in_bulk_and_the_odd_ones_one_by_one(tmp_path, monkeypatch):
    """CAN FD lines of every DLC (0-64 bytes) on defined and undefined ids are parsed in bulk;
    a symbolic name or double spaces between bytes go line by line, with the same frames."""
    lengths = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]
    lines = ASC_HEAD + ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024"]
    rng = np.random.default_rng(3)
    for k in range(400):
        lines += asc_frames(1, k * 0.1, 0.01, 15, 11)
        dlc = k % 16
        payload = bytes(rng.integers(0, 256, lengths[dlc], dtype=np.uint8))
        ident = ("2C1", "B4", "1AAx", "18FEF100x")[k % 4] if dlc >= 8 else "1AAx"
        odd = {"name": {"name": "PedalsFD"}, "spaces": {"sep": "  "}}.get(("", "", "", "name", "spaces")[k % 5], {})
        lines.append(asc_fd_line(k * 0.1 + 0.05, ident, dlc, payload, **odd))
    path = write(tmp_path, "fd-lengths.asc", lines)
    one_by_one = []
    original = asc._parse_fd
    monkeypatch.setattr(asc, "_parse_fd", lambda text: one_by_one.append(text) or original(text))
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    assert len(frames) == len(reference) == 1200 - 25  # an FD line without data is a remote frame
    odd = sum(k % 5 == 3 or (k % 5 == 4 and lengths[k % 16] > 1) for k in range(400))
    assert len(one_by_one) == odd == 150  # the named lines, and the double-spaced ones of 2+ bytes
    for name in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(frames, name), getattr(reference, name)), name
    assert np.array_equal(frames.data, reference.data)
    assert sorted(set(frames.length.tolist())) == lengths[1:]
    assert_same_as_reference(path)


def test_candump_fd_frames_of_every_length_in_bulk(tmp_path, small_blocks, monkeypatch):
    """``id##<flags><data>`` of every CAN FD length among classic frames, remote and error frames:
    parsed by the column layout, not line by line, and equal to python-can's reading."""
    lengths = [1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]
    rng = np.random.default_rng(4)
    lines = []
    for k in range(600):
        t = 1717405200.0 + k * 0.01
        lines.append(f"({t:.6f}) can0 0B4#{(k * 7) % 256:02X}{k % 256:02X}000000000000")
        size = lengths[k % len(lengths)]
        ident = ("2C1", "0B4", "18FEF100")[k % 3] if size >= 8 else "1AA"
        payload = bytes(rng.integers(0, 256, size, dtype=np.uint8)).hex().upper()
        lines.append(f"({t + 0.001:.6f}) can1 {ident}##{k % 4}{payload}")
        lines.append(f"({t + 0.002:.6f}) can0 2C1#R")
        lines.append(f"({t + 0.003:.6f}) can0 20000080#0000000000000000")
    path = write(tmp_path, "fd.log", lines)
    monkeypatch.setattr(candump, "_slow_lines", None)  # never reached
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    assert len(frames) == len(reference) == 1200
    for name in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(frames, name), getattr(reference, name)), name
    assert np.array_equal(frames.data, reference.data)
    assert sorted(set(frames.length.tolist())) == lengths
    assert_same_as_reference(path)


def test_candump_interfaces_of_varying_width_in_one_layout_pass(tmp_path, monkeypatch):
    ifaces = ["vcan0", "vcan5", "vcan10", "can123", "x", "slcan2"]
    lines = [
        f"({k * 0.01:.6f}) {ifaces[k % len(ifaces)]} {('0B4', '2C1', '18FEF100')[k % 3]}#{k % 256:02x}{(k * 5) % 256:02x}"
        "000000000000"
        for k in range(3000)
    ]
    path = write(tmp_path, "ifaces.log", lines)
    monkeypatch.setattr(candump, "_slow_lines", None)  # never reached
    monkeypatch.setattr(candump, "_parse_general", None)
    frames = concat(list(iter_chunks(path)))
    assert len(frames) == 3000
    assert frames.channel[:6].tolist() == [0, 5, 10, 123, -1, 2]
    assert_same_as_reference(path)


def test_candump_varying_interfaces_cost_one_more_gather_and_any_names_keep_their_channels(tmp_path, monkeypatch):
    """Interfaces of varying width are read from one wider gather (the layout's columns and the
    slack past them: 3 gathers a pass with the payload's, not 4), and their channels are right
    for a few names (by name), more than ``MAX_NAMES`` names and names over 8 characters (digit
    by digit)."""
    lines = [
        f"({k * 0.01:.6f}) {('vcan0', 'vcan5', 'vcan10')[k % 3]} 0B4#{k % 256:02x}00000000000000" for k in range(60)
    ]
    block = "\n".join(lines).encode() + b"\n"
    buf, line_start, line_end = text.block_lines(block)
    layout = candump._layout_of(block[line_start[0] : line_end[0]])
    calls = []
    real_gather = candump.gather
    monkeypatch.setattr(candump, "gather", lambda *a: calls.append(a[2]) or real_gather(*a))
    ok, fields = candump._by_layout(buf, line_start, line_end, layout, None)
    assert ok.all() and len(calls) == 3
    assert fields[1][:4].tolist() == [0, 5, 10, 0]
    monkeypatch.undo()
    ifaces = [f"vcan{k}" for k in range(20)] + ["can1", "longname12", "x"]
    lines = [
        f"({k * 0.05:.6f}) {ifaces[k % len(ifaces)]} {('0B4', '2C1')[k % 2]}#{k % 256:02x}00000000000000"
        for k in range(2 * len(ifaces))
    ]
    path = write(tmp_path, "names.log", lines)
    frames = concat(list(iter_chunks(path)))
    expected = [*range(20), 1, 12, -1]
    assert frames.channel.tolist() == expected * 2
    assert_same_as_reference(path)


def test_asc_classic_layouts_are_not_learnt_from_fd_lines_and_fd_passes_assemble_only_their_rows(
    tmp_path, monkeypatch, small_blocks
):
    """A classic block's CAN FD leftovers are not tried as classic layouts (each try failed), and
    the FD passes (one layout per id width) assemble only the rows they were given, not the whole
    block; the frames are python-can's."""
    lines = ASC_HEAD + ["Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024"]
    rng = np.random.default_rng(5)
    for k in range(600):
        lines += asc_frames(1, k * 0.1, 0.01, 15, 11)
        line = asc_fd_line(k * 0.1 + 0.05, ("2C1", "18FEF100x")[k % 2], 9, bytes(rng.integers(0, 256, 12, np.uint8)))
        lines.append(line if k % 2 else line.replace("CANFD   2", "CANFD    2"))  # two FD layouts
    path = write(tmp_path, "fd-leftovers.asc", lines)
    learnt, sizes = [], []
    original, assembly = asc._layout_of, text.Assembly
    monkeypatch.setattr(asc, "_layout_of", lambda line: learnt.append(line) or original(line))
    monkeypatch.setattr(text, "Assembly", lambda n: sizes.append(n) or assembly(n))
    frames = concat(list(iter_chunks(path)))
    reference = read_frames(path)
    assert len(frames) == len(reference) == 1800
    for name in ("t", "can_id", "extended", "length"):
        assert np.array_equal(getattr(frames, name), getattr(reference, name)), name
    assert np.array_equal(frames.data, reference.data)
    assert not [line for line in learnt if b"CANFD" in line]
    assert sizes and max(sizes) <= 80  # an 8 KiB block holds ~ 160 lines, a third of them CAN FD
