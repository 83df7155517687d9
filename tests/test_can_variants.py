"""CAN log and database variants other tools read (issue 21, point 6), each checked against what
python-can's readers and cantools make of the same file:

- BLF files of CAN FD objects: python-can's own ``BLFWriter`` output, ``CAN_FD_MESSAGE`` and
  ``CAN_FD_MESSAGE_64`` written by hand in the layouts python-can's reader accepts (sizes
  unpadded or padded to 4 bytes, the optional extended-data part CANoe writes, a valid-byte count
  larger than the data field), cut across containers;
- ASC classic lines with a DLC of 9–15 (8 data bytes, as CAN 2.0 allows) or a two-digit CAN FD
  length (``d 40``);
- KCD and SYM databases that cantools loads only with ``strict=False``.

The files are written here (struct, python-can's writers), not taken from the toolkit.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from mad_data.can.frames import concat
from mad_data.can.readers import asc, blf, iter_chunks
from mad_data.core.errors import InputError

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
import can_logs  # noqa: E402

can = pytest.importorskip("can")

FD_LENGTHS = (0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64)
LEN_TO_DLC = {n: d for d, n in enumerate((0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64))}


def python_can_frames(path: Path) -> list:
    """python-can's messages of a log, remote and error frames dropped (as the toolkit drops them)."""
    with can.LogReader(str(path)) as reader:
        return [m for m in reader if not m.is_remote_frame and not m.is_error_frame]


def assert_same_frames(path: Path, channel_offset: int) -> int:
    """The toolkit's frames of ``path`` equal python-can's: time, id, extended flag, channel
    (python-can counts BLF and ASC channels from 0, the toolkit as the log writes them),
    length and payload bytes. Returns the number of frames."""
    ours = concat(list(iter_chunks(path)))
    theirs = python_can_frames(path)
    assert len(ours) == len(theirs) > 0
    assert np.allclose(ours.t, [m.timestamp for m in theirs], rtol=0, atol=1e-9)
    assert ours.can_id.tolist() == [m.arbitration_id for m in theirs]
    assert ours.extended.tolist() == [m.is_extended_id for m in theirs]
    assert ours.channel.tolist() == [m.channel + channel_offset for m in theirs]
    assert ours.length.tolist() == [len(m.data) for m in theirs]
    for row, message in enumerate(theirs):
        got = ours.data[row, : ours.length[row]].tobytes()
        assert got == bytes(message.data), (row, message)
        assert not ours.data[row, ours.length[row] :].any()
    return len(ours)


# --- BLF -----------------------------------------------------------------------------------------


def fd_messages(count: int, classic_every: int = 0) -> list:
    """CAN FD messages of every length (bit rate switch on some), on two channels, some extended;
    with ``classic_every``, a classic frame every so many."""
    rng = np.random.default_rng(21)
    out = []
    for k in range(count):
        t = can_logs.START + 0.001 * k
        if classic_every and k % classic_every == classic_every - 1:
            data = rng.integers(0, 256, 8, dtype=np.uint8).tobytes()
            out.append(can.Message(timestamp=t, arbitration_id=0x2C1, data=data, channel=0))
            continue
        data = rng.integers(0, 256, FD_LENGTHS[k % len(FD_LENGTHS)], dtype=np.uint8).tobytes()
        out.append(
            can.Message(
                timestamp=t,
                arbitration_id=(0x18FEF100 + k % 7) if k % 3 == 0 else 0x100 + k % 50,
                is_extended_id=k % 3 == 0,
                is_fd=True,
                bitrate_switch=k % 2 == 0,
                data=data,
                channel=k % 2,
            )
        )
    return out


def write_python_can_blf(path: Path, messages: list) -> Path:
    with can.BLFWriter(str(path)) as writer:
        for message in messages:
            writer.on_message_received(message)
    return path


@pytest.mark.parametrize(
    ("count", "classic_every"),
    [(40, 0), (40, 40), (3000, 0), (3000, 7)],
    ids=["fd-only", "fd-then-one-classic", "fd-many-containers", "fd-and-classic-mixed"],
)
def test_python_can_blf_writer_fd_frames_are_read_as_python_can_reads_them(tmp_path, count, classic_every):
    """python-can's BLFWriter writes CAN FD frames as CAN_FD_MESSAGE objects (84-byte body); a
    stream of them ending in a classic frame was refused as "truncated BLF"."""
    path = write_python_can_blf(tmp_path / "pycan_fd.blf", fd_messages(count, classic_every))
    assert assert_same_frames(path, channel_offset=1) == count


