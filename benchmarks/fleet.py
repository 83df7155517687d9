"""Fleet benchmark: CAN ingestion of a synthetic fleet, locally and on Dask.

Generates a study on the fly (default 200 drivers x 20 minutes of BLF at 600 frames/s; the real
RAV4 recording in ../shared/data runs at about 593 frames/s over 176 ids): a roster, a
mad-data.toml and one log per driver, written with the BLF writer of ``can_ingest.py``. Every
log carries the benchmark vehicle's traffic (``can_ingest.frames``: the three mapped messages
and eight other ids, 211 frames/s) plus filler ids up to ``--bus-load``. Then it times the
ingest level of the build (``run_build`` with the ``ingest/<driver>`` stages) three ways:

- local executor, 1 worker (in the calling process, as ``--jobs 1``);
- local executor, ``--workers`` processes;
- Dask executor, a LocalCluster of ``--workers`` worker processes (cluster start timed apart);

and prints frames per second, scaling efficiency (speedup / workers, against 1 local worker),
peak memory per worker (VmHWM of each worker process, read inside the worker at the end of each
of its tasks; forked local workers also count the pages they share with the benchmark process,
whose size is printed), checks that the three output folders are the same build, and
extrapolates to a 64-worker cluster (stated as an extrapolation).

    python benchmarks/fleet.py [--drivers 200] [--minutes 20] [--bus-load 600] [--workers 2] [--keep DIR]
    python benchmarks/fleet.py --drivers 20 --minutes 5        # a quick run
    python benchmarks/fleet.py --evaluate-runs 10000 --dask-runs 100000   # the evaluator instead

With ``--evaluate-runs`` the benchmark is the evaluator's (``benchmarks/fleet_evaluate.py``):
that many framework-format runs scored with ``mad-data evaluate --jobs --workers`` against a
pandas reference of the same metrics, then ``--dask-runs`` of them on a Dask LocalCluster.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from can_ingest import START, TRAFFIC, benchmark_dbc, frames, write_blf  # noqa: E402

from mad_data.engine.diff import diff_outputs  # noqa: E402
from mad_data.engine.executor import DaskExecutor, LocalExecutor, run_all  # noqa: E402
from mad_data.engine.runner import run_build  # noqa: E402
from mad_data.study_plan.plan import plan, stage_ingest  # noqa: E402

BASE_RATE = sum(hz for _, hz, _ in TRAFFIC)  # frames/s of can_ingest's traffic
FILLER_FIRST_ID = 0x600  # free in the benchmark database: the filler is counted as unknown ids
FILLER_HZ = 10.0  # about the rate of each filler id

CONFIG = """[study]
name = "synthetic fleet (benchmarks/fleet.py)"
drivers = "drivers.csv"

[can]
database = "can/bench.dbc"

[can.channels.speed_mps]
signal = "VEHICLE_SPEED.SPEED"
[can.channels.throttle_pct]
signal = "PEDALS.THROTTLE"
[can.channels.brake_pct]
signal = "PEDALS.BRAKE"
[can.channels.steering_deg]
signal = "STEERING.STEER_ANGLE"
"""


# -- the fleet ---------------------------------------------------------------------------------------


def driver_id(index: int, drivers: int) -> str:
    return f"F{index + 1:0{max(3, len(str(drivers)))}d}"


def filler(seconds: float, rate: float, seed: int):
    """``rate`` frames/s of other ids for ``seconds``: periodic ids with a random phase, each
    payload a fixed pattern with a rolling counter and one slowly changing value (as real ECU
    traffic, which is what makes real logs compress)."""
    if rate <= 0:
        return np.zeros(0), np.zeros(0, np.uint32), np.zeros(0, bool), np.zeros((0, 8), np.uint8)
    rng = np.random.default_rng([seed, 7])
    count = max(1, int(round(rate / FILLER_HZ)))
    hz = rate / count
    times, ids, data = [], [], []
    for k in range(count):
        n = int(seconds * hz)
        t = rng.uniform(0, 1 / hz) + np.arange(n) / hz
        payload = np.tile(rng.integers(0, 256, 8, dtype=np.uint8), (n, 1))
        payload[:, 0] = np.arange(n) % 256
        payload[:, 1] = (np.sin(t / (5 + k)) * 100 + 128).astype(np.uint8)
        times.append(t)
        ids.append(np.full(n, FILLER_FIRST_ID + k, np.uint32))
        data.append(payload)
    return (
        np.round((START + np.concatenate(times)) * 1e6) / 1e6,
        np.concatenate(ids),
        np.zeros(sum(len(t) for t in times), bool),
        np.concatenate(data),
    )


def write_driver_log(index: int, path: str, minutes: float, bus_load: float) -> tuple[int, int]:
    """One driver's BLF; returns (frames, bytes)."""
    seconds = minutes * 60
    base = frames(int(seconds * BASE_RATE), seed=index + 1)
    extra = filler(seconds, bus_load - BASE_RATE, index + 1)
    t = np.concatenate([base[0], extra[0]])
    order = np.argsort(t, kind="stable")
    columns = [t[order]] + [np.concatenate([a, b])[order] for a, b in zip(base[1:], extra[1:], strict=True)]
    write_blf(Path(path), *columns)
    return int(t.size), Path(path).stat().st_size


