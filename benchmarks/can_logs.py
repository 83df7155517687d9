"""Bus logs for the CAN benchmark and tests, written independently of the toolkit's readers.

The frames are those of issue 17: the sample vehicle's four messages (``VEHICLE_SPEED``:
Motorola speed in km/h; ``PEDALS``: Intel pedals with a 1-bit switch; ``STEERING``: signed
Motorola angle; ``CLUSTER_INFO``: multiplexed body message) and about 40 % of the frames on 37
other ids that the database does not define, every frame 8 bytes. The mixed layouts add what
real logs have besides: extended ids, shorter and CAN FD payloads, remote and error frames,
several channels, comment and event lines.

Each layout is a writer: python-can's own ``ASCWriter``, ``BLFWriter`` and
``CanutilsLogWriter`` for the ``pycan*`` layouts, plain f-strings in the formats' documented
shapes for the others (CANoe's trailing fields, ``candump -l`` without a direction, relative
times, lowercase hex, CRLF). None of it uses ``mad_data.can``.

    python benchmarks/can_logs.py OUT_DIR [--frames N]   # every layout of every format
"""

from __future__ import annotations

import argparse
import gzip
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

START = 1717405200.25  # 2024-06-03 09:00:00.250 UTC
ASC_DATE = "Mon Jun 03 09:00:00.250 am 2024"

#: (id, Hz): the four messages the sample database defines
DEFINED = [(0x025, 100), (0x0B4, 50), (0x2C1, 50), (0x3E1, 10)]
#: 37 ids the database does not define (five of them extended), 140 Hz in all: 40 % of the frames
OTHER = [(i, 4.0 if k % 5 else 3.0) for k, i in enumerate(range(0x100, 0x100 + 32 * 0x11, 0x11))] + [
    (0x18FEF100, 4.0),
    (0x18F00400, 4.0),
    (0x0CF00300, 4.0),
    (0x18FEEE00, 4.0),
    (0x1FFFFFFE, 4.0),
]


@dataclass(frozen=True)
class Mix:
    """What a mixed log holds besides the defined messages' 8-byte frames on channel 0: shares of
    the *other* traffic's frames (drawn per frame) and the buses it spreads over."""

    channels: int = 3  # the other traffic on channels 0 .. channels-1
    remote: float = 0.03
    error: float = 0.01
    fd: float = 0.04
    short: float = 0.20  # classic frames of 0-7 bytes
    fd_lengths: tuple[int, ...] = (12, 16, 20, 24, 32, 48, 64)
    extended: float = 0.0  # frames moved to extended ids (a pool of 29-bit ids) besides OTHER's five


#: the mix the readers are tuned on (issue 25's log: seed 2) and the held-out ones, each with its
#: seed, measured beside it and never tuned on (other channel counts, FD and error shares, FD
#: frames of every length, more extended ids)
MIXES = {
    "tune": (2, Mix()),
    "h1": (
        11,
        Mix(
            channels=2, remote=0.05, error=0.03, fd=0.12, short=0.30, fd_lengths=(*range(9), 12, 16, 20, 24, 32, 48, 64)
        ),
    ),
    "h2": (23, Mix(channels=4, remote=0.01, error=0.005, fd=0.25, short=0.10, extended=0.15)),
}