def blf_object(kind: int, stamp_ns: int, body: bytes, pad_size: bool, version: int = 1) -> bytes:
    """One object, header v1 (32 bytes) or v2 (40); ``pad_size``: the size field counts the
    padding to 4 bytes (CANoe), else the padding follows an exact size (python-can's reader
    finds the next ``LOBJ`` either way)."""
    if version == 1:
        header = struct.pack("<LHHQ", 2, 0, 0, stamp_ns)
    else:
        header = struct.pack("<LBxHQ8x", 2, 0, 0, stamp_ns)
    size = 16 + len(header) + len(body)
    padding = -size % 4
    declared = size + padding if pad_size else size
    base = struct.pack("<4sHHLL", b"LOBJ", 16 + len(header), version, declared, kind)
    return base + header + body + b"\0" * padding


def fd_message_body(channel: int, ident: int, payload: bytes, brs: bool, edl: bool = True, valid=None) -> bytes:
    """CAN_FD_MESSAGE (type 100): channel, flags, dlc, id, frame length, bit count, FD flags,
    valid bytes (``valid``: another count than the payload's), 5 reserved, 64 data bytes."""
    fd_flags = (1 if edl else 0) | (2 if brs else 0)
    valid = len(payload) if valid is None else valid
    return struct.pack("<HBBLLBBB5x64s", channel, 0, LEN_TO_DLC[len(payload)], ident, 0, 0, fd_flags, valid, payload)


def fd64_body(
    channel: int, ident: int, payload: bytes, brs: bool, ext: bool, valid: int | None = None, header: int = 32
) -> bytes:
    """CAN_FD_MESSAGE_64 (type 101): 40 fixed bytes, the data, and (``ext``, as CANoe writes) an
    extended-data part (bit timings of arbitration and data phase, reserved) whose offset from
    the object's start is in byte 35. ``valid`` larger than the payload: the data field is
    shorter than the count (python-can pads it with zeros, as CANoe and binlog.dll do)."""
    valid = len(payload) if valid is None else valid
    flags = 0x1000 | (0x2000 if brs else 0)
    ext_offset = header + 40 + len(payload) if ext else 0
    fixed = struct.pack(
        "<BBBBLLLLLLLHBBL",
        channel,
        LEN_TO_DLC.get(valid, 15),
        valid,
        0,
        ident,
        0,
        flags,
        500_000,
        2_000_000,
        0,
        0,
        0,
        0,
        ext_offset,
        0,
    )
    tail = struct.pack("<LL4x", 0xA5A5A5A5, 0x5A5A5A5A) if ext else b""
    return fixed + payload + tail


def hand_written_fd_stream(count: int, kind: int, pad_size: bool, ext: bool = False, short: bool = False):
    """``count`` objects of ``kind`` (100 or 101) with every payload length, classic CAN_MESSAGE
    and CAN_FD remote frames among them; ``short``: FD_64 counts larger than their data field."""
    rng = np.random.default_rng(kind)
    out = []
    for k in range(count):
        ns = 1_000_000 * k
        payload = rng.integers(0, 256, FD_LENGTHS[k % len(FD_LENGTHS)], dtype=np.uint8).tobytes()
        ident = (0x18FEF100 | 0x80000000) if k % 3 == 0 else 0x123
        channel = 1 + k % 2
        if k % 13 == 12:
            body = struct.pack("<HBBL8s", 1, 0, 8, 0x2C1, payload.ljust(8, b"\1")[:8])
            out.append(blf_object(1, ns, body, pad_size))
        elif k % 17 == 16 and kind == 101:  # a remote frame: dropped by both readers
            out.append(
                blf_object(
                    101, ns, fd64_body(channel, ident, b"", False, ext)[:12] + b"\x10\0\0\0" + bytes(24), pad_size
                )
            )
        elif kind == 100:
            valid = 70 if len(payload) == 64 and k % 2 else None  # more than the 64 bytes there are
            body = fd_message_body(channel, ident, payload, k % 2 == 0, edl=k % 5 != 4, valid=valid)
            out.append(blf_object(100, ns, body, pad_size, 1 + k % 2))
        else:
            valid = min(64, len(payload) + 8) if short and k % 2 else None
            version = 1 + k % 2
            body = fd64_body(channel, ident, payload, k % 2 == 0, ext, valid, header=32 if version == 1 else 40)
            out.append(blf_object(101, ns, body, pad_size, version))
    return b"".join(out)


