"""CAN ingestion benchmark: the obvious loop against mad-data, on the same files, in one run.

Writes a log of N frames (default 1,000,000) in BLF, ASC and candump: the sample vehicle's four
mapped messages (steering 25 Hz, speed and pedals 10 Hz) plus unrelated traffic on other ids.
Then, per format, times

- baseline: python-can ``LogReader`` + cantools ``decode_message`` for every frame;
- mad-data: ``ingest_log`` (read, decode the mapped signals, resample to 10 Hz);

and prints frames per second and the ratio (each side timed ``--repeat`` times, best kept). Finally it writes a 10,000,000-frame BLF and reports
the peak memory (max RSS) of a fresh process that ingests it.

    python benchmarks/can_ingest.py [--frames 1000000] [--big-frames 10000000] [--keep DIR]
"""

from __future__ import annotations

import argparse
import gzip
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from mad_data.can.bits import pack, to_raw

REPO = Path(__file__).resolve().parents[1]
SAMPLE_DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"
START = 1717405200.25

#: the rest of the bus, defined in the benchmark's database as a manufacturer's DBC defines
#: (nearly) every id on the bus: the obvious loop decodes every frame, as it would on a real car
EXTRA_MESSAGES = """
BO_ 1009 BODY_STATUS: 8 BCM
 SG_ DOORS : 0|8@1+ (1,0) [0|255] "" CLUSTER
 SG_ LIGHTS : 8|8@1+ (1,0) [0|255] "" CLUSTER
 SG_ BODY_COUNTER : 16|16@1+ (1,0) [0|65535] "" CLUSTER

BO_ 288 WHEEL_SPEEDS: 8 ABS
 SG_ WHEEL_FL : 7|16@0+ (0.01,0) [0|250] "km/h" CLUSTER
 SG_ WHEEL_FR : 23|16@0+ (0.01,0) [0|250] "km/h" CLUSTER
 SG_ WHEEL_RL : 39|16@0+ (0.01,0) [0|250] "km/h" CLUSTER
 SG_ WHEEL_RR : 55|16@0+ (0.01,0) [0|250] "km/h" CLUSTER

BO_ 304 YAW_RATE: 8 ABS
 SG_ YAW : 0|16@1- (0.01,0) [-327|327] "deg/s" CLUSTER
 SG_ LAT_ACCEL : 16|16@1- (0.001,0) [-32|32] "m/s^2" CLUSTER

BO_ 320 TRANSMISSION: 8 ECM
 SG_ TURBINE_RPM : 0|16@1+ (0.25,0) [0|16000] "rpm" CLUSTER
 SG_ OIL_TEMP : 16|8@1+ (1,-40) [-40|215] "degC" CLUSTER

BO_ 2566844672 TRAILER: 8 BCM
 SG_ TRAILER_STATE : 0|16@1+ (1,0) [0|65535] "" CLUSTER

BO_ 2565866496 ENGINE_J1939: 8 ECM
 SG_ ENGINE_TORQUE : 16|8@1+ (1,-125) [-125|125] "%" CLUSTER
 SG_ ENGINE_SPEED_J : 24|16@1+ (0.125,0) [0|8031] "rpm" CLUSTER
"""


def benchmark_dbc(folder: Path) -> Path:
    text = SAMPLE_DBC.read_text()
    cut = text.index("CM_ ")
    path = folder / "bench.dbc"
    path.write_text(text[:cut] + EXTRA_MESSAGES + "\n\n" + text[cut:])
    return path


DBC = SAMPLE_DBC  # replaced in main() by the benchmark database

#: (id, frames per second, extended); the first three are mapped, the rest are traffic
TRAFFIC = [
    (0x025, 25, False),
    (0x0B4, 10, False),
    (0x2C1, 10, False),
    (0x1A0, 10, False),
    (0x3F1, 5, False),
    (0x120, 50, False),
    (0x130, 50, False),
    (0x140, 20, False),
    (0x3E1, 1, False),
    (0x18FEF100, 10, True),
    (0x18F00400, 20, True),
]