def bus(frames: int, seed: int = 1, mixed: bool | Mix = False) -> dict[str, np.ndarray]:
    """``frames`` frames, time-sorted: ``t`` (s from the start), ``id``, ``ext``, ``dlc``,
    ``data`` (n, 64), ``kind`` (0 data, 1 remote, 2 error, 3 CAN FD), ``channel`` (0-based).

    ``mixed`` (``True``: the default :class:`Mix`, 3 % of the other traffic remote, 1 % error
    frames, 4 % CAN FD of 12-64 bytes, 20 % shorter than 8 bytes, on channels 0-2): what else the
    other traffic holds; the defined messages stay 8-byte frames on channel 0."""
    rng = np.random.default_rng(seed)
    table = DEFINED + OTHER
    rate = sum(hz for _, hz in table)
    duration = frames / rate
    t, ident = [], []
    for frame_id, hz in table:
        n = int(np.ceil(duration * hz)) + 1
        t.append(rng.uniform(0, 1 / hz) + np.arange(n) / hz + rng.normal(0, 1e-4, n).clip(-2e-4, 2e-4))
        ident.append(np.full(n, frame_id, np.int64))
    t, ident = np.concatenate(t), np.concatenate(ident)
    order = np.argsort(t, kind="stable")[:frames]
    t, ident = np.round(t[order].clip(0) * 1e6) / 1e6, ident[order]
    n = t.size
    data = np.zeros((n, 64), np.uint8)
    data[:, :8] = rng.integers(0, 256, (n, 8), dtype=np.uint8)
    dlc = np.full(n, 8)
    kind = np.zeros(n, np.int8)
    channel = np.zeros(n, np.int64)
    speed = np.abs(np.sin(t / 60)) * 120  # km/h
    rows = ident == 0x0B4
    data[rows, :2] = _be16(np.round(speed[rows] / 0.01).astype(np.int64))
    rows = ident == 0x025
    angle = np.round(np.sin(t[rows] / 5) * 4500).astype(np.int64) & 0xFFFF  # 0.1 deg, two's complement
    data[rows, :2] = _be16(angle)
    rows = ident == 0x2C1
    throttle = np.round(np.abs(np.sin(t[rows] / 7)) * 1000).astype(np.int64)
    brake = np.round(np.abs(np.cos(t[rows] / 9)) * 600).astype(np.int64) * (throttle < 300)
    data[rows, 0], data[rows, 1] = throttle & 0xFF, (data[rows, 1] & 0xFC) | (throttle >> 8)
    data[rows, 2], data[rows, 3] = brake & 0xFF, (data[rows, 3] & 0xFC) | (brake >> 8)
    data[rows, 4] = (data[rows, 4] & 0xFE) | (brake > 0)
    rows = np.flatnonzero(ident == 0x3E1)
    data[rows, 0] = (data[rows, 0] & 0xFC) | (np.arange(rows.size) % 3)  # the pages the DBC defines
    if mixed:
        mix = Mix() if mixed is True else mixed
        other = ~np.isin(ident, [i for i, _ in DEFINED])
        draw = rng.random(n)
        edges = np.cumsum([mix.remote, mix.error, mix.fd, mix.short])
        kind[other & (draw < edges[0])] = 1
        kind[other & (draw >= edges[0]) & (draw < edges[1])] = 2
        fd = other & (draw >= edges[1]) & (draw < edges[2])
        kind[fd] = 3
        dlc[fd] = rng.choice(list(mix.fd_lengths), int(fd.sum()))
        data[fd] = rng.integers(0, 256, (int(fd.sum()), 64), dtype=np.uint8)
        short = other & (draw >= edges[2]) & (draw < edges[3])
        dlc[short] = rng.integers(0, 8, int(short.sum()))
        dlc[kind == 1] = rng.integers(0, 9, int((kind == 1).sum()))
        channel[other] = rng.integers(0, mix.channels, int(other.sum()))
        if mix.extended:
            moved = other & (rng.random(n) < mix.extended)
            pool = rng.integers(0x800, 0x1FFFFFFF, 40)
            ident[moved] = pool[rng.integers(0, pool.size, int(moved.sum()))]
    ext = ident > 0x7FF
    data[np.arange(64)[None, :] >= dlc[:, None]] = 0
    data[(kind == 1) | (kind == 2)] = 0
    return {"t": t, "id": ident, "ext": ext, "dlc": dlc, "data": data, "kind": kind, "channel": channel}


def _be16(raw: np.ndarray) -> np.ndarray:
    return np.stack([(raw >> 8) & 0xFF, raw & 0xFF], axis=1).astype(np.uint8)


def messages(frames: dict, start: float = START, channel_names=None):
    """The frames as python-can ``Message`` objects (absolute times)."""
    import can

    out = []
    names = channel_names or (lambda c: c)
    for t, ident, ext, dlc, data, kind, ch in zip(
        (frames["t"] + start).tolist(),
        frames["id"].tolist(),
        frames["ext"].tolist(),
        frames["dlc"].tolist(),
        frames["data"],
        frames["kind"].tolist(),
        frames["channel"].tolist(),
        strict=True,
    ):
        if kind == 2:
            out.append(can.Message(timestamp=t, is_error_frame=True, channel=names(ch)))
        elif kind == 1:
            out.append(
                can.Message(
                    timestamp=t,
                    arbitration_id=ident,
                    is_extended_id=ext,
                    is_remote_frame=True,
                    dlc=dlc,
                    channel=names(ch),
                )
            )
        else:
            out.append(
                can.Message(
                    timestamp=t,
                    arbitration_id=ident,
                    is_extended_id=ext,
                    data=bytes(data[:dlc]),
                    is_fd=kind == 3,
                    bitrate_switch=kind == 3,
                    channel=names(ch),
                )
            )
    return out


