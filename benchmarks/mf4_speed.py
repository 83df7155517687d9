"""MF4 speed (issue 25, point 1): asammdf's ``MDF.extract_bus_logging`` against mad-data's read +
decode of the same signals, per file, best of ``--repeat`` in one process (imports excluded on
both sides), wall and CPU time and their ratios, whether the decoded values are the same, and the
peak memory (VmHWM) of a fresh process doing only that read on either side.

Files: the real CANedge J1939 recording (../shared/data) and, per seed, ``--frames`` frames
written here on two CAN_DataFrame groups (CAN1 classic, CAN2 with wider payload slots): sorted
(asammdf's writer, one data group per channel group, DL lists), sorted with transposed-deflate DZ
blocks (asammdf's ``compression=2``), unsorted (both groups in one data group, records
interleaved, written by hand in DT blocks under a DL) and unsorted deflate DZ. Seed 1 with the
first mix is what the reader was tuned on; seed 2 with the second mix is held out.

    python benchmarks/mf4_speed.py [--repeat 5] [--frames 1000000] [--seeds 1 2] [--no-memory]
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data" / "can" / "css_j1939_mf4"
sys.path.insert(0, str(Path(__file__).resolve().parent))
EEC1, CCVS1 = 0x0CF004FE, 0x18FEF1FE  # the demo DBC's ids (without the extended flag)
#: per seed: shares of CAN2, EEC1 and CCVS1 frames and CAN2's payload slot
MIXES = {1: {"can2": 0.4, "eec1": 0.2, "ccvs1": 0.1, "fd": 12}, 2: {"can2": 0.25, "eec1": 0.1, "ccvs1": 0.3, "fd": 20}}


def timed(repeat, run):
    best = None
    for _ in range(repeat):
        cpu, wall = time.process_time(), time.perf_counter()
        result = run()
        entry = (time.perf_counter() - wall, time.process_time() - cpu, result)
        best = entry if best is None or entry[0] < best[0] else best
    return best


def asammdf_side(path: Path, dbc: Path):
    from asammdf import MDF

    mdf = MDF(str(path))
    out = mdf.extract_bus_logging({"CAN": [(str(dbc), 0)]})
    mdf.close()
    return out


def theirs(out, name: str) -> np.ndarray:
    """A signal's values over every bus asammdf extracted it from."""
    places = out.channels_db.get(name, ())
    parts = [out.get(name, group, index).samples.astype(float) for group, index in places]
    return np.concatenate(parts) if parts else np.zeros(0)


def ours(path: Path, dbc: Path, signals):
    from mad_data.can.database import load_database
    from mad_data.can.decode import decode, plan_signal
    from mad_data.can.readers import mf4

    database, _ = load_database(dbc)
    plans = [(database.get_message_by_name(m), plan_signal(database.get_message_by_name(m), s)) for m, s in signals]
    found = {}
    for chunk in mf4.iter_chunks(path):
        for message, plan in plans:
            rows = (chunk.can_id & 0x3FFFF00) == (message.frame_id & 0x3FFFF00)  # J1939: match on PGN
            values, ok = decode(chunk.data[rows], plan)
            found.setdefault(plan.name, []).append(values[ok])
    return {name: np.concatenate(parts) for name, parts in found.items()}