def frames(count: int, seed: int = 1):
    """``count`` frames, time-sorted, with realistic values in the mapped messages."""
    rng = np.random.default_rng(seed)
    rate = sum(r for _, r, _ in TRAFFIC)
    duration = count / rate
    ids, times, ext = [], [], []
    for frame_id, hz, extended in TRAFFIC:
        n = int(np.ceil(duration * hz)) + 1
        times.append(rng.uniform(0, 1 / hz) + np.arange(n) / hz)
        ids.append(np.full(n, frame_id, np.uint32))
        ext.append(np.full(n, extended))
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")[:count]
    t, ident, extended = t[order], np.concatenate(ids)[order], np.concatenate(ext)[order]
    data = rng.integers(0, 256, size=(t.size, 8), dtype=np.uint8)
    speed = np.abs(np.sin(t / 60)) * 50  # km/h
    for frame_id, fields in {
        0x0B4: [(to_raw(speed, 0.01, 0, 16, False), 7, 16, True)],
        0x2C1: [
            (to_raw(np.abs(np.sin(t / 7)) * 40, 0.1, 0, 10, False), 0, 10, False),
            (to_raw(np.abs(np.cos(t / 9)) * 30, 0.1, 0, 10, False), 16, 10, False),
        ],
        0x025: [(to_raw(np.sin(t / 5) * 300, 0.1, 0, 16, True), 7, 16, True)],
    }.items():
        rows = ident == frame_id
        data[rows] = pack([(raw[rows], start, length, big) for raw, start, length, big in fields], int(rows.sum()))
    cluster = ident == 0x3E1  # multiplexed: only the pages the DBC defines
    data[cluster, 0] = (data[cluster, 0] & 0xFC) | (np.arange(int(cluster.sum())) % 3).astype(np.uint8)
    return np.round((START + t) * 1e6) / 1e6, ident, extended, data


def write_blf(path: Path, t, ident, extended, data) -> None:
    """A BLF of CAN_MESSAGE objects (header v1, ns timestamps) in zlib containers."""
    n = t.size
    start_ms = int(START * 1000) / 1000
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
    objects = np.zeros(n, record)
    objects["sig"], objects["hsize"], objects["hver"], objects["size"], objects["type"] = b"LOBJ", 32, 1, 48, 1
    objects["flags"] = 2
    objects["ts"] = np.round((t - start_ms) * 1e9).astype(np.uint64)
    objects["channel"], objects["dlc"] = 1, 8
    objects["id"] = ident | np.where(extended, 0x80000000, 0).astype(np.uint32)
    objects["data"] = data
    stream = objects.tobytes()
    with open(path, "wb") as out:
        out.write(b"\0" * 144)
        step = 128 * 1024 - (128 * 1024) % 48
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
        end = time.gmtime(float(t[-1]))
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
                n,
                0,
                *system,
                *system_end,
            )
        )


def write_asc(path: Path, t, ident, extended, data) -> None:
    hexed = [" ".join(f"{b:02X}" for b in row) for row in data.tolist()]
    relative = (t - 1717405200.25).tolist()
    lines = [
        "date Mon Jun 03 09:00:00.250 am 2024",
        "base hex  timestamps absolute",
        "internal events logged",
        "Begin Triggerblock Mon Jun 03 09:00:00.250 am 2024",
        "   0.000000 Start of measurement",
    ]
    for rel, frame_id, ext, payload in zip(relative, ident.tolist(), extended.tolist(), hexed):
        name = f"{frame_id:X}x" if ext else f"{frame_id:X}"
        lines.append(f"{rel:11.6f} 1  {name:<15} Rx   d 8 {payload}")
    lines.append("End TriggerBlock")
    path.write_text("\n".join(lines) + "\n")


def write_candump(path: Path, t, ident, extended, data) -> None:
    hexed = [bytes(row).hex().upper() for row in data]
    with gzip.open(path, "wt", compresslevel=1) as out:
        for stamp, frame_id, ext, payload in zip(t.tolist(), ident.tolist(), extended.tolist(), hexed):
            out.write(
                f"({stamp:.6f}) can0 {frame_id:08X}#{payload}\n"
                if ext
                else f"({stamp:.6f}) can0 {frame_id:03X}#{payload}\n"
            )


def baseline(path: Path) -> tuple[float, int]:
    import can
    import cantools

    db = cantools.database.load_file(str(DBC))
    started = time.perf_counter()
    decoded = 0
    for message in can.LogReader(str(path)):
        try:
            db.decode_message(message.arbitration_id, message.data)
        except KeyError:
            continue
        decoded += 1
    return time.perf_counter() - started, decoded


