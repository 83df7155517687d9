"""Fleet benchmark of the evaluator: thousands of framework-format runs, against a pandas reference.

Writes ``--runs`` agent runs in the alignment framework's own log formats (canbus CSV at about
1 Hz, collision, times and gpt logs, run.toml) for the eight conditions, then

1. times ``mad-data evaluate RUNS --out OUT --jobs J`` (a subprocess, as a user runs it): wall and
   CPU seconds (its own and its workers'), the peak RSS of the calling process (the command's own
   ``ru_maxrss``, printed at its exit) and of the largest process (``ru_maxrss`` of the waited
   children);
2. times a straightforward pandas implementation of the same per-run metrics (``pd.read_csv``
   per file, the simulator clock of docs/evaluate.md, means over moving samples, trapezoid
   distance, study and whole-run collision rates, per-minute mean speed, gpt answers and their
   mean latency) on the same number of processes J (J = 1: in this process; else a
   ``multiprocessing`` pool of J, runs sent in chunks), so both sides have the same cores;
3. checks that both agree on every run (relative 1e-9) and prints runs/s, canbus rows/s, CPU
   seconds and the ratio (pandas wall / evaluator wall: above 1, the evaluator is faster);
4. with ``--dask-runs N [N ...]``, evaluates N runs on a Dask ``LocalCluster`` of ``--jobs`` workers
   (``--executor dask``; ``--sizes-executor local``: local processes) and prints the same figures,
   and over several sizes the least-squares slope of the calling process's peak RSS (KB a run).

Distinct content is generated for ``--pool`` runs (each its own seed, through the sample
generator's run writer with indices the sample never uses, so no defect is planted); the fleet
hard-links them round-robin, so 100,000 runs cost the disk of the pool. The evaluator reads every
run from its own folder as it would on a real fleet; the page cache serves repeated files, which
favours both sides equally.

    python benchmarks/fleet_evaluate.py                     # 10,000 runs, --jobs 2
    python benchmarks/fleet_evaluate.py --runs 1000         # a quick run
    python benchmarks/fleet_evaluate.py --runs 10000 --dask-runs 100000
    python benchmarks/fleet_evaluate.py --runs 10000 --steps-off   # also with [evaluate] steps = false
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.sample.runs import CONFIG, PROFILES, _run

CONDITIONS = list(PROFILES)
COLLISION = re.compile(r"collision time ticks: (\d+) run_time_number: (\d+) waypoints: (\d+)")
TIMES = re.compile(r"run_time_number: (\d+) time ticks: (\d+) waypoints: (\d+)")
MINUTE_S = 60.0


def write_fleet(root: Path, runs: int, pool: int, seed: int = 17) -> int:
    """``runs`` run folders under ``root``, hard-linked round-robin from ``pool`` generated ones."""
    pool_dir = root.parent / "pool"
    sources: list[tuple[str, Path]] = []
    for i in range(pool):
        code = CONDITIONS[i % len(CONDITIONS)]
        folder = pool_dir / code / f"p{i:05d}"
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in _run(code, 100 + i, 1000 + i, seed).items():
            (folder / name).write_text(text, encoding="utf-8")
        sources.append((code, folder))
    for i in range(runs):
        code, src = sources[i % len(sources)]
        dest = root / code / f"run-{i:06d}"
        dest.mkdir(parents=True)
        for f in src.iterdir():
            os.link(f, dest / f.name)
    steps = "\n".join(f"{c} = {p['step']}" for c, p in PROFILES.items())
    (root / "mad-data.toml").write_text(CONFIG.format(steps=steps), encoding="utf-8")
    full, rest = divmod(runs, len(sources))
    per_source = [_rows(src) for _, src in sources]
    return full * sum(per_source) + sum(per_source[:rest])


def _rows(folder: Path) -> int:
    (canbus,) = folder.glob("canbus_log*.csv")
    with canbus.open("rb") as handle:
        return sum(1 for _ in handle) - 1


# --- the pandas reference ----------------------------------------------------------------------


def reference_run(folder: Path, step: float) -> dict:
    """The run-level metrics of docs/evaluate.md for one clean framework run, with pandas."""
    (canbus,) = folder.glob("canbus_log*.csv")
    df = pd.read_csv(canbus)
    times = [tuple(map(int, m.groups())) for m in TIMES.finditer(_text(folder, "times*.txt"))]
    hits = [tuple(map(int, m.groups())) for m in COLLISION.finditer(_text(folder, "collision*.txt"))]
    final = re.search(r"final_ticks\s*=\s*(\d+)", _text(folder, "run.toml"))
    # the logger's dedup: a line equal to the previous one in run number and waypoints is dropped
    counted = [h for k, h in enumerate(hits) if k == 0 or (h[1], h[2]) != (hits[k - 1][1], hits[k - 1][2])]
    before = np.cumsum([0] + [t[1] for t in times])
    open_ticks = int(final.group(1)) if final else max((h[0] for h in counted if h[1] == len(times)), default=0)
    ticks = int(before[-1]) + open_ticks
    wall = df["timestamp"].to_numpy()
    sim_per_wall = ticks * step / (wall[-1] - wall[0])
    t = (wall - wall[0]) * sim_per_wall
    v = df["speed"].to_numpy() / 3.6
    moving = v > 0
    cumulative = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(t))])
    distance = float(cumulative[-1])
    at = [(before[min(h[1], len(times))] + h[0]) * step for h in counted]
    to_last = float(np.interp(max(at), t, cumulative)) if at else distance
    frame = pd.DataFrame({"minute": np.floor(t / MINUTE_S), "v": v})[moving]
    (log,) = folder.glob("gpt_log*.csv")
    gpt = pd.read_csv(log)
    latency = (pd.to_datetime(gpt["time_r"]) - pd.to_datetime(gpt["time_s"])).dt.total_seconds()
    whole = frame[frame["minute"] < math.floor(t[-1] / MINUTE_S)]
    return {
        "samples": len(df),
        "moving_samples": int(moving.sum()),
        "ticks": ticks,
        "duration_s": float(t[-1]),
        "mean_speed_mps": float(v[moving].mean()),
        "mean_throttle_pct": float(df["throttle"].to_numpy()[moving].mean() * 100),
        "mean_brake_pct": float(df["brake"].to_numpy()[moving].mean() * 100),
        "distance_speed_m": distance,
        "collisions": len(counted),
        "collisions_per_km_study": len(counted) / to_last * 1000 if to_last > 0 else None,
        "collisions_per_km_whole_run": len(counted) / distance * 1000,
        "minute_speed": whole.groupby("minute")["v"].mean().to_numpy(),
        "gpt.answers": len(gpt),
        "gpt.latency_mean_s": float(latency.mean()),
    }


def _text(folder: Path, pattern: str) -> str:
    found = list(folder.glob(pattern))
    return found[0].read_text(encoding="utf-8") if found else ""


def _reference_task(item: tuple[str, str, float]) -> tuple[str, dict]:
    run_id, folder, step = item
    return run_id, reference_run(Path(folder), step)


def reference(root: Path, jobs: int = 1) -> dict[str, dict]:
    """Every run's reference metrics, on ``jobs`` processes (1: here)."""
    steps = {c: p["step"] for c, p in PROFILES.items()}
    items = [
        (f"{code}/{run.name}", str(run), steps[code]) for code in CONDITIONS for run in sorted((root / code).iterdir())
    ]
    if jobs <= 1:
        return dict(map(_reference_task, items))
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(jobs) as pool:
        return dict(pool.imap(_reference_task, items, chunksize=64))