def write_pycan(path: Path, frames: dict, gz: bool = False) -> Path:
    """Through python-can's own writer for the suffix (``ASCWriter``, ``BLFWriter``,
    ``CanutilsLogWriter``)."""
    import can

    writer = can.Logger(str(path))
    for message in messages(frames):
        writer.on_message_received(message)
    writer.stop()
    if path.suffix == ".asc":  # python-can dates the header by the wall clock: give it the log's start
        text = path.read_text().splitlines()
        text[0] = f"date {ASC_DATE}"
        path.write_text("\n".join(text) + "\n")
    return path


def write_asc_canoe(path: Path, frames: dict) -> Path:
    """CANoe's shape: right-aligned times, padded ids, ``Length = … BitCount = … ID = …``
    trailers, statistic and comment lines among the frames, CRLF line ends."""
    lines = [
        f"date {ASC_DATE}",
        "base hex  timestamps absolute",
        "internal events logged",
        "// version 13.0.0",
        f"Begin Triggerblock {ASC_DATE}",
        "   0.000000 Start of measurement",
    ]
    kinds, dlcs, data = frames["kind"].tolist(), frames["dlc"].tolist(), frames["data"]
    for row, (t, ident, ext, ch) in enumerate(
        zip(
            frames["t"].tolist(), frames["id"].tolist(), frames["ext"].tolist(), frames["channel"].tolist(), strict=True
        )
    ):
        name = f"{ident:X}x" if ext else f"{ident:X}"
        kind, dlc = kinds[row], dlcs[row]
        if kind == 2:
            lines.append(f"{t:11.6f} {ch + 1}  ErrorFrame")
        elif kind == 1:
            lines.append(f"{t:11.6f} {ch + 1}  {name:<15} Rx   r {dlc:x}")
        elif kind == 3:
            payload = " ".join(f"{b:02X}" for b in data[row, :dlc])
            code = {12: 9, 16: 10, 20: 11, 24: 12, 32: 13, 48: 14, 64: 15}.get(dlc, dlc)
            lines.append(
                f"{t:11.6f} CANFD {ch + 1:3d} Rx {name:>8}  {'':>32} 1 0 {code:x} {dlc:2d} {payload}"
                "   102203  130   303000 b0000a80 46500250 460a0250 20011736 20010205"
            )
        else:
            payload = " ".join(f"{b:02X}" for b in data[row, :dlc])
            bits = 47 + 8 * dlc
            lines.append(
                f"{t:11.6f} {ch + 1}  {name:<15} Rx   d {dlc} {payload}  Length = {bits * 2000} BitCount = {bits} "
                f"ID = {ident}{'x' if ext else ''}"
            )
        if row % 5000 == 4999:
            lines.append(f"{t:11.6f} 1  Statistic: D {row} R 0 XD 0 XR 0 E 0 O 0 B 21.64%")
            lines.append(f"// marker {row}")
    lines.append("End TriggerBlock")
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    return path


def write_asc_narrow(path: Path, frames: dict) -> Path:
    """Minimal padding: one space between fields, ids zero-padded to 3 or 8 digits in lowercase,
    times growing in width, ``Tx`` and ``Rx`` mixed."""
    lines = [f"date {ASC_DATE}", "base hex timestamps relative", "no internal events logged"]
    kinds, dlcs, data = frames["kind"].tolist(), frames["dlc"].tolist(), frames["data"]
    for row, (t, ident, ext, ch) in enumerate(
        zip(
            frames["t"].tolist(), frames["id"].tolist(), frames["ext"].tolist(), frames["channel"].tolist(), strict=True
        )
    ):
        name = f"{ident:08x}x" if ext else f"{ident:03x}"
        direction = "Tx" if row % 7 == 0 else "Rx"
        kind, dlc = kinds[row], dlcs[row]
        if kind == 2:
            lines.append(f"{t:.6f} {ch + 1} ErrorFrame")
        elif kind == 1:
            lines.append(f"{t:.6f} {ch + 1} {name} {direction} r")
        elif kind == 3:
            continue  # no FD in this layout
        else:
            lines.append(
                f"{t:.6f} {ch + 1} {name} {direction} d {dlc} " + " ".join(f"{b:02x}" for b in data[row, :dlc])
            )
    path.write_text("\n".join(lines) + "\n")
    return path


