"""The CAN traffic of the earlier benchmark (three mapped messages and eight other ids, all
defined in an extended copy of the sample database) and its BLF writer, which
``benchmarks/fleet.py`` builds its per-driver logs from. The CAN ingestion benchmark itself now
uses :mod:`can_logs`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from can_logs import START, can_message_objects, write_blf_stream  # beside this file

from mad_data.can.bits import pack, to_raw

REPO = Path(__file__).resolve().parents[1]
SAMPLE_DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"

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
    write_blf_stream(
        path, can_message_objects(t, ident, extended, data, 8), t.size, float(t[-1]), 128 * 1024 - (128 * 1024) % 48
    )