@pytest.mark.parametrize(
    ("kind", "pad_size", "ext", "short"),
    [
        (100, False, False, False),
        (101, False, False, False),
        (101, True, False, False),
        (101, False, True, False),
        (101, True, True, False),
        (101, True, True, True),
        (101, False, False, True),
    ],
    ids=["fd", "fd64-exact", "fd64-padded", "fd64-ext", "fd64-ext-padded", "fd64-ext-short", "fd64-short"],
)
@pytest.mark.parametrize("step", [1 << 17, 1000], ids=["big-containers", "small-containers"])
def test_hand_written_fd_objects_are_read_as_python_can_reads_them(
    tmp_path, monkeypatch, kind, pad_size, ext, short, step
):
    monkeypatch.setattr(blf, "BUFFER_BYTES", 4 << 10)  # several parse batches, objects cut between them
    count = 1500
    stream = hand_written_fd_stream(count, kind, pad_size, ext, short)
    path = can_logs.write_blf_stream(tmp_path / "fd.blf", stream, count, can_logs.START + count * 1e-3, step=step)
    remote = sum(1 for k in range(count) if k % 13 != 12 and k % 17 == 16 and kind == 101)
    assert assert_same_frames(path, channel_offset=1) == count - remote


def test_a_cut_fd_object_is_still_one_error_with_file_and_offset(tmp_path):
    stream = hand_written_fd_stream(40, 101, pad_size=True, ext=True)
    path = can_logs.write_blf_stream(tmp_path / "cut.blf", stream[:-30], 40, can_logs.START + 0.04)
    with pytest.raises(InputError) as caught:
        list(iter_chunks(path))
    assert str(caught.value).startswith(f"{path}: truncated BLF: an object at stream offset ")
    assert caught.value.path == str(path)


# --- ASC -----------------------------------------------------------------------------------------

ASC_HEAD = [
    "date Mon Jun 03 09:00:00.250 am 2024",
    "base hex  timestamps absolute",
    "internal events logged",
    "// version 9.0.0",
    "Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024",
    "   0.000000 Start of measurement",
]


def hex_bytes(payload: bytes) -> str:
    return " ".join(f"{b:02X}" for b in payload)


def classic_line(t: float, channel: int, ident: str, dlc: str, payload: bytes, trailer: str = "") -> str:
    """A classic frame line as python-can's ASCWriter pads it (CANoe's trailer optional)."""
    return f"{t:11.6f} {channel}  {ident:<15s} Rx   d {dlc} {hex_bytes(payload)}{trailer}"


def write_asc(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join([*ASC_HEAD, *lines, "End TriggerBlock", ""]))
    return path