def write_candump_native(path: Path, frames: dict, relative: bool = False) -> Path:
    """``candump -l``: ``(epoch) canN ID#DATA``, no direction, ids 3 or 8 digits, ``#R`` remote,
    error frames as ``2000xxxx#…``, ``##<flags>`` CAN FD; ``relative``: times from zero with
    no zero padding, ``vcan`` interfaces of varying width, lowercase hex, gzip."""
    out = []
    kinds, dlcs, data = frames["kind"].tolist(), frames["dlc"].tolist(), frames["data"]
    offset = 0.0 if relative else START
    for row, (t, ident, ext, ch) in enumerate(
        zip(
            (frames["t"] + offset).tolist(),
            frames["id"].tolist(),
            frames["ext"].tolist(),
            frames["channel"].tolist(),
            strict=True,
        )
    ):
        iface = f"vcan{ch * 5}" if relative else f"can{ch}"
        name = f"{ident:08X}" if ext else f"{ident:03X}"
        kind, dlc = kinds[row], dlcs[row]
        payload = data[row, :dlc].tobytes().hex()
        payload = payload if relative else payload.upper()
        if kind == 2:
            line = f"({t:.6f}) {iface} 20000080#0000000000000000"
        elif kind == 1:
            line = f"({t:.6f}) {iface} {name}#R{dlc if dlc else ''}"
        elif kind == 3:
            line = f"({t:.6f}) {iface} {name}##1{payload}"
        else:
            line = f"({t:.6f}) {iface} {name}#{payload}"
        out.append(line.lower() if relative and kind != 1 else line)
    text = ("\n".join(out) + "\n").encode()
    if path.suffix == ".gz":
        path.write_bytes(gzip.compress(text, 1))
    else:
        path.write_bytes(text)
    return path


def write_blf_plain(path: Path, frames: dict) -> Path:
    """A BLF as struct and zlib write it: CAN_MESSAGE objects (header v1, ns timestamps) in
    128 KiB zlib containers, data frames only, channel 1."""
    keep = frames["kind"] == 0
    t = frames["t"][keep] + START
    stream = can_message_objects(
        t, frames["id"][keep], frames["ext"][keep], frames["data"][keep, :8], np.minimum(frames["dlc"][keep], 8)
    )
    return write_blf_stream(path, stream, t.size, float(t[-1]), 128 * 1024 - (128 * 1024) % 48)


def can_message_objects(t, ident, extended, data, dlc) -> bytes:
    """BLF CAN_MESSAGE objects (header v1, channel 1, timestamps in ns from :data:`START`'s
    millisecond) of frames at Unix times ``t``, as one byte stream."""
    record = np.dtype(
        [
            ("sig", "S4"),
            ("hsize", "<u2"),
            ("hver", "<u2"),
            ("size", "<u4"),
            ("type", "<u4"),
            ("flags", "<u4"),
            ("client", "<u2"),
            ("over", "<u2"),
            ("ts", "<u8"),
            ("channel", "<u2"),
            ("mflags", "u1"),
            ("dlc", "u1"),
            ("id", "<u4"),
            ("data", "u1", (8,)),
        ]
    )
    objects = np.zeros(t.size, record)
    objects["sig"], objects["hsize"], objects["hver"], objects["size"], objects["type"] = b"LOBJ", 32, 1, 48, 1
    objects["flags"] = 2
    objects["ts"] = np.round((t - int(START * 1000) / 1000) * 1e9).astype(np.uint64)
    objects["channel"], objects["dlc"] = 1, dlc
    objects["id"] = (ident | np.where(extended, 0x80000000, 0)).astype(np.uint32)
    objects["data"] = data
    return objects.tobytes()


