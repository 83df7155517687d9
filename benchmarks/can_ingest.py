"""CAN ingestion benchmark: python-can ``LogReader`` + cantools against mad-data, same files, one run.

Logs come from :mod:`can_logs` (python-can's own writers and plain f-string writers, none of
them the toolkit's): ASC, candump and BLF in several layouts, 1,000,000 frames each by default,
plus the two real recordings in ../shared/data/can/ (a panda CSV and an MF4). Per log, in this
process, best of ``--repeat`` (imports and the DBC load excluded on both sides):

- baseline: python-can ``LogReader`` and cantools ``decode_message`` for every frame (the panda
  CSV, which python-can cannot read, through ``csv.reader``);
- mad-data: ``ingest_log`` (read, decode the mapped signals, resample to 10 Hz);
- the hardware limit: the numpy newline scan of the (inflated) text, or inflating every BLF
  container with zlib (ISA-L's figures, one thread and two, beside it);
- the peak memory (VmHWM) of a fresh process that ingests the log;
- beside the wall times, the CPU time of mad-data and the ratio of CPU times (a shared machine's
  load slows the numpy passes, bound by memory, more than the baseline's interpreter loop).

The mixed layouts come in two kinds: those of the mix the readers were tuned on (seed 2) and
the held-out ones (``-h1``, ``-h2``: other seeds, channel counts, FD and error shares); the run
ends with the smallest ratio of each kind per format, wall and CPU.

``--check`` also ingests each log through the reference path (``can.reader = "python-can"``),
compares telemetry and report counts, and exits 1 if they differ or a target is missed (issue
25): the plain ``pycan`` layouts >= 30x, every mixed layout >= 20x, BLF's plain layout within
1.5x of zlib's inflate time.

    python benchmarks/can_ingest.py [--frames 1000000] [--logs DIR] [--only asc,blf] [--check]
"""

from __future__ import annotations

import argparse
import csv
import gzip
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import can_logs  # noqa: E402  (the benchmark's own generator, beside this file)
from can_traffic import START, TRAFFIC, benchmark_dbc, frames, write_blf  # noqa: E402, F401  (fleet.py's)

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data" / "can"
SAMPLE_DBC = REPO / "mad_data" / "sample" / "vehicle.dbc"
SAMPLE_CHANNELS = {
    "speed_mps": {"signal": "VEHICLE_SPEED.SPEED"},
    "throttle_pct": {"signal": "PEDALS.THROTTLE"},
    "brake_pct": {"signal": "PEDALS.BRAKE"},
    "steering_deg": {"signal": "STEERING.STEER_ANGLE"},
}
#: the real recordings: (format, name, log, database, channel map)
REAL = [
    (
        "csv",
        "rav4 (real)",
        SHARED / "verifiedcan_rav4_2019" / "2020-02-03-14-31-11-510096__CAN_Message_.csv",
        SHARED / "verifiedcan_rav4_2019" / "toyota_rav4_2019.dbc",
        {
            "speed_mps": {"signal": "SPEED.SPEED"},
            "throttle_pct": {"signal": "GAS_PEDAL.GAS_PEDAL", "unit": "fraction"},
            "brake_pct": {"signal": "BRAKE_MODULE.BRAKE_PRESSED", "unit": "switch"},
            "steering_deg": {"signal": "STEER_ANGLE_SENSOR.STEER_ANGLE"},
        },
    ),
    (
        "mf4",
        "j1939 (real)",
        SHARED / "css_j1939_mf4" / "00000001.MF4",
        SHARED / "css_j1939_mf4" / "CSS-Electronics-SAE-J1939-DEMO.dbc",
        {
            "speed_mps": {"signal": "CCVS1.WheelBasedVehicleSpeed"},
            "throttle_pct": {"signal": "EEC1.EngineSpeed", "unit": "%"},
        },
    ),
]
#: issue 25's targets: minimum ratio over LogReader + cantools on the plain pycan layouts, and
#: on every mixed layout (tuning and held-out mixes alike)
TARGETS = {"asc": 30.0, "candump": 30.0, "blf": 30.0}
MIXED_TARGET = 20.0
#: BLF ingest within this factor of inflating its containers
BLF_LIMIT_FACTOR = 1.5