def long_dlc_lines(count: int) -> list[str]:
    """Classic frames with DLC 0–15 (9–15: 8 bytes, CAN 2.0), ``d 40`` and ``d 10`` CAN FD
    lengths written in the classic form (64 bytes or only 8 after them), CANoe trailers on some."""
    rng = np.random.default_rng(6)
    lines = []
    for k in range(count):
        t = 0.001 * (k + 1)
        choice = k % 6
        ident = f"{0x100 + k % 40:X}" if k % 4 else f"{0x18FEF100 + k % 3:X}x"
        trailer = "  Length = 272000 BitCount = 140 ID = 256" if k % 5 == 0 else ""
        if choice <= 2:  # DLC 9..15 with its 8 bytes
            dlc = 9 + k % 7
            lines.append(classic_line(t, 1 + k % 2, ident, f"{dlc:X}", rng.bytes(8), trailer))
        elif choice == 3:  # an ordinary frame
            dlc = (k // 6) % 9
            lines.append(classic_line(t, 1, ident, str(dlc), rng.bytes(dlc), trailer))
        elif choice == 4:  # a CAN FD length in the classic form, with all 64 bytes
            lines.append(classic_line(t, 2, ident, "40", rng.bytes(64)))
        else:  # the same with only 8 (python-can reads 8 either way)
            lines.append(classic_line(t, 1, ident, "10" if k % 2 else "40", rng.bytes(8), trailer))
    return lines


@pytest.mark.parametrize(
    ("count", "one_by_one"), [(60, 2000), (5000, 2000), (5000, 0)], ids=["few", "bulk", "tokenizer"]
)
def test_asc_classic_lines_of_dlc_9_to_15_and_fd_lengths_are_read_as_python_can_reads_them(
    tmp_path, monkeypatch, count, one_by_one
):
    """python-can reads ``d 9``–``d F`` and ``d 40`` lines as frames of (at most) 8 data bytes;
    they were bad lines here. Single-digit DLCs are taken by the column layout, the others one by
    one or (``one_by_one`` = 0) by the general tokenizer."""
    monkeypatch.setattr(asc, "ONE_BY_ONE", one_by_one)
    path = write_asc(tmp_path / "dlc.asc", long_dlc_lines(count))
    ours = concat(list(iter_chunks(path)))
    assert ours.bad == []
    assert assert_same_frames_asc(path) == count
    assert set(ours.length.tolist()) == set(range(9))


def assert_same_frames_asc(path: Path) -> int:
    """:func:`assert_same_frames` for ASC: python-can's times are relative to the triggerblock
    date (in the machine's zone), the toolkit's absolute (the date read as UTC)."""
    ours = concat(list(iter_chunks(path)))
    theirs = python_can_frames(path)
    start = can_logs.START
    assert len(ours) == len(theirs) > 0
    assert np.allclose(ours.t - start, [m.timestamp for m in theirs], rtol=0, atol=1e-6)  # (float64 of ~1.7e9 s)
    assert ours.can_id.tolist() == [m.arbitration_id for m in theirs]
    assert ours.extended.tolist() == [m.is_extended_id for m in theirs]
    assert ours.channel.tolist() == [m.channel + 1 for m in theirs]
    assert ours.length.tolist() == [len(m.data) for m in theirs]
    for row, message in enumerate(theirs):
        assert ours.data[row, : ours.length[row]].tobytes() == bytes(message.data), (row, message)
    return len(ours)


@pytest.mark.parametrize(
    ("line", "problem"),
    [
        (
            classic_line(0.5, 1, "123", "9", bytes(5)),
            "DLC 9 but the 8 data bytes of a classic frame line do not follow",
        ),
        (
            classic_line(0.5, 1, "123", "40", bytes(7)),
            "DLC 40 but the 8 data bytes of a classic frame line do not follow",
        ),
        (classic_line(0.5, 1, "123", "G", bytes(8)), "DLC 'G' is not a number"),
    ],
    ids=["dlc-9-short", "dlc-40-short", "dlc-not-hex"],
)
def test_a_long_dlc_line_without_its_8_bytes_is_still_a_bad_line(tmp_path, line, problem):
    path = write_asc(tmp_path / "bad.asc", [classic_line(0.1, 1, "123", "8", bytes(8)), line])
    chunk = concat(list(iter_chunks(path)))
    assert [str(bad) for bad in chunk.bad] == [f"{path}:8: {problem}"]


# --- KCD and SYM databases cantools loads only with strict=False --------------------------------

KCD = """<?xml version="1.0" encoding="UTF-8"?>
<NetworkDefinition xmlns="http://kayak.2codeornot2code.org/1.0">
  <Document name="variants"/>
  <Bus name="Bus">
    <Message id="0x0B4" name="VEHICLE_SPEED" length="8">
      <Signal name="SPEED" offset="0" length="16" endianess="little">
        <Value type="unsigned" slope="0.01" unit="km/h"/>
      </Signal>
      <Signal name="SPEED_COPY" offset="8" length="16" endianess="little"/>
      <Signal name="SPARE" offset="60" length="8" endianess="little"/>
    </Message>
  </Bus>
</NetworkDefinition>
"""
SYM = """FormatVersion=6.0 // Do not edit this line!
Title="variants"

{SIGNALS}
Sig="SPEED" unsigned 16 /u:"km/h" /f:0.01
Sig="SPEED_COPY" unsigned 16
Sig="SPARE" unsigned 8

{SENDRECEIVE}
["VEHICLE_SPEED"]
ID=0B4h
Len=8
Sig="SPEED" 0
Sig="SPEED_COPY" 8
Sig="SPARE" 60
"""
#: what each format's strict load says first (cantools names one defect)
STRICT_COMPLAINT = {
    ".kcd": 'KCD: "The signals SPEED_COPY and SPEED are overlapping in message VEHICLE_SPEED."',
    ".sym": None,  # filled from cantools below: its wording differs between releases
}


def lenient_database(tmp_path: Path, suffix: str) -> Path:
    path = tmp_path / f"car{suffix}"
    path.write_text(KCD if suffix == ".kcd" else SYM)
    return path


def speed_log(tmp_path: Path, kmh: list[float]) -> Path:
    """An ASC log of VEHICLE_SPEED frames at 10 Hz through python-can's ASCWriter."""
    path = tmp_path / "speed.asc"
    with can.ASCWriter(str(path)) as writer:
        for k, value in enumerate(kmh):
            raw = round(value * 100)
            data = struct.pack("<H", raw) + bytes([k % 256, 0, 0, 0, 0, 0x5A])
            writer.on_message_received(
                can.Message(
                    timestamp=can_logs.START + 0.1 * k, arbitration_id=0xB4, is_extended_id=False, data=data, channel=0
                )
            )
    return path


@pytest.mark.parametrize("suffix", [".kcd", ".sym"])
def test_a_lenient_kcd_or_sym_database_loads_with_one_warning_and_decodes_its_mapped_signal(tmp_path, suffix):
    import cantools

    from mad_data.can.database import load_database
    from mad_data.can.tools import ingest_one

    path = lenient_database(tmp_path, suffix)
    with pytest.raises(Exception) as strict:  # what cantools says without strict=False
        cantools.database.load_file(str(path))
    lenient = cantools.database.load_file(str(path), strict=False)
    complaint = " ".join(str(strict.value).split())
    database, warnings = load_database(path)
    assert warnings == [f"{path}: loaded without cantools' strict checks ({complaint})"]
    if STRICT_COMPLAINT[suffix]:
        assert complaint == STRICT_COMPLAINT[suffix]
    names = {m.name: [s.name for s in m.signals] for m in database.messages}
    assert names == {m.name: [s.name for s in m.signals] for m in lenient.messages}
    assert sorted(names["VEHICLE_SPEED"]) == ["SPARE", "SPEED", "SPEED_COPY"]
    # the mapped signal decodes; the build's ingest report carries the warning
    kmh = [36.0 + 0.5 * k for k in range(40)]
    outcome = ingest_one(speed_log(tmp_path, kmh), path, {"speed_mps": "VEHICLE_SPEED.SPEED"}, tmp_path / "t.csv")
    assert outcome.report.warnings == warnings
    assert outcome.report.frames_decoded == {"VEHICLE_SPEED": 40}
    speeds = outcome.table["speed_mps"].dropna().to_numpy()
    sent = np.array(kmh) / 3.6  # every resampled value is a decoded one, from the first to the last but one
    assert np.abs(speeds[:, None] - sent[None, :]).min(axis=1).max() < 1e-9
    assert (speeds[0], speeds.max()) == pytest.approx((sent[0], sent[-2]))


@pytest.mark.parametrize("suffix", [".kcd", ".sym"])
def test_a_mapped_signal_past_its_message_is_refused_naming_message_and_signal(tmp_path, suffix):
    from mad_data.can.tools import ingest_one

    path = lenient_database(tmp_path, suffix)
    with pytest.raises(InputError) as caught:
        ingest_one(speed_log(tmp_path, [10.0] * 5), path, {"speed_mps": "VEHICLE_SPEED.SPARE"}, tmp_path / "t.csv")
    assert caught.value.path == str(path)
    assert "signal VEHICLE_SPEED.SPARE (little-endian, start bit 60, 8 bits) does not fit in the message's 8 bytes" in (
        caught.value.message
    )
    assert not (tmp_path / "t.csv").exists()


def test_a_kcd_cantools_cannot_load_even_leniently_is_one_error(tmp_path):
    from mad_data.can.database import load_database

    path = tmp_path / "broken.kcd"
    path.write_text(KCD.replace('length="16" endianess="little">', 'length="sixteen" endianess="little">', 1))
    with pytest.raises(InputError) as caught:
        load_database(path)
    assert caught.value.path == str(path) and caught.value.message.startswith("cannot load signal database: ")
