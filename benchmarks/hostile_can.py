"""Hostile CAN inputs (issue 12), each run at full size in a fresh process: wall time, peak
memory (VmHWM of the child) and the outcome (the error line, or "ok").

    python benchmarks/hostile_can.py [--only NAME] [--keep DIR]

The generators are also used, at small sizes, by tests/test_safety_can.py.
"""

from __future__ import annotations

import argparse
import gzip
import json
import shutil
import sqlite3
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RAW = REPO / "raw"


# --- generators --------------------------------------------------------------------------------


def blf_header(file_size: int = 0) -> bytes:
    fields = [b"LOGG", 144, 0, 0, 0, 0, 0, 0, 0, 0, file_size, 0, 0, 0] + [2024, 6, 1, 3, 9, 0, 0, 0] * 2
    raw = struct.pack("<4sLBBBBBBBBQQLL8H8H", *fields)
    return raw + bytes(144 - len(raw))


def blf_container(payload: bytes, claimed: int, method: int = 2) -> bytes:
    body = struct.pack("<H6xL4x", method, claimed) + payload
    size = 16 + len(body)
    return struct.pack("<4sHHLL", b"LOBJ", 16, 1, size, 10) + body + bytes(size % 4)


def blf_bomb(path: Path, inflated: int, claimed: int = 131072, containers: int = 1) -> Path:
    """``containers`` LOG_CONTAINERs, each saying it holds ``claimed`` bytes and holding a zlib
    stream of ``inflated`` zero bytes."""
    payload = _zlib_zeros(inflated)
    body = b"".join(blf_container(payload, claimed) for _ in range(containers))
    path.write_bytes(blf_header() + body)
    return path


def _zlib_zeros(n: int) -> bytes:
    packer = zlib.compressobj(9)
    block = bytes(1 << 20)
    out = [packer.compress(block) for _ in range(n >> 20)]
    out.append(packer.compress(bytes(n & ((1 << 20) - 1))))
    out.append(packer.flush())
    return b"".join(out)