def best(repeat: int, run):
    """``(seconds, result)``: the fastest of ``repeat`` calls of ``run() -> (seconds, result)``."""
    runs = [run() for _ in range(repeat)]
    return min(runs, key=lambda r: r[0])


def timed(repeat: int, run) -> tuple[float, float, object]:
    """``(wall seconds, CPU seconds, result)`` of the fastest of ``repeat`` calls of ``run()``
    (CPU time is this process's, all threads: what a shared machine's load changes least)."""
    runs = []
    for _ in range(repeat):
        cpu = time.process_time()
        wall, result = run()
        runs.append((wall, time.process_time() - cpu, result))
    return min(runs, key=lambda r: r[0])


def baseline(path: Path, dbc: Path) -> tuple[float, int]:
    """The obvious loop: every frame of ``LogReader`` through cantools ``decode_message``."""
    import can

    from mad_data.can.database import load_database

    db, _ = load_database(dbc)  # cantools, with the harmless defects of real DBCs set aside
    if path.suffix.lower() == ".csv":  # the panda layout, which python-can has no reader for
        started = time.perf_counter()
        decoded = 0
        with open(path, newline="") as handle:
            for row in csv.DictReader(handle):
                try:
                    db.decode_message(int(row["MessageID"]), bytes.fromhex(row["Message"]))
                except KeyError:
                    continue
                decoded += 1
        return time.perf_counter() - started, decoded
    started = time.perf_counter()
    decoded = 0
    for message in can.LogReader(str(path)):
        try:
            db.decode_message(message.arbitration_id, message.data)
        except KeyError:
            continue
        decoded += 1
    return time.perf_counter() - started, decoded


def _section(channels: dict, reader: str = "fast"):
    from mad_data.core.config import CanSection

    return CanSection(database="x", reader=reader, channels=channels)


def ingest(path: Path, dbc: Path, channels: dict, reader: str = "fast"):
    """``(seconds, (table, report))`` of ``ingest_log`` (the database loaded before the clock)."""
    from mad_data.can.database import load_database
    from mad_data.can.ingest import ingest_log, map_channels
    from mad_data.core.config import ResampleSection

    database, _ = load_database(dbc)
    can = _section(channels, reader)
    mapped = map_channels(database, can, dbc)
    started = time.perf_counter()
    result = ingest_log("BENCH", path, path.name, database, mapped, can, ResampleSection())
    return time.perf_counter() - started, result


def text_bytes(path: Path) -> tuple[bytes, float]:
    """The text of a log and the time to inflate it (0 for a plain file)."""
    raw = path.read_bytes()
    if path.suffix != ".gz":
        return raw, 0.0
    started = time.perf_counter()
    text = gzip.decompress(raw)
    return text, time.perf_counter() - started


def newline_scan(path: Path, repeat: int) -> float:
    """What reading the text costs at the least: inflating it (``.gz``) and numpy finding its
    newlines, the data already in memory."""
    text, inflate = text_bytes(path)

    def scan():
        started = time.perf_counter()
        np.flatnonzero(np.frombuffer(text, np.uint8) == 10)
        return time.perf_counter() - started, None

    return inflate + best(repeat, scan)[0]


def blf_containers(path: Path) -> list[bytes]:
    """The compressed payloads of a BLF's LOG_CONTAINER objects (walked with struct)."""
    data = path.read_bytes()
    at = struct.unpack_from("<L", data, 4)[0]
    payloads = []
    while at + 16 <= len(data):
        signature, _, _, size, kind = struct.unpack_from("<4sHHLL", data, at)
        if signature != b"LOBJ":
            break
        if kind == 10 and struct.unpack_from("<H", data, at + 16)[0] == 2:
            payloads.append(data[at + 32 : at + size])
        at += size + size % 4
    return payloads