def make_fleet(raw: Path, drivers: int, minutes: float, bus_load: float, jobs: int) -> tuple[int, int]:
    (raw / "can").mkdir(parents=True)
    benchmark_dbc(raw / "can")
    (raw / "mad-data.toml").write_text(CONFIG)
    ids = [driver_id(i, drivers) for i in range(drivers)]
    groups = ("ordinary", "professional")
    (raw / "drivers.csv").write_text(
        "driver_id,group,can_log\n" + "".join(f"{d},{groups[i % 3 == 2]},can/{d}.blf\n" for i, d in enumerate(ids))
    )
    written = run_all(
        write_driver_log, [(i, str(raw / "can" / f"{d}.blf"), minutes, bus_load) for i, d in enumerate(ids)], jobs=jobs
    )
    return sum(n for n, _ in written), sum(b for _, b in written)


# -- measuring inside the workers ----------------------------------------------------------------------


def peak_kib() -> int:
    """This process's peak resident memory (KiB): VmHWM, or ru_maxrss where /proc is absent."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM"):
                    return int(line.split()[1])
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def current_kib() -> int:
    try:
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmRSS"))
    except (OSError, StopIteration):
        return 0


def reset_peak() -> None:
    """Start this process's VmHWM afresh from its current resident size (Linux ≥ 4.0)."""
    try:
        with open("/proc/self/clear_refs", "w") as handle:
            handle.write("5")
    except OSError:
        pass


def measured_ingest(raw_dir, work_dir, tmp_dir, memory_dir, *params):
    """The ingest stage, then this worker's peak memory so far into ``memory_dir/<pid>``."""
    warnings = stage_ingest(raw_dir, work_dir, tmp_dir, *params)
    Path(memory_dir, str(os.getpid())).write_text(str(peak_kib()))
    return warnings


def ingest_plan(memory_dir: Path):
    def make(raw, config, overrides=()):
        level = plan(raw, config, overrides)[0]
        return [[dataclasses.replace(s, function=measured_ingest, params=(str(memory_dir), *s.params)) for s in level]]

    return make


def timed(label, raw: Path, work: Path, executor, workers: int, repeat: int = 1) -> dict:
    """The best of ``repeat`` builds of the ingest level into fresh folders; peaks over all."""
    best = None
    peaks: dict[str, float] = {}
    times = []
    for attempt in range(repeat):
        memory = work / f"memory-{label}-{attempt}"
        memory.mkdir(parents=True)
        out = work / f"out-{label}-{attempt}"
        reset_peak()
        baseline = current_kib()
        started = time.perf_counter()
        result = run_build(raw, out, ingest_plan(memory), executor=executor)
        seconds = time.perf_counter() - started
        assert result.changed and not result.skipped
        for found in memory.iterdir():
            peaks[found.name] = max(peaks.get(found.name, 0), int(found.read_text()) / 1024)
        if best is None or seconds < best["seconds"]:
            if best is not None:
                shutil.rmtree(best["out"])
            best = {"label": label, "workers": workers, "seconds": seconds, "out": out, "baseline_mib": baseline / 1024}
        else:
            shutil.rmtree(out)
        times.append(seconds)
    best["all_seconds"] = times
    best["peaks"] = sorted(peaks.values(), reverse=True)
    return best


