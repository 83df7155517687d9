"""Broken CAN logs: an InputError naming the file and line (or frame), or, under
on_bad_frame = "skip", the bad frames counted — never a silent wrong value."""

import gzip

import numpy as np
import pytest

from conftest import RAW
from mad_data.can.database import load_database
from mad_data.can.ingest import ingest_log, map_channels
from mad_data.can.readers import iter_chunks
from mad_data.core.config import CanSection, ResampleSection
from mad_data.core.errors import InputError

CHANNELS = {"speed_mps": {"signal": "VEHICLE_SPEED.SPEED"}, "throttle_pct": {"signal": "PEDALS.THROTTLE"}}


def ingest(path, **options):
    database, _ = load_database(RAW / "can" / "vehicle.dbc")
    can = CanSection(database="can/vehicle.dbc", channels=CHANNELS, **options)
    return ingest_log("D", path, path.name, database, map_channels(database, can, RAW), can, ResampleSection())


def edited_text(src, dst, edit):
    lines = gzip.decompress(src.read_bytes()).decode().splitlines(keepends=True)
    edit(lines)
    dst.write_text("".join(lines))
    return dst


def test_truncated_blf(tmp_path):
    path = tmp_path / "cut.blf"
    path.write_bytes((RAW / "can" / "D01.blf").read_bytes()[:20000])
    with pytest.raises(InputError, match=r"truncated BLF: the header says \d+ bytes, the file ends at byte 20000"):
        ingest(path)


def test_blf_without_header_and_with_a_corrupt_container(tmp_path):
    path = tmp_path / "junk.blf"
    path.write_bytes(b"not a blf" * 100)
    with pytest.raises(InputError, match="not a BLF file"):
        list(iter_chunks(path))
    data = bytearray((RAW / "can" / "D01.blf").read_bytes())
    data[200:260] = b"\x55" * 60  # inside the first container's compressed bytes
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match="corrupt BLF container at byte 144"):
        list(iter_chunks(path))


def test_garbage_lines_in_an_asc_name_their_line(tmp_path):
    def edit(lines):
        lines[20] = "garbage that is no frame\n"
        mapped = next(i for i in range(30, len(lines)) if " B4 " in lines[i])  # VEHICLE_SPEED
        lines[mapped] = lines[mapped].replace(" d 8 ", " d 8 ZZ ", 1)
        unmapped = next(i for i in range(30, len(lines)) if " 3F1 " in lines[i])
        lines[unmapped] = lines[unmapped].replace(" d 8 ", " d 8 ZZ ", 1)  # payload never looked at

    path = edited_text(RAW / "can" / "D02.asc.gz", tmp_path / "bad.asc", edit)
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert (caught.value.path, caught.value.line) == (str(path), 21)
    table, report = ingest(path, on_bad_frame="skip")
    assert report.bad_frames == 2  # the garbage line and the broken VEHICLE_SPEED frame
    clean, clean_report = ingest(RAW / "can" / "D02.asc.gz")
    assert report.frames_read == clean_report.frames_read - 2
    assert report.frames_decoded["VEHICLE_SPEED"] == clean_report.frames_decoded["VEHICLE_SPEED"] - 1


def test_frame_shorter_than_its_signals(tmp_path):
    def edit(lines):
        number = next(i for i, line in enumerate(lines) if "0B4#" in line)
        lines[number] = lines[number].split("#")[0] + "#0102\n"  # VEHICLE_SPEED with 2 of 8 bytes

    path = edited_text(RAW / "can" / "D03.log.gz", tmp_path / "short.log", edit)
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert caught.value.line is not None
    assert "frame 0xB4 (VEHICLE_SPEED) does not decode: 2 data bytes, the database defines 8" in caught.value.message
    _, report = ingest(path, on_bad_frame="skip")
    assert report.bad_frames == 1


def test_longer_frames_are_decoded_and_counted(tmp_path):
    # CAN FD frames of a classic message: 12 data bytes where the database says 8
    src = gzip.decompress((RAW / "can" / "D03.log.gz").read_bytes()).decode().splitlines(keepends=True)
    out = []
    for line in src:
        if "0B4#" in line:
            head, payload = line.rstrip("\n").split("#")
            line = f"{head}##0{payload}00000000\n"
        out.append(line)
    path = tmp_path / "fd.log"
    path.write_text("".join(out))
    table, report = ingest(path)
    reference, _ = ingest(RAW / "can" / "D03.log.gz")
    assert report.frames_longer_than_database == {"VEHICLE_SPEED": report.frames_decoded["VEHICLE_SPEED"]}
    np.testing.assert_array_equal(table["speed_mps"].to_numpy(), reference["speed_mps"].to_numpy())


def test_unknown_format_and_unknown_csv_layout(tmp_path):
    path = tmp_path / "drive.mat"
    path.write_bytes(b"\0" * 10)
    with pytest.raises(InputError, match=r"unknown CAN log format '\.mat'"):
        ingest(path)
    csv = tmp_path / "drive.csv"
    csv.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(InputError, match="unknown CSV layout") as caught:
        ingest(csv)
    assert caught.value.line == 1


def test_panda_csv_with_a_bad_payload_names_the_line(tmp_path):
    path = tmp_path / "panda.csv"
    path.write_text("Time,Bus,MessageID,Message,MessageLength\n1.0,0,180,0000000000000000,8\n1.1,0,180,00GG,2\n")
    with pytest.raises(InputError) as caught:
        ingest(path)
    assert (caught.value.line, caught.value.field) == (3, "Message")


def test_bus_choice_and_empty_bus(tmp_path):
    table, report = ingest(RAW / "can" / "D03.log.gz", bus=0)  # candump can0
    assert report.bus == 0 and report.frames_read == 45719
    with pytest.raises(InputError, match="no CAN frames in this log on bus 3"):
        ingest(RAW / "can" / "D03.log.gz", bus=3)


def test_xml_databases_with_entity_expansion_are_refused(tmp_path):
    bomb = tmp_path / "bomb.kcd"
    bomb.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;">]>\n'
        '<NetworkDefinition xmlns="http://kayak.2codeornot2code.org/1.0">&b;</NetworkDefinition>\n'
    )
    with pytest.raises(InputError, match="refused: the XML uses"):
        load_database(bomb)
    broken = tmp_path / "broken.arxml"
    broken.write_text("<AUTOSAR>\n<unclosed>\n")
    with pytest.raises(InputError, match="not well-formed XML") as caught:
        load_database(broken)
    assert caught.value.line == 3