def inflate_time(path: Path, repeat: int, library=zlib, threads: int = 1) -> float:
    """Seconds to inflate every container of a BLF with ``library`` on ``threads`` threads."""
    payloads = blf_containers(path)

    def run():
        started = time.perf_counter()
        if threads == 1:
            for payload in payloads:
                library.decompress(payload)
        else:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(library.decompress, payloads, chunksize=16))
        return time.perf_counter() - started, None

    return best(repeat, run)[0]


def blf_limits(path: Path, repeat: int) -> tuple[float, str]:
    """``(zlib inflate seconds, description)``: the BLF's limit, with ISA-L's one- and two-thread
    figures beside it."""
    limit = inflate_time(path, repeat)
    text = f"zlib inflate {limit:.3f} s"
    try:
        from isal import isal_zlib
    except ImportError:  # pragma: no cover
        return limit, text
    one, two = inflate_time(path, repeat, isal_zlib), inflate_time(path, repeat, isal_zlib, 2)
    return limit, text + f"; ISA-L {one:.3f} s, on 2 threads {two:.3f} s"


def peak_memory(path: Path, dbc: Path, channels: dict) -> float:
    """Peak resident memory (MiB) of a fresh process that ingests ``path`` (``VmHWM``, which
    starts afresh with the new program)."""
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import can_ingest; "
        f"from pathlib import Path; can_ingest.ingest(Path({str(path)!r}), Path({str(dbc)!r}), {channels!r}); "
        "print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return int(out.split()[-1]) / 1024


def same_as_reference(path: Path, dbc: Path, channels: dict, table, report) -> str:
    """``yes``, ``NO (…)`` or ``n/a (…)``: telemetry and report counts against the reference path."""
    if path.suffix.lower() == ".csv":
        return "n/a (python-can cannot read the panda CSV; tests/test_real_logs.py checks it)"
    if path.suffix.lower() == ".mf4":
        return "n/a (J1939 ids match by PGN, the reference path matches exact ids; tests/test_real_logs.py checks it)"
    _, (expected, reference) = ingest(path, dbc, channels, reader="python-can")
    if not expected.equals(table):
        return "NO (telemetry differs)"
    fields = ("frames_read", "frames_decoded", "unknown_ids", "samples", "start_unix_s", "duration_s")
    differ = [name for name in fields if getattr(report, name) != getattr(reference, name)]
    return f"NO ({', '.join(differ)} differ)" if differ else "yes"


def mix_of(fmt: str, name: str) -> str | None:
    """The traffic of a generated layout (``None``: plain, ``"tune"``, ``"h1"``, …); ``"real"``
    for the recordings."""
    entry = can_logs.LAYOUTS.get(fmt, {}).get(name)
    return entry[2] if entry else "real"