def gz_repeated(path: Path, unit: bytes, total: int, tail: bytes = b"") -> Path:
    """A gzip file inflating to ``unit`` repeated up to ``total`` bytes (then ``tail``): one
    member of up to 64 MiB compressed once and written again and again (multi-member gzip)."""
    piece = (unit * ((64 << 20) // len(unit) + 1))[: min(total, 64 << 20)]
    member = gzip.compress(piece, 9)
    with open(path, "wb") as handle:
        for _ in range(total // len(piece)):
            handle.write(member)
        rest = total % len(piece)
        if rest:
            handle.write(gzip.compress(piece[:rest], 9))
        if tail:
            handle.write(gzip.compress(tail))
    return path


def unused_val_dbc(path: Path, count: int) -> Path:
    text = (RAW / "can" / "vehicle.dbc").read_text()
    path.write_text(text + "\n" + "".join(f'VAL_ 180 NOSIG{i} 0 "a" 1 "b" ;\n' for i in range(count)))
    return path


def many_messages_dbc(path: Path, count: int) -> Path:
    text = (RAW / "can" / "vehicle.dbc").read_text()
    extra = "".join(
        f'BO_ {0x80000000 + 4096 + i} M{i}: 8 X\n SG_ S{i} : 0|8@1+ (1,0) [0|255] "" X\n\n' for i in range(count)
    )
    path.write_text(text + "\n" + extra)
    return path


def candump_lines() -> list[str]:
    return gzip.decompress((RAW / "can" / "D03.log.gz").read_bytes()).decode().splitlines(keepends=True)


def candump_moved(path: Path, seconds: float, line: int = 2000) -> Path:
    """The sample's D03 candump log with the timestamp of one line moved by ``seconds``."""
    lines = candump_lines()
    stamp = lines[line - 1].split(")")[0][1:]
    lines[line - 1] = lines[line - 1].replace(stamp, f"{float(stamp) + seconds:.6f}", 1)
    path.write_text("".join(lines))
    return path


def asc_lines() -> list[str]:
    return gzip.decompress((RAW / "can" / "D02.asc.gz").read_bytes()).decode().splitlines(keepends=True)


def asc_long_token(path: Path, size: int) -> Path:
    lines = asc_lines()
    row = next(i for i in range(30, len(lines)) if " B4 " in lines[i])
    lines[row] = lines[row].rstrip("\n") + " " + "F" * size + "\n"
    path.write_text("".join(lines))
    return path


def sqlite_text_timestamp(path: Path) -> Path:
    with sqlite3.connect(path) as db:
        db.execute(
            "CREATE TABLE messages (ts REAL, arbitration_id INTEGER, extended INTEGER, remote INTEGER, "
            "error INTEGER, dlc INTEGER, data BLOB)"
        )
        rows = [(1717405200.0 + i * 0.01, 0xB4, 0, 0, 0, 8, bytes(8)) for i in range(50)]
        rows[10] = ("yesterday", 0xB4, 0, 0, 0, 8, bytes(8))
        db.executemany("INSERT INTO messages VALUES (?, ?, ?, ?, ?, ?, ?)", rows)
    return path


def mf4_garbage(path: Path) -> Path:
    path.write_bytes(b"MDF     4.10    " + bytes(range(256)) * 64)
    return path


def panda_csv_bad(path: Path, bad_line: int = 100, rows: int = 300) -> Path:
    lines = ["Time,Bus,MessageID,Message,MessageLength"]
    lines += [f"{1717405200 + i * 0.01:.2f},0,180,0020002300000400,8" for i in range(rows)]
    lines[bad_line - 1] = "1717405201.00,0,abc,0020002300000400,8"
    path.write_text("\n".join(lines) + "\n")
    return path


def study(tmp: Path, log: Path, toml_extra: dict[str, str] | None = None, database: Path | None = None) -> Path:
    """A copy of the sample study whose first driver's log is ``log`` (and, if given, whose
    database is ``database``); ``toml_extra``: lines added under ``[section]`` headers."""
    raw = tmp / "raw"
    shutil.copytree(RAW, raw)
    target = raw / "can" / log.name
    if log.resolve() != target.resolve():
        shutil.copy(log, target)
    drivers = (raw / "drivers.csv").read_text().splitlines(keepends=True)
    first = drivers[1].split(",")
    first[2] = f"can/{log.name}"
    drivers[1] = ",".join(first) + ("" if first[2].endswith("\n") else "\n")
    (raw / "drivers.csv").write_text("".join(drivers))
    toml = (raw / "mad-data.toml").read_text()
    if database is not None:
        shutil.copy(database, raw / "can" / "vehicle.dbc")
    for section, lines in (toml_extra or {}).items():
        keys = {line.split("=")[0].strip() for line in lines.splitlines()}
        toml = "".join(line for line in toml.splitlines(keepends=True) if line.split("=")[0].strip() not in keys)
        toml = toml.replace(f"[{section}]\n", f"[{section}]\n{lines}\n", 1)
    (raw / "mad-data.toml").write_text(toml)
    return raw


# issue 26, points 6 and 7: frames that cannot exist, databases that hang or crash


def candump_line_replaced(path: Path, text: str, line: int = 100) -> Path:
    """The sample's D03 candump log with line ``line`` replaced by ``(<its time>) can0 <text>``."""
    lines = candump_lines()
    stamp = lines[line - 1].split(")")[0] + ")"
    lines[line - 1] = f"{stamp} can0 {text}\n"
    path.write_text("".join(lines))
    return path


def candump_impossible(path: Path, kind: str, line: int = 100) -> Path:
    """A frame that cannot exist at ``line``: ids of 30 or 32 bits, a standard id over 0x7FF,
    a CAN FD frame of 13 bytes."""
    text = {
        "id30": "2ABCDEF0#0020002300000400",
        "id32": "FFFFFFFF#0020002300000400",
        "id800": "800#0020002300000400",
        "fd13": "0B4##0" + "00" * 13,
    }[kind]
    return candump_line_replaced(path, text, line)


def panda_csv_length_lie(path: Path, bad_line: int = 100, rows: int = 300) -> Path:
    """A panda CSV whose line ``bad_line`` says MessageLength 64 and holds 8 bytes."""
    panda_csv_bad(path, bad_line, rows)
    lines = path.read_text().splitlines()
    lines[bad_line - 1] = "1717405201.00,0,180,0020002300000400,64"
    path.write_text("\n".join(lines) + "\n")
    return path


def dbc_with(path: Path, extra: str = "", replace: tuple[str, str] | None = None) -> Path:
    """The sample's DBC with ``extra`` appended and one ``replace`` made."""
    text = (RAW / "can" / "vehicle.dbc").read_text()
    if replace:
        assert replace[0] in text
        text = text.replace(*replace, 1)
    path.write_text(text + extra)
    return path


def dbc_long_message(path: Path, length: int = 99_999) -> Path:
    return dbc_with(path, f'\nBO_ 2000 HUGE: {length} X\n SG_ A : 0|8@1+ (1,0) [0|255] "" X\n')


def dbc_many_signals(path: Path, count: int = 400_000) -> Path:
    signals = "".join(f' SG_ S{i} : {i % 64}|1@1+ (1,0) [0|1] "" X\n' for i in range(count))
    return dbc_with(path, "\nBO_ 2001 MANY: 8 X\n" + signals)


#: signal definitions no decoding plan can follow, as ``(old, new)`` edits of the sample DBC
BAD_SIGNALS = {
    "negative-start": ("SG_ THROTTLE : 0|10@1+", "SG_ THROTTLE : -4|10@1+"),
    "scale-1e308": ("SG_ SPEED : 7|16@0+ (0.01,0)", "SG_ SPEED : 7|16@0+ (1e308,0)"),
}


def dbc_bad_signal(path: Path, kind: str) -> Path:
    if kind == "float16":
        return dbc_with(path, "\nSIG_VALTYPE_ 180 SPEED : 1;\n")
    return dbc_with(path, replace=BAD_SIGNALS[kind])


def kcd_long_message(path: Path, length: int = 99_999) -> Path:
    path.write_text(
        '<?xml version="1.0"?>\n<NetworkDefinition xmlns="http://kayak.2codeornot2code.org/1.0">'
        '<Document/><Bus name="b">\n<Message id="0x7D0" name="HUGE" '
        f'length="{length}">'
        '<Signal name="A" offset="0" length="8"/></Message>\n</Bus></NetworkDefinition>\n'
    )
    return path


def sym_long_message(path: Path, length: int = 99_999) -> Path:
    """A SYM of about 100 bytes: one message of ``length`` bytes, one signal."""
    path.write_text(
        f"FormatVersion=6.0 // Do not edit this line!\n{{SENDRECEIVE}}\n\n[HUGE]\nID=7D0h\nLen={length}\n"
        "Var=A unsigned 0,8\n"
    )
    return path


def sym_garbage(path: Path, size: int = 100_000, seed: int = 26) -> Path:
    """Random bytes named ``.sym``."""
    import random

    path.write_bytes(random.Random(seed).randbytes(size))
    return path


# issue 26, points 4 and 5: MF4 through asammdf, and the formats read through python-can


def sample_messages(limit: int | None = None) -> list:
    """The sample's D01 frames as python-can messages (the first ``limit`` of them)."""
    import can

    with can.BLFReader(str(RAW / "can" / "D01.blf")) as reader:
        messages = [m for m in reader if not m.is_error_frame and not m.is_remote_frame]
    return messages[:limit]


def mf4_can_log(path: Path, messages: list | None = None, compression: int = 2) -> Path:
    """A CAN bus-logging MF4 (``CAN_DataFrame`` records) written by asammdf; ``compression``:
    asammdf's (2: transposed deflate DZ blocks, 0: none)."""
    from datetime import datetime, timezone

    import numpy as np
    from asammdf import MDF, Signal

    messages = sample_messages() if messages is None else messages
    fields = [("BusChannel", "u1"), ("ID", "<u4"), ("IDE", "u1"), ("DataLength", "u1"), ("DataBytes", "u1", (8,))]
    records = np.zeros(len(messages), [(f"CAN_DataFrame.{f[0]}", *f[1:]) for f in fields])
    records["CAN_DataFrame.BusChannel"] = [
        max(0, m.channel or 0) if isinstance(m.channel, int) else 0 for m in messages
    ]
    records["CAN_DataFrame.ID"] = [m.arbitration_id for m in messages]
    records["CAN_DataFrame.IDE"] = [m.is_extended_id for m in messages]
    records["CAN_DataFrame.DataLength"] = [len(m.data) for m in messages]
    payload = b"".join(bytes(m.data).ljust(8, b"\0")[:8] for m in messages)
    records["CAN_DataFrame.DataBytes"] = np.frombuffer(payload, np.uint8).reshape(-1, 8)
    start = messages[0].timestamp
    mdf = MDF(version="4.11")
    mdf.header.start_time = datetime.fromtimestamp(start, timezone.utc)
    times = np.array([m.timestamp - start for m in messages])
    mdf.append(Signal(records, times, name="CAN_DataFrame"), acq_name="CAN")
    mdf.save(path, overwrite=True, compression=compression)
    mdf.close()
    return path


def mf4_dz_offsets(data: bytes) -> list[int]:
    """Where the DZ blocks of an MF4 are (blocks start at multiples of 8)."""
    return [i for i in range(0, len(data) - 4, 8) if data[i : i + 4] == b"##DZ"]


def mf4_dz_flipped(path: Path, at: float = 0.5) -> Path:
    """The sample as an MF4 with one byte of its first DZ block's stream inverted."""
    data = bytearray(mf4_can_log(path).read_bytes())
    offset = mf4_dz_offsets(bytes(data))[0]
    zipped = struct.unpack_from("<Q", data, offset + 40)[0]
    data[offset + 48 + int(zipped * at)] ^= 0xFF
    return _write(path, bytes(data))


def mf4_dz_bomb(path: Path, inflated: int, claimed: int | None = None) -> Path:
    """The sample as an MF4 whose first DZ block is replaced (at the end of the file, its link
    moved there) by a plain deflate stream of ``inflated`` zero bytes stating ``claimed`` bytes
    (default: the size it really inflates to)."""
    data = bytearray(mf4_can_log(path).read_bytes())
    offset = mf4_dz_offsets(bytes(data))[0]
    stream = _zlib_zeros(inflated)
    block = struct.pack(
        "<4sIQQ2sBBIQQ", b"##DZ", 0, 48 + len(stream), 0, b"DT", 0, 0, 0, claimed or inflated, len(stream)
    )
    data += bytes(-len(data) % 8)
    moved = len(data)
    old = struct.pack("<Q", offset)
    links = [i for i in range(0, len(data), 8) if data[i : i + 8] == old]
    for i in links:
        data[i : i + 8] = struct.pack("<Q", moved)
    return _write(path, bytes(data + block + stream))


def mf4_bit_flips(path: Path, seed: int, flips: int = 8, metadata_only: bool = False) -> Path:
    """The sample as an MF4 with ``flips`` random bits inverted (``seed``), anywhere or only
    outside its DZ blocks' streams (in the blocks that describe the data)."""
    import random

    data = bytearray(mf4_can_log(path).read_bytes())
    streams = [(o + 48, o + 48 + struct.unpack_from("<Q", data, o + 40)[0]) for o in mf4_dz_offsets(bytes(data))]
    rng = random.Random(seed)
    done = 0
    while done < flips:
        at = rng.randrange(64, len(data))
        if metadata_only and any(a <= at < b for a, b in streams):
            continue
        data[at] ^= 1 << rng.randrange(8)
        done += 1
    return _write(path, bytes(data))


def pycan_log(path: Path, messages: list | None = None) -> Path:
    """The sample's frames as a log python-can writes (by the suffix: .trc, .csv, .db)."""
    import can

    messages = sample_messages() if messages is None else messages
    path.unlink(missing_ok=True)
    writer = {".trc": can.TRCWriter, ".csv": can.CSVWriter, ".db": can.SqliteWriter}[path.suffix](str(path))
    for message in messages:
        writer.on_message_received(message)
    writer.stop()
    return path


def pycan_csv_big_payload(path: Path, frames: int, payload: int = 1 << 20, at: int = 100) -> Path:
    """A python-can CSV of ``frames`` frames, the ``at``-th with a ``payload``-byte payload."""
    import base64

    line = "{:.6f},0xb4,0,0,0,8,AAAAAAAAAAA=\n"
    with open(path, "w") as handle:
        handle.write("timestamp,arbitration_id,extended,remote,error,dlc,data\n")
        for i in range(frames):
            if i == at:
                handle.write(f"{1717405200 + i * 0.01:.6f},0xb4,0,0,0,8,{base64.b64encode(bytes(payload)).decode()}\n")
            else:
                handle.write(line.format(1717405200 + i * 0.01))
    return path


def sqlite_big_payload(path: Path, frames: int, payload: int = 1 << 20, at: int = 100) -> Path:
    with sqlite3.connect(path) as db:
        db.execute(
            "CREATE TABLE messages (ts REAL, arbitration_id INTEGER, extended INTEGER, remote INTEGER, "
            "error INTEGER, dlc INTEGER, data BLOB)"
        )
        rows = ((1717405200.0 + i * 0.01, 0xB4, 0, 0, 0, 8, bytes(payload if i == at else 8)) for i in range(frames))
        db.executemany("INSERT INTO messages VALUES (?, ?, ?, ?, ?, ?, ?)", rows)
    return path


def trc_lines(path: Path) -> list[str]:
    return pycan_log(path.with_suffix(".trc")).read_text().splitlines(keepends=True)


def trc_edited(path: Path, every: int = 0, at: int = 0, line: str = "garbage\n") -> Path:
    """The sample as a TRC (python-can's 2.1) with ``line`` put at data line ``at`` (1-based
    line of the file) or over every ``every``-th data line."""
    lines = trc_lines(path)
    first = next(i for i, text in enumerate(lines) if not text.startswith(";"))
    if at:
        lines[at - 1] = line
    for i in range(first + every - 1, len(lines), every) if every else ():
        lines[i] = line
    path.write_text("".join(lines))
    return path


def trc_long_frame(path: Path, at: int = 100, size: int = 4096) -> Path:
    """A TRC whose line ``at`` is a frame claiming (and holding) ``size`` data bytes."""
    return trc_edited(
        path, at=at, line=f"     99      1000.000 DT  1     00B4 Rx -  {size:<4} {' '.join(['01'] * size)}\n"
    )


def text_long_line(path: Path, source: Path, size: int, at: int = 100) -> Path:
    """``source`` (a text log) with ``size`` bytes of ``A`` and no newline put at line ``at``."""
    lines = source.read_text().splitlines(keepends=True)
    with open(path, "w") as handle:
        handle.write("".join(lines[: at - 1]))
        handle.write("A" * size)
        handle.write("\n" + "".join(lines[at:]))
    return path


# --- the benchmark ------------------------------------------------------------------------------

CHILD = r"""
import json, sys, time
from pathlib import Path
start = time.perf_counter()
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan
from mad_data.study_plan.validate import validate
from mad_data.core.errors import InputError
raw, out, mode = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
try:
    if mode == "validate":
        problems = validate(raw, jobs=1)
        outcome = f"{len(problems)} line(s): " + " | ".join(str(p) for p in problems)[:300] if problems else "ok"
    else:
        run_build(raw, out, plan, jobs=1)
        outcome = "ok"
except InputError as exc:
    outcome = "error: " + str(exc)
except BaseException as exc:
    outcome = f"CRASH {type(exc).__name__}: {exc}"[:300]
hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
print(json.dumps({"s": time.perf_counter() - start, "mb": hwm / 1024, "outcome": outcome}))
"""


def cases(tmp: Path):
    """(name, input size note, raw folder builder, mode)."""

    def one(name, make, extra=None, database=None, mode="build"):
        def build():
            folder = tmp / name
            folder.mkdir()
            log = make(folder)
            db = database(folder) if database else None
            return study(folder, log, extra, db), log

        return name, build, mode

    yield one("blf-bomb-1.6MB", lambda d: blf_bomb(d / "bomb.blf", 1_600 << 20))
    yield one("blf-bomb-3.7MB-x16", lambda d: blf_bomb(d / "bomb.blf", 230 << 20, claimed=64 << 20, containers=16))
    yield one("gz-10GB-no-newline", lambda d: gz_repeated(d / "bomb.asc.gz", b"A", 10 << 30))
    yield one("gz-10GB-blank-lines", lambda d: gz_repeated(d / "bomb.log.gz", b"\n", 10 << 30))
    yield one("gz-1GB-one-line", lambda d: gz_repeated(d / "line.asc.gz", b"0.1 1 B4 Rx d 8 ", 1 << 30, b"\n"))
    yield one("dbc-5000-unused-VAL", _sample_blf, database=lambda d: unused_val_dbc(d / "v.dbc", 5000))
    yield one("dbc-100k-messages (refused)", _sample_blf, database=lambda d: many_messages_dbc(d / "v.dbc", 100_000))
    yield one(
        "rate-1000-jump-80000s",
        lambda d: candump_moved(d / "moved.log", 80_000),
        {"resample": "max_jump_s = 1e9\nrate_hz = 1000"},
    )
    yield one(
        "duration-1e10-jump-100y",
        lambda d: candump_moved(d / "moved.log", 100 * 365.25 * 86400),
        {"resample": "max_jump_s = 1e12\nmax_duration_s = 1e10"},
    )
    yield one("candump-jump-80000s", lambda d: candump_moved(d / "moved.log", 80_000))
    yield one("dbc-signal-3|64@0+", _sample_blf, database=lambda d: _long_signal_dbc(d / "v.dbc"))
    yield one("gz-truncated", lambda d: _truncated_gz(d / "cut.asc.gz"))
    yield one("gz-bad-crc", lambda d: _bad_crc_gz(d / "crc.log.gz"))
    yield one("gz-not-gzip", lambda d: _write(d / "plain.asc.gz", b"date Mon Jun 3 09:00:00 2024\n" * 100))
    yield one("sqlite-text-timestamp", lambda d: sqlite_text_timestamp(d / "log.db"))
    yield one("mf4-garbage", lambda d: mf4_garbage(d / "junk.mf4"))
    yield one("asc-100MB-token", lambda d: asc_long_token(d / "token.asc", 100 << 20))
    yield one("panda-csv-bad-line-100", lambda d: panda_csv_bad(d / "bad.csv"))
    yield one(
        "validate-binary-as-asc", lambda d: _write(d / "random.asc", bytes(range(1, 256)) * 40000), mode="validate"
    )
    yield one(
        "validate-blf-as-asc", lambda d: _write(d / "D01.asc", (RAW / "can" / "D01.blf").read_bytes()), mode="validate"
    )
    for kind in ("id30", "id32", "id800", "fd13"):
        yield one(f"candump-{kind}", lambda d, kind=kind: candump_impossible(d / f"{kind}.log", kind))
    yield one("panda-csv-length-64-of-8", lambda d: panda_csv_length_lie(d / "lie.csv"))
    yield one("dbc-message-99999-bytes", _sample_blf, database=lambda d: dbc_long_message(d / "v.dbc"))
    yield one("dbc-400k-signals", _sample_blf, database=lambda d: dbc_many_signals(d / "v.dbc"))
    for kind in ("negative-start", "scale-1e308", "float16"):
        yield one(f"dbc-{kind}", _sample_blf, database=lambda d, kind=kind: dbc_bad_signal(d / "v.dbc", kind))
    yield one("mf4-dz-byte-inverted", lambda d: mf4_dz_flipped(d / "flip.mf4"))
    yield one("mf4-dz-bomb-2GB", lambda d: mf4_dz_bomb(d / "bomb.mf4", 2 << 30))
    yield one("mf4-dz-bomb-2GB-says-115KB", lambda d: mf4_dz_bomb(d / "bomb.mf4", 2 << 30, claimed=115_000))
    yield one("mf4-dz-says-1TB", lambda d: mf4_dz_bomb(d / "bomb.mf4", 1 << 20, claimed=1 << 40))
    yield one("mf4-8-bit-flips-seed-1", lambda d: mf4_bit_flips(d / "flips.mf4", 1))
    yield one("mf4-metadata-flips-seed-3", lambda d: mf4_bit_flips(d / "flips.mf4", 3, metadata_only=True))
    yield one("pycan-csv-1MiB-payload-270k", lambda d: pycan_csv_big_payload(d / "big.csv", 270_000))
    yield one("sqlite-1MiB-payload-270k", lambda d: sqlite_big_payload(d / "big.db", 270_000))
    yield one("trc-4096-data-bytes", lambda d: trc_long_frame(d / "long.trc"))
    yield one("trc-garbage-line", lambda d: trc_edited(d / "junk.trc", at=100))
    yield one("trc-every-other-line-garbage", lambda d: trc_edited(d / "junk.trc", every=2))
    yield one("trc-300MiB-line", lambda d: text_long_line(d / "line.trc", pycan_log(d / "s.trc"), 300 << 20))


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _long_signal_dbc(path: Path) -> Path:
    path.write_text((RAW / "can" / "vehicle.dbc").read_text().replace("SG_ SPEED : 7|16@0+", "SG_ SPEED : 3|64@0+", 1))
    return path


def _sample_blf(folder: Path) -> Path:
    return _write(folder / "D01.blf", (RAW / "can" / "D01.blf").read_bytes())


def _truncated_gz(path: Path) -> Path:
    data = (RAW / "can" / "D02.asc.gz").read_bytes()
    return _write(path, data[: len(data) // 2])


def _bad_crc_gz(path: Path) -> Path:
    data = bytearray((RAW / "can" / "D03.log.gz").read_bytes())
    data[-8] ^= 0xFF
    return _write(path, bytes(data))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run only the cases whose name contains this")
    parser.add_argument("--keep", type=Path, help="keep the inputs in this folder")
    args = parser.parse_args()
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="hostile-can-"))
    tmp.mkdir(parents=True, exist_ok=True)
    print(f"{'case':26} {'input':>10} {'wall s':>8} {'peak MB':>8}  outcome")
    try:
        for name, build, mode in cases(tmp):
            if args.only and args.only not in name:
                continue
            raw, log = build()
            size = (raw / "can" / log.name).stat().st_size
            started = time.perf_counter()
            try:
                run = subprocess.run(
                    [sys.executable, "-c", CHILD, str(raw), str(tmp / name / "out"), mode],
                    capture_output=True,
                    text=True,
                    timeout=600,
                )
                result = (
                    json.loads(run.stdout.strip().splitlines()[-1])
                    if run.stdout.strip()
                    else {
                        "s": time.perf_counter() - started,
                        "mb": float("nan"),
                        "outcome": "CRASH " + run.stderr[-300:],
                    }
                )
            except subprocess.TimeoutExpired:
                result = {"s": 600.0, "mb": float("nan"), "outcome": "TIMEOUT (600 s)"}
            outcome = result["outcome"].replace(str(raw) + "/", "")
            print(
                f"{name:26} {size / 1e6:>8.1f}MB {result['s']:>8.1f} {result['mb']:>8.0f}  {outcome[:230]}", flush=True
            )
            shutil.rmtree(tmp / name, ignore_errors=True)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