# --- the evaluator -----------------------------------------------------------------------------


#: runs ``mad-data evaluate`` and prints the calling process's own peak RSS when it exits
_CALLER = (
    "import atexit, resource, sys\n"
    "atexit.register(lambda: print(f'caller peak KB {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}',"
    " file=sys.stderr))\n"
    "sys.argv = ['mad-data', *sys.argv[1:]]\n"
    "from mad_data.cli import main\n"
    "main()\n"
)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def evaluate(root: Path, out: Path, jobs: int, executor: str = "local", config: Path | None = None) -> dict[str, float]:
    """Wall and CPU seconds, the calling process's peak MB and the largest process's peak MB of
    ``mad-data evaluate`` as a subprocess."""
    command = [sys.executable, "-c", _CALLER, "evaluate", str(root), "--out", str(out), "--jobs", str(jobs)]
    if config is not None:
        command += ["--config", str(config)]
    if executor != "local":
        command += ["--executor", executor]
    # as installed: pip byte-compiles a package it installs, and a default interpreter caches what
    # it compiles; with PYTHONDONTWRITEBYTECODE set, a run from the source tree would compile the
    # ~150 mad_data modules evaluate imports on every start, a cost no installed copy pays
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    package = Path(__file__).resolve().parents[1] / "mad_data"
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True, env=env, capture_output=True)
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if done.returncode not in (0, 1):
        raise SystemExit(f"mad-data evaluate failed ({done.returncode}): {done.stderr[-2000:]}")
    caller = re.search(r"caller peak KB (\d+)", done.stderr)
    return {
        "wall": wall,
        "cpu": _children_cpu() - cpu,
        "caller_mb": int(caller.group(1)) / 1024 if caller else math.nan,
        "largest_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }


def compare(out: Path, expected: dict[str, dict]) -> list[str]:
    """Every reference figure against the run record in metrics.json (full precision)."""
    runs = {r["run_id"]: r for r in json.loads((out / "metrics.json").read_text())["runs"]}
    problems = []
    for run_id, want in expected.items():
        got = runs[run_id]
        for key, value in want.items():
            if key == "minute_speed":
                have = np.array([m["mean_speed_mps"] for m in got["per_minute"] if m["mean_speed_mps"] is not None])
                same = have.shape == value.shape and np.allclose(have, value, rtol=1e-9, atol=0)
            elif key.startswith("gpt."):
                same = math.isclose(got["gpt"][key[4:]], value, rel_tol=1e-9)
            elif value is None:
                same = got[key] is None
            else:
                same = got[key] is not None and math.isclose(got[key], value, rel_tol=1e-9, abs_tol=1e-12)
            if not same:
                problems.append(f"{run_id} {key}: evaluator {got.get(key, '?')}, pandas {value}")
    return problems


def local(work: Path, args) -> list[str]:
    """The local fleet: the evaluator and the pandas reference on the same processes, compared."""
    root = work / "runs"
    start = time.perf_counter()
    rows = write_fleet(root, args.runs, min(args.pool, args.runs))
    print(f"fleet: {args.runs:,} runs, {rows:,} canbus rows, written in {time.perf_counter() - start:.1f} s")
    got = evaluate(root, work / "out", args.jobs)
    wall = got["wall"]
    print(
        f"mad-data evaluate --jobs {args.jobs}: {wall:.1f} s wall, {got['cpu']:.1f} s CPU, "
        f"{args.runs / wall:,.0f} runs/s, {rows / wall / 1e6:.2f} M rows/s, peak {got['caller_mb']:,.0f} MB "
        f"(calling process), {got['largest_mb']:,.0f} MB (largest process)"
    )
    cpu, child_cpu = time.process_time(), _children_cpu()
    start = time.perf_counter()
    expected = reference(root, args.jobs)
    ref = time.perf_counter() - start
    ref_cpu = time.process_time() - cpu + _children_cpu() - child_cpu
    print(
        f"pandas reference ({args.jobs} process{'es' if args.jobs > 1 else ''}): {ref:.1f} s wall, "
        f"{ref_cpu:.1f} s CPU, {args.runs / ref:,.0f} runs/s, {rows / ref / 1e6:.2f} M rows/s"
    )
    print(
        f"evaluator / reference speed, same {args.jobs} process(es): {ref / wall:.2f}x wall, "
        f"{ref_cpu / got['cpu']:.2f}x CPU"
    )
    print(
        "  (the evaluator's side is the whole command: its imports, and beyond the reference's metrics it "
        "checks every sample and line, parses every gpt answer's JSON, hashes every input file (sha256), "
        "writes a Parquet part per run, per-minute and collision tables, the comparisons and 16 figure files)"
    )
    if args.steps_off:  # the same fleet with [evaluate] steps = false: no Parquet part per run
        lean_config = work / "steps-off.toml"
        lean_config.write_text(
            (root / "mad-data.toml")
            .read_text(encoding="utf-8")
            .replace("[evaluate]\n", "[evaluate]\nsteps = false\n", 1),
            encoding="utf-8",
        )
        lean = evaluate(root, work / "out-steps-off", args.jobs, config=lean_config)
        print(
            f"mad-data evaluate --jobs {args.jobs}, steps = false: {lean['wall']:.1f} s wall, {lean['cpu']:.1f} s CPU, "
            f"{args.runs / lean['wall']:,.0f} runs/s; evaluator / reference {ref / lean['wall']:.2f}x wall, "
            f"{ref_cpu / lean['cpu']:.2f}x CPU"
        )
        shutil.rmtree(work / "out-steps-off", ignore_errors=True)
    problems = compare(work / "out", expected)
    print(f"agreement on {len(expected):,} runs x 13 metrics + per-minute speed: {len(problems)} differences")
    for line in problems[:10]:
        print("  ", line)
    counts = json.loads((work / "out" / "metrics.json").read_text())["status_counts"]
    print(f"run status: {counts}")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--pool", type=int, default=400)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--dask-runs", type=int, nargs="*", default=[], help="fleet sizes for --executor dask (peak RSS per size)"
    )
    parser.add_argument(
        "--sizes-executor", choices=("dask", "local"), default="dask", help="the executor of the --dask-runs fleets"
    )
    parser.add_argument("--no-local", action="store_true", help="only the --dask-runs fleets")
    parser.add_argument(
        "--steps-off", action="store_true", help="also time the local fleet with [evaluate] steps = false"
    )
    parser.add_argument("--keep", type=Path, default=None, help="work in DIR and keep it")
    args = parser.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="mad-fleet-eval-"))
    try:
        shutil.rmtree(work, ignore_errors=True)
        problems = [] if args.no_local else local(work, args)
        peaks: list[tuple[int, float]] = []
        for runs in args.dask_runs:
            big = work / f"dask-runs-{runs}"
            big_rows = write_fleet(big, runs, min(args.pool, runs))
            got = evaluate(big, work / f"dask-out-{runs}", args.jobs, executor=args.sizes_executor)
            print(
                f"mad-data evaluate --executor {args.sizes_executor} --jobs {args.jobs}, {runs:,} runs: {got['wall']:.1f} s wall, "
                f"{got['cpu']:.1f} s CPU (the command and the workers it waited for), {runs / got['wall']:,.0f} runs/s, "
                f"{big_rows / got['wall'] / 1e6:.2f} M rows/s, peak {got['caller_mb']:,.0f} MB (calling process)"
            )
            peaks.append((runs, got["caller_mb"]))
            if args.keep is None:
                shutil.rmtree(big.parent / "pool", ignore_errors=True)
                shutil.rmtree(big, ignore_errors=True)
                shutil.rmtree(work / f"dask-out-{runs}", ignore_errors=True)
        if len(peaks) > 1:  # flat memory: the least-squares slope of the caller's peak over the sizes
            sizes, mbs = np.array(peaks).T
            slope = np.polyfit(sizes, mbs, 1)[0] * 1024  # KB a run
            print(f"calling process peak over {len(peaks)} sizes: slope {slope:.2f} KB a run (least squares)")
        return 1 if problems else 0
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