def logs(
    folder: Path, count: int, only: set[str] | None, layouts: set[str] | None = None
) -> list[tuple[str, str, Path, Path, dict]]:
    """The generated logs (written once into ``folder``, reused when there) and the real ones."""
    out = []
    for fmt, table in can_logs.LAYOUTS.items():
        if only and fmt not in only:
            continue
        chosen = {name: entry for name, entry in table.items() if not layouts or name in layouts}
        missing = [name for name, (file_name, _, _) in chosen.items() if not (folder / file_name).exists()]
        if missing:
            can_logs.write_all(folder, count, formats={fmt}, layouts=set(missing))
        for name, (file_name, _, _) in chosen.items():
            out.append((fmt, name, folder / file_name, SAMPLE_DBC, SAMPLE_CHANNELS))
    for fmt, name, log, dbc, channels in REAL:
        if log.exists() and (not only or fmt in only) and (not layouts or "real" in layouts):
            out.append((fmt, name, log, dbc, channels))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--logs", type=Path, help="write the logs here and reuse them on the next run")
    parser.add_argument("--only", help="formats, comma-separated (asc, candump, blf, csv, mf4)")
    parser.add_argument("--layouts", help="generated layouts, comma-separated (pycan, …; real: the recordings)")
    parser.add_argument("--repeat", type=int, default=2, help="time each side this many times, keep the best")
    parser.add_argument("--check", action="store_true", help="compare with the reference path; exit 1 on a miss")
    parser.add_argument("--no-memory", action="store_true", help="skip the fresh-process peak memory")
    args = parser.parse_args()
    folder = args.logs or Path(tempfile.mkdtemp(prefix="mad-data-bench-"))
    only = set(args.only.split(",")) if args.only else None
    entries = logs(folder, args.frames, only, set(args.layouts.split(",")) if args.layouts else None)
    print(
        f"python {sys.version.split()[0]}; best of {args.repeat}; in-process, imports and database load excluded; "
        f"generated logs: {args.frames:,} frames in {folder}"
    )
    header = (
        f"{'format':<8} {'layout':<13} {'frames':>9} {'MiB':>6} {'LogReader':>9} {'mad-data':>8} {'ratio':>6} "
        f"{'Mframes/s':>9} {'MB/s':>6} {'limit':>7} {'x limit':>7} {'peak MiB':>8} {'CPU':>7} {'CPU ratio':>7}"
    )
    print(header + ("  same telemetry as the reference" if args.check else ""))
    failures = []
    ratios: dict[tuple[str, str], list[tuple[float, float]]] = {}  # (format, kind) → (wall, CPU) ratios
    for fmt, name, path, dbc, channels in entries:
        base_s, base_cpu, _ = timed(args.repeat, lambda path=path, dbc=dbc: baseline(path, dbc))
        ours_s, ours_cpu, (table, report) = timed(
            args.repeat, lambda path=path, dbc=dbc, channels=channels: ingest(path, dbc, channels)
        )
        if fmt == "blf":
            limit, limit_text = blf_limits(path, args.repeat)
        elif fmt == "mf4":
            limit, limit_text = float("nan"), "n/a (asammdf)"
        else:
            limit = newline_scan(path, args.repeat)
            limit_text = f"newline scan {limit:.3f} s" + (" incl. gunzip" if path.suffix == ".gz" else "")
        size = path.stat().st_size
        rss = float("nan") if args.no_memory else peak_memory(path, dbc, channels)
        ratio = base_s / ours_s
        line = (
            f"{fmt:<8} {name:<13} {report.frames_read:>9,} {size / 2**20:>6.1f} {base_s:>8.2f}s {ours_s:>7.3f}s "
            f"{ratio:>5.1f}x {report.frames_read / ours_s / 1e6:>9.2f} {size / ours_s / 1e6:>6.0f} "
            f"{limit:>6.3f}s {ours_s / limit:>6.1f}x {rss:>8.0f} {ours_cpu:>6.3f}s {base_cpu / ours_cpu:>6.1f}x"
        )
        if args.check:
            same = same_as_reference(path, dbc, channels, table, report)
            line += "  " + same
            if same.startswith("NO"):
                failures.append(f"{fmt} {name}: {same}")
            if name == "pycan" and ratio < TARGETS[fmt]:
                failures.append(f"{fmt} {name}: {ratio:.1f}x, target {TARGETS[fmt]:g}x")
            if mix_of(fmt, name) in can_logs.MIXES and ratio < MIXED_TARGET:
                failures.append(f"{fmt} {name}: {ratio:.1f}x, target {MIXED_TARGET:g}x")
            if name == "pycan" and fmt == "blf" and ours_s > BLF_LIMIT_FACTOR * limit:
                failures.append(f"blf {name}: {ours_s / limit:.2f}x zlib's inflate time, target {BLF_LIMIT_FACTOR}x")
        print(line + f"   [limit: {limit_text}]", flush=True)
        kind = {None: "plain", "tune": "tuning mix", "real": "real"}.get(mix_of(fmt, name), "held-out mixes")
        ratios.setdefault((fmt, kind), []).append((ratio, base_cpu / ours_cpu))
    for (fmt, kind), found in sorted(ratios.items()):
        wall, cpu = min(r[0] for r in found), min(r[1] for r in found)
        print(f"smallest ratio, {fmt} {kind} ({len(found)} logs): wall {wall:.1f}x, CPU {cpu:.1f}x")
    if args.check:
        print("check: " + ("all targets met, telemetry equal" if not failures else "; ".join(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