def write_sorted(path: Path, seed: int, frames: int, compression: int, mix: dict, fragment: int | None = None) -> Path:
    """``frames`` frames on two CAN_DataFrame groups (CAN1: classic 8-byte payloads; CAN2:
    ``mix["fd"]``-byte payload slots), written by asammdf (one data group each: sorted)."""
    from asammdf import MDF, Signal
    from asammdf.blocks.source_utils import Source

    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, frames / 2000, frames))
    bus = np.where(rng.random(frames) < mix["can2"], 2, 1)
    kind = rng.random(frames)
    ident = np.where(
        kind < mix["eec1"],
        EEC1,
        np.where(kind < mix["eec1"] + mix["ccvs1"], CCVS1, rng.integers(0, 0x1FFFFFFF, frames)),
    ).astype(np.uint32)
    standard = (kind >= mix["eec1"] + mix["ccvs1"]) & (rng.random(frames) < 0.3)
    ident[standard] &= 0x7FF
    mdf = MDF(version="4.11")
    if fragment:  # data blocks of at most this many bytes (asammdf's default: 4 MB), in a DL list
        mdf.configure(write_fragment_size=fragment)
    mdf.header.start_time = datetime(2024, 5, 1, tzinfo=timezone.utc)
    for number, width in ((1, 8), (2, mix["fd"])):
        rows = bus == number
        fields = [
            ("BusChannel", "u1"),
            ("ID", "<u4"),
            ("IDE", "u1"),
            ("DataLength", "u1"),
            ("DataBytes", "u1", (width,)),
        ]
        records = np.zeros(int(rows.sum()), [(f"CAN_DataFrame.{f[0]}", *f[1:]) for f in fields])
        records["CAN_DataFrame.BusChannel"] = number
        records["CAN_DataFrame.ID"] = ident[rows]
        records["CAN_DataFrame.IDE"] = ~standard[rows]
        records["CAN_DataFrame.DataLength"] = rng.integers(min(8, width), width + 1, records.size)
        payload = rng.integers(0, 256, (records.size, width), dtype=np.uint8)
        # the two signals' high bytes below 0xFA: asammdf drops J1939's "not available" values
        # (raw 0xFB00 and up, past the DBC's range), which the toolkit decodes like any value
        payload[:, 2] %= 0xFA
        payload[:, 4] %= 0xFA
        records["CAN_DataFrame.DataBytes"] = payload
        # extract_bus_logging reads only channel groups whose acquisition source is a CAN bus
        source = Source(f"CAN{number}", f"CAN{number}", "", Source.SOURCE_BUS, Source.BUS_TYPE_CAN)
        mdf.append(Signal(records, t[rows], name="CAN_DataFrame"), acq_name=f"CAN{number}", acq_source=source)
    mdf.save(path, overwrite=True, compression=compression)
    mdf.close()
    return _mark_bus_events(path)


def _links(data, at: int) -> tuple[int, ...]:
    return struct.unpack_from(f"<{struct.unpack_from('<Q', data, at + 16)[0]}Q", data, at + 24)


def _mark_bus_events(path: Path) -> Path:
    """Set the bus-event flag of every channel group, as a logger does: extract_bus_logging
    reads only such groups (asammdf's writer leaves it unset)."""
    data = bytearray(path.read_bytes())
    dg = _links(data, 64)[0]
    while dg:
        cg = _links(data, dg)[1]
        while cg:
            at = cg + 24 + 8 * len(_links(data, cg)) + 16
            struct.pack_into("<H", data, at, struct.unpack_from("<H", data, at)[0] | 2)
            cg = _links(data, cg)[0]
        dg = _links(data, dg)[0]
    path.write_bytes(bytes(data))
    return path


def write_unsorted(path: Path, seed: int, frames: int, compression: int, mix: dict, leaf: int = 4 << 20) -> Path:
    """The same frames in one unsorted data group: asammdf's sorted file (uncompressed) with its
    two channel groups moved into the first data group (record ids 1 and 2) and the records
    interleaved in time order into new DT (or, ``compression``, deflate DZ) blocks of ``leaf``
    bytes (records cut across them) listed by a DL block, written by hand at the file's end."""
    from mad_data.can.readers import mf4_data
    from mad_data.can.readers.mf4_layout import Blocks, bus_layout

    write_sorted(path, seed, frames, 0, mix)
    data = bytearray(path.read_bytes())
    layout = bus_layout(data, len(data))
    blocks = Blocks(data, len(data))
    links = lambda at: _links(data, at)  # noqa: E731
    dgs = [links(64)[0]]
    dgs.append(links(dgs[0])[0])
    cgs = [links(dg)[1] for dg in dgs]
    parts, times = [], []
    for rid, (group_data, cg) in enumerate(zip(layout.data_groups, cgs, strict=True), 1):
        group = group_data.groups[0]
        raw = b"".join(bytes(mf4_data.block_bytes(blocks, o, i)) for o, i in mf4_data.leaves(blocks, group_data.data))
        rows = np.frombuffer(raw, np.uint8).reshape(-1, group.record_bytes)
        times.append(rows[:, group.time.byte_offset : group.time.byte_offset + 8].copy().view("<f8")[:, 0])
        parts.append(np.hstack([np.full((rows.shape[0], 1), rid, np.uint8), rows]))
        struct.pack_into("<Q", data, cg + 24 + 8 * len(links(cg)), rid)  # the channel group's record id
    order = np.argsort(np.concatenate(times), kind="stable")
    sizes = np.concatenate([np.full(p.shape[0], p.shape[1]) for p in parts])[order]
    at = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    stream = np.zeros(int(sizes.sum()), np.uint8)
    first = 0
    place = np.empty(order.size, np.int64)
    place[order] = at
    for p in parts:
        where = place[first : first + p.shape[0]]
        stream[where[:, None] + np.arange(p.shape[1])] = p
        first += p.shape[0]
    leaves, offsets = [], []
    for start in range(0, stream.size, leaf):
        piece = stream[start : start + leaf].tobytes()
        data += bytes(-len(data) % 8)
        offsets.append(start)
        leaves.append(len(data))
        if compression:
            zipped = zlib.compress(piece)
            data += struct.pack(
                "<4sIQQ2sBBIQQ", b"##DZ", 0, 48 + len(zipped), 0, b"DT", 0, 0, 0, len(piece), len(zipped)
            )
            data += zipped
        else:
            data += struct.pack("<4sIQQ", b"##DT", 0, 24 + len(piece), 0) + piece
    data += bytes(-len(data) % 8)
    dl = len(data)
    count = len(leaves)
    data += struct.pack(
        f"<4sIQQ{count + 1}QB3xI{count}Q",
        b"##DL",
        0,
        24 + 8 * (count + 1) + 8 + 8 * count,
        count + 1,
        0,
        *leaves,
        0,
        count,
        *offsets,
    )
    first_dg = links(dgs[0])
    record_id_size_at = dgs[0] + 24 + 8 * len(first_dg)
    data[record_id_size_at] = 1
    struct.pack_into("<Q", data, dgs[0] + 24, links(dgs[1])[0])  # the first DG's next: past the second
    struct.pack_into("<Q", data, dgs[0] + 24 + 16, dl)  # its data: the new list
    struct.pack_into("<Q", data, cgs[0] + 24, cgs[1])  # its channel groups: both
    path.write_bytes(bytes(data))
    return path