def write_blf_stream(path: Path, stream: bytes, objects: int, end_t: float, step: int = 128 * 1024) -> Path:
    """A BLF file around an object stream: the stream cut into zlib LOG_CONTAINERs of ``step``
    bytes (an object may continue in the next), and the LOGG header (start :data:`START`)."""
    with open(path, "wb") as out:
        out.write(b"\0" * 144)
        for at in range(0, len(stream), step):
            piece = stream[at : at + step]
            packed = zlib.compress(piece, 6)
            body = struct.pack("<H6xL4x", 2, len(piece)) + packed
            out.write(
                struct.pack("<4sHHLL", b"LOBJ", 16, 1, 16 + len(body), 10) + body + b"\0" * ((16 + len(body)) % 4)
            )
        size = out.tell()
        stamp = time.gmtime(START)
        system = (
            stamp.tm_year,
            stamp.tm_mon,
            (stamp.tm_wday + 1) % 7,
            stamp.tm_mday,
            stamp.tm_hour,
            stamp.tm_min,
            stamp.tm_sec,
            250,
        )
        end = time.gmtime(end_t)
        system_end = (
            end.tm_year,
            end.tm_mon,
            (end.tm_wday + 1) % 7,
            end.tm_mday,
            end.tm_hour,
            end.tm_min,
            end.tm_sec,
            0,
        )
        out.seek(0)
        out.write(
            struct.pack(
                "<4sLBBBBBBBBQQLL8H8H",
                b"LOGG",
                144,
                5,
                0,
                0,
                0,
                2,
                6,
                8,
                1,
                size,
                144 + len(stream),
                objects,
                0,
                *system,
                *system_end,
            )
        )
    return path


#: every generated layout: name → (file name, writer, traffic: ``None`` plain, else a key of
#: :data:`MIXES`); the ``-h1``/``-h2`` layouts are the held-out mixes
LAYOUTS = {
    "asc": {
        "pycan": ("pycan.asc", write_pycan, None),
        "pycan-mixed": ("pycan-mixed.asc", write_pycan, "tune"),
        "canoe": ("canoe.asc", write_asc_canoe, "tune"),
        "narrow": ("narrow.asc", write_asc_narrow, "tune"),
        "canoe-h1": ("canoe-h1.asc", write_asc_canoe, "h1"),
        "pycan-h2": ("pycan-h2.asc", write_pycan, "h2"),
    },
    "candump": {
        "pycan": ("pycan.log", write_pycan, None),
        "pycan-mixed": ("pycan-mixed.log", write_pycan, "tune"),
        "native": ("native.log", write_candump_native, "tune"),
        "relative-gz": ("relative.log.gz", lambda p, f: write_candump_native(p, f, relative=True), "tune"),
        "native-h1": ("native-h1.log", write_candump_native, "h1"),
        "pycan-h2": ("pycan-h2.log", write_pycan, "h2"),
    },
    "blf": {
        "pycan": ("pycan.blf", write_pycan, None),
        "pycan-mixed": ("pycan-mixed.blf", write_pycan, "tune"),
        "plain": ("plain.blf", write_blf_plain, "tune"),
        "pycan-h1": ("pycan-h1.blf", write_pycan, "h1"),
        "pycan-h2": ("pycan-h2.blf", write_pycan, "h2"),
    },
}


def traffic(frames: int, mix: str | None) -> dict[str, np.ndarray]:
    """The frames of a layout's traffic: plain (seed 1) or the mix ``mix`` of :data:`MIXES`."""
    if mix is None:
        return bus(frames)
    seed, chosen = MIXES[mix]
    return bus(frames, seed=seed, mixed=chosen)


def write_all(folder: Path, frames: int, formats=None, layouts=None) -> dict[tuple[str, str], Path]:
    """Every layout (or those named) of every format (or those named) in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    made: dict[str | None, dict] = {}  # each traffic generated once
    out = {}
    for fmt, entries in LAYOUTS.items():
        if formats and fmt not in formats:
            continue
        for name, (file_name, writer, mix) in entries.items():
            if layouts and name not in layouts:
                continue
            if mix not in made:
                made[mix] = traffic(frames, mix)
            out[fmt, name] = writer(folder / file_name, made[mix])
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--frames", type=int, default=1_000_000)
    args = parser.parse_args()
    for (fmt, name), path in write_all(args.out, args.frames).items():
        print(f"{fmt:8} {name:12} {path} {path.stat().st_size / 2**20:8.1f} MiB")