def ours(path: Path):
    from mad_data.can.database import load_database
    from mad_data.can.ingest import ingest_log, map_channels
    from mad_data.core.config import CanSection, ResampleSection

    can = CanSection(
        database="x",
        channels={
            "speed_mps": {"signal": "VEHICLE_SPEED.SPEED"},
            "throttle_pct": {"signal": "PEDALS.THROTTLE"},
            "brake_pct": {"signal": "PEDALS.BRAKE"},
            "steering_deg": {"signal": "STEERING.STEER_ANGLE"},
        },
    )
    database, _ = load_database(DBC)
    mapped = map_channels(database, can, DBC)
    started = time.perf_counter()
    table, report = ingest_log("BENCH", path, path.name, database, mapped, can, ResampleSection())
    return time.perf_counter() - started, table, report


def reference_table(path: Path):
    from mad_data.can.database import load_database
    from mad_data.can.ingest import ingest_log, map_channels
    from mad_data.core.config import CanSection, ResampleSection

    can = CanSection(
        database="x",
        reader="python-can",
        channels={
            "speed_mps": {"signal": "VEHICLE_SPEED.SPEED"},
            "throttle_pct": {"signal": "PEDALS.THROTTLE"},
            "brake_pct": {"signal": "PEDALS.BRAKE"},
            "steering_deg": {"signal": "STEERING.STEER_ANGLE"},
        },
    )
    database, _ = load_database(DBC)
    return ingest_log("BENCH", path, path.name, database, map_channels(database, can, DBC), can, ResampleSection())[0]


def peak_memory(path: Path, database: Path) -> float:
    """Peak resident memory (MiB) of a fresh process that ingests ``path``.

    Read from ``VmHWM`` in /proc/self/status, which starts afresh with the new program; the
    process's ``ru_maxrss`` would still count the pages of the (large) parent it was forked from."""
    code = (
        "import sys; sys.path.insert(0, %r); import can_ingest; from pathlib import Path; "
        "can_ingest.DBC = Path(%r); seconds, table, report = can_ingest.ours(Path(%r)); "
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]; "
        "print(seconds, report.frames_read, hwm)"
    ) % (str(Path(__file__).parent), str(database), str(path))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1]), int(out[2]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--big-frames", type=int, default=10_000_000)
    parser.add_argument("--keep", type=Path, help="keep the generated logs here")
    parser.add_argument("--check", action="store_true", help="also check both paths give the same telemetry")
    parser.add_argument(
        "--repeat",
        type=int,
        default=2,
        help="time each side this many times and keep the best (the machine is shared; default 2)",
    )
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="mad-data-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    global DBC
    DBC = benchmark_dbc(folder)
    t, ident, extended, data = frames(args.frames)
    logs = {"blf": folder / "bench.blf", "asc": folder / "bench.asc", "candump": folder / "bench.log.gz"}
    write_blf(logs["blf"], t, ident, extended, data)
    write_asc(logs["asc"], t, ident, extended, data)
    write_candump(logs["candump"], t, ident, extended, data)
    print(
        f"{args.frames:,} frames, {len(TRAFFIC)} ids (3 mapped messages, 4 channels); python {sys.version.split()[0]}; "
        f"best of {args.repeat} for both sides"
    )
    print(f"{'format':<8} {'baseline fps':>14} {'mad-data fps':>14} {'ratio':>7}")
    for name, path in logs.items():
        base_s = min(baseline(path)[0] for _ in range(args.repeat))
        runs = [ours(path) for _ in range(args.repeat)]
        our_s = min(r[0] for r in runs)
        _, table, report = runs[0]
        assert report.frames_read == args.frames, (report.frames_read, args.frames)
        line = f"{name:<8} {args.frames / base_s:>14,.0f} {args.frames / our_s:>14,.0f} {base_s / our_s:>6.1f}x"
        if args.check:
            same = reference_table(path).equals(table)
            line += "  same telemetry as LogReader+cantools: " + ("yes" if same else "NO")
        print(line, flush=True)
    if args.big_frames:
        big = folder / "big.blf"
        t, ident, extended, data = frames(args.big_frames, seed=2)
        write_blf(big, t, ident, extended, data)
        del t, ident, extended, data
        seconds, count, rss = peak_memory(big, DBC)
        print(
            f"{count:,}-frame BLF ({big.stat().st_size / 2**20:,.0f} MiB): {count / seconds:,.0f} fps, "
            f"peak memory {rss:,.0f} MiB (target < 1024)"
        )
    if not args.keep:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