# -- main ----------------------------------------------------------------------------------------------


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drivers", type=int, default=200)
    parser.add_argument("--minutes", type=float, default=20.0, help="minutes of driving per driver")
    parser.add_argument("--bus-load", type=float, default=600.0, help="frames per second on the bus")
    parser.add_argument("--workers", type=int, default=2, help="workers of the parallel runs")
    parser.add_argument("--repeat", type=int, default=2, help="time each configuration this many times, keep the best")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask run")
    parser.add_argument("--keep", type=Path, help="keep the fleet and the outputs here")
    parser.add_argument("--evaluate-runs", type=int, default=0, help="benchmark the evaluator on this many runs")
    parser.add_argument("--dask-runs", type=int, default=0, help="with --evaluate-runs: this many runs on Dask")
    args = parser.parse_args()
    if args.evaluate_runs:
        import fleet_evaluate

        sys.argv = [sys.argv[0], "--runs", str(args.evaluate_runs), "--jobs", str(args.workers)]
        sys.argv += ["--dask-runs", str(args.dask_runs)] + (["--keep", str(args.keep)] if args.keep else [])
        raise SystemExit(fleet_evaluate.main())
    if args.bus_load < BASE_RATE:
        parser.error(f"--bus-load must be at least {BASE_RATE} (the benchmark vehicle's own traffic)")
    work = args.keep or Path(tempfile.mkdtemp(prefix="mad-data-fleet-"))
    work.mkdir(parents=True, exist_ok=True)
    raw = work / "raw"
    started = time.perf_counter()
    total_frames, total_bytes = make_fleet(raw, args.drivers, args.minutes, args.bus_load, args.workers)
    generated = time.perf_counter() - started
    driver_hours = args.drivers * args.minutes / 60
    print(
        f"fleet: {args.drivers} drivers x {args.minutes:g} min at {args.bus_load:g} frames/s: {total_frames:,} frames, "
        f"BLF {total_bytes / 2**20:,.1f} MiB ({total_bytes / total_frames:.1f} bytes/frame), generated in "
        f"{generated:.1f} s; {os.cpu_count()} cores; python {sys.version.split()[0]}",
        flush=True,
    )

    runs = [timed("local-1", raw, work, LocalExecutor(1), 1, args.repeat)]
    runs.append(timed(f"local-{args.workers}", raw, work, LocalExecutor(args.workers), args.workers, args.repeat))
    startup = None
    if not args.no_dask:
        with DaskExecutor(jobs=args.workers) as dask:
            begun = time.perf_counter()
            dask.start()
            startup = time.perf_counter() - begun
            runs.append(timed(f"dask-{args.workers}", raw, work, dask, args.workers, args.repeat))

    frames_read = sum(json.loads(p.read_text())["frames_read"] for p in (runs[0]["out"] / "ingest").glob("*.json"))
    assert frames_read == total_frames, (frames_read, total_frames)
    telemetry_bytes = sum(p.stat().st_size for p in (runs[0]["out"] / "telemetry").rglob("*.parquet"))
    single = runs[0]["seconds"]
    print(
        f"\nbest of {args.repeat} build(s) of the ingest level each (all times: {'; '.join(run['label'] + ' ' + ', '.join(f'{x:.1f}' for x in run['all_seconds']) + ' s' for run in runs)})"
    )
    print(
        f"{'executor':<22}{'workers':>8}{'seconds':>9}{'frames/s':>13}{'speedup':>9}{'efficiency':>12}"
        f"{'peak MiB/worker (each)':>26}"
    )
    for run in runs:
        name = {"local": "local processes", "dask": "dask LocalCluster"}[run["label"].split("-")[0]]
        speedup = single / run["seconds"]
        peaks = ", ".join(f"{p:,.0f}" for p in run["peaks"][:4]) + (", ..." if len(run["peaks"]) > 4 else "")
        print(
            f"{name:<22}{run['workers']:>8}{run['seconds']:>9.2f}{total_frames / run['seconds']:>13,.0f}"
            f"{speedup:>8.2f}x{speedup / run['workers']:>11.0%}  {peaks:>24}"
        )
    print(
        f"(1 local worker is the benchmark process itself; the other local workers are forked from it "
        f"({runs[1]['baseline_mib']:,.0f} MiB resident) and count the pages they share with it; Dask workers are "
        f"fresh processes"
        + (f"; the LocalCluster took {startup:.1f} s to start, not counted above)" if startup else ")")
    )
    print(
        f"load average at the end (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())} on "
        f"{os.cpu_count()} cores (other work on the machine slows every figure above)"
    )
    same = all(diff_outputs(runs[0]["out"], run["out"]) == [] for run in runs[1:])
    print(
        f"outputs of every executor are the same build (mad_data.engine.diff.diff_outputs): {'yes' if same else 'NO'}"
    )

    best = runs[-1]
    per_core_1 = total_frames / single
    per_worker = total_frames / best["seconds"] / best["workers"]
    frames_per_driver_hour = args.bus_load * 3600
    bytes_per_driver_hour = total_bytes / driver_hours
    peak = max(best["peaks"])
    cluster_fps = 64 * per_worker
    programme_hours = 500 * 100
    print(
        f"\nEXTRAPOLATION to a 64-worker cluster (not measured; assumes the per-worker rate of the "
        f"{best['label']} run holds at 64 workers and storage keeps up):"
    )
    print(
        f"  input: {bytes_per_driver_hour / 2**20:,.0f} MiB of BLF per driver-hour ({frames_per_driver_hour:,.0f} frames "
        f"at {args.bus_load:g} frames/s); output: {telemetry_bytes / driver_hours / 2**20:,.2f} MiB of telemetry per driver-hour"
    )
    print(
        f"  throughput: {per_core_1:,.0f} frames/s per core alone, {per_worker:,.0f} frames/s per worker with "
        f"{best['workers']} workers"
    )
    print(
        f"  64 workers: {cluster_fps:,.0f} frames/s = {cluster_fps / frames_per_driver_hour * 3600:,.0f} driver-hours "
        f"ingested per hour; storage must deliver {cluster_fps * total_bytes / total_frames / 2**20:,.0f} MiB/s; "
        f"memory {64 * peak / 1024:,.1f} GiB at {peak:,.0f} MiB per worker"
    )
    print(
        f"  e.g. 500 drivers x 100 h ({programme_hours:,} driver-hours): "
        f"{programme_hours * bytes_per_driver_hour / 2**40:,.2f} TiB of logs, "
        f"{programme_hours * frames_per_driver_hour / cluster_fps / 3600:,.1f} h of ingestion"
    )
    if not args.keep:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