PEAK = """
import sys
from pathlib import Path
sys.path.insert(0, {bench!r})
import mf4_speed as b
path, dbc = Path({path!r}), Path({dbc!r})
if {side!r} == "asammdf":
    b.asammdf_side(path, dbc)
else:
    b.ours(path, dbc, [("EEC1", "EngineSpeed"), ("CCVS1", "WheelBasedVehicleSpeed")])
print(next(l.split()[1] for l in open("/proc/self/status") if l.startswith("VmHWM")))
"""


def peak_mb(side: str, path: Path, dbc: Path) -> float:
    """VmHWM (MB) of a fresh process that imports both sides and reads ``path`` with one."""
    code = PEAK.format(bench=str(Path(__file__).resolve().parent), path=str(path), dbc=str(dbc), side=side)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--no-memory", action="store_true")
    args = parser.parse_args()
    dbc = SHARED / "CSS-Electronics-SAE-J1939-DEMO.dbc"
    if not dbc.exists():
        print(f"{dbc} is absent (see shared/data/README.md): the DBC is needed", file=sys.stderr)
        return 2
    signals = [("EEC1", "EngineSpeed"), ("CCVS1", "WheelBasedVehicleSpeed")]
    work = Path(tempfile.mkdtemp(prefix="mf4_speed_"))
    files = [("j1939 (real, unsorted, unfinished)", SHARED / "00000001.MF4")]
    for seed in args.seeds:
        mix = MIXES.get(seed, MIXES[2])
        for name, write, compression in (
            ("sorted", write_sorted, 0),
            ("sorted DZ", write_sorted, 2),
            ("unsorted", write_unsorted, 0),
            ("unsorted DZ", write_unsorted, 1),
        ):
            path = write(work / f"s{seed}_{name.replace(' ', '_')}.mf4", seed, args.frames, compression, mix)
            files.append((f"seed {seed} {name} ({args.frames:,})", path))
    print(f"best of {args.repeat}, one process; wall s (CPU s); peak MB of a fresh process reading the file")
    print(
        f"{'file':<40} {'asammdf':>16} {'mad-data':>16} {'ratio':>6} {'CPU ratio':>9} same "
        f"{'peak asammdf':>12} {'peak ours':>9}"
    )
    for name, path in files:
        a_wall, a_cpu, out = timed(args.repeat, lambda path=path: asammdf_side(path, dbc))
        o_wall, o_cpu, got = timed(args.repeat, lambda path=path: ours(path, dbc, signals))
        same = all(np.array_equal(np.sort(theirs(out, f"{m}.{s}")), np.sort(got[s])) for m, s in signals)
        peaks = (
            ("", "")
            if args.no_memory
            else (f"{peak_mb('asammdf', path, dbc):12.0f}", f"{peak_mb('ours', path, dbc):9.0f}")
        )
        print(
            f"{name:<40} {a_wall:7.4f} ({a_cpu:6.4f}) {o_wall:7.4f} ({o_cpu:6.4f}) {a_wall / o_wall:6.2f} "
            f"{a_cpu / o_cpu:9.2f} {'yes' if same else 'NO ':<4} {peaks[0]} {peaks[1]}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
