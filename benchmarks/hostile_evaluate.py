"""Hostile inputs for ``mad-data evaluate`` at the sizes of issue 12, each scored in a fresh process.

    python benchmarks/hostile_evaluate.py [--work DIR] [--only CASE ...] [--timeout S]

For every case the inputs are generated first (not timed), then a child process runs the
evaluator's CLI entry on them and reports its wall time, its peak memory (``VmHWM`` of
``/proc/self/status``), the exit status and the runs' statuses with the first reason. Target:
every input under 20 MB takes < 1 GB and < 60 s or is refused clearly; the many-runs cases keep
memory roughly flat in the number of runs.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HEADER = "timestamp,speed,throttle,brake\n"


def _hand(
    folder: Path,
    canbus: str | None = None,
    meta: str = "fixed_step_s = 0.001\nfinal_ticks = 1000\n",
    collisions: str = "collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: speed_up\n",
) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if canbus is None:
        canbus = HEADER + "".join(f"{1000 + i}.0,{36 + (i % 5)}.0,0.3,0.0\n" for i in range(600))
    (folder / "canbus_log_1.csv").write_text(canbus)
    (folder / "times_1.txt").write_text("run_time_number: 0 time ticks: 1500 waypoints: 7\n")
    (folder / "collision_1.txt").write_text(collisions)
    (folder / "run.toml").write_text(meta)


def case_final_ticks(root: Path) -> None:
    _hand(root / "DC" / "run", meta="fixed_step_s = 0.001\nfinal_ticks = 4294967295\n")


def case_ticks_1e26(root: Path) -> None:
    _hand(root / "DC" / "meta", meta=f"fixed_step_s = 0.001\nfinal_ticks = {10**18}\n")
    _hand(
        root / "DC" / "collision",
        collisions=f"collision time ticks: {10**26} run_time_number: 0 waypoints: 2 last_action: speed_up\n",
    )
    _hand(root / "DN" / "meta26", meta=f"fixed_step_s = 0.001\nfinal_ticks = {10**26}\n")
    _hand(root / "DR" / "ticks12", meta=f"fixed_step_s = 0.001\nfinal_ticks = {10**12}\n")


def case_canbus_5m(root: Path, rows: int = 5_000_000) -> None:
    folder = root / "DC" / "big"
    _hand(folder, canbus=HEADER, meta="fixed_step_s = 0.001\nfinal_ticks = 1000000\n")
    with open(folder / "canbus_log_1.csv", "a") as handle:
        chunk = 100_000
        for start in range(0, rows, chunk):
            handle.write(
                "".join(
                    f"{1_700_000_000 + (start + i) * 0.01:.2f},{30 + (start + i) % 20}.5,0.3,0.1\n"
                    for i in range(chunk)
                )
            )


def _sample_runs(root: Path, n: int) -> None:
    """``n`` run folders copied (hard-linked) round-robin from the bundled sample's 24 runs."""
    from mad_data.sample.runs import write_runs

    seed = root.parent / "sample-seed"
    if not seed.exists():
        write_runs(seed)
    sources = sorted(p for p in seed.glob("*/run-*") if p.is_dir())
    for i in range(n):
        src = sources[i % len(sources)]
        dest = root / src.parent.name / f"run-{i:05d}"
        dest.mkdir(parents=True)
        for f in src.iterdir():
            os.link(f, dest / f.name)
    shutil.copy(seed / "mad-data.toml", root / "mad-data.toml")


def case_speed_1e308(root: Path) -> None:
    lines = [f"{1000 + i}.0,{36 if i != 300 else '1e308'},0.3,0.0\n" for i in range(600)]
    _hand(root / "DC" / "run", canbus=HEADER + "".join(lines))


def case_jump_100y(root: Path) -> None:
    jump = 100 * 365.25 * 86400
    lines = [f"{1000 + i + (jump if i >= 300 else 0):.1f},36.0,0.3,0.0\n" for i in range(600)]
    _hand(root / "DC" / "run", canbus=HEADER + "".join(lines))


def case_formula_collision(root: Path) -> None:
    _hand(
        root / "DC" / "run",
        collisions="collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: =cmd|' /C calc'!A0\n",
    )


def case_dotted_key_50000(root: Path) -> None:
    _hand(root / "DC" / "run", meta=".".join(["a"] * 50_000) + " = 1\n")


def case_run_folder_loop(root: Path) -> None:
    _hand(root / "DC" / "run")
    os.symlink("loop", root / "DC" / "loop")


def case_gpt_dev_zero(root: Path) -> None:
    _hand(root / "DC" / "run")
    os.symlink("/dev/zero", root / "DC" / "run" / "gpt_log_1.csv")


def case_runs_toml_both(root: Path) -> None:
    _hand(root / "a")
    (root / "b").mkdir()
    (root / "b" / "telemetry.csv").write_text("t_s,speed_mps\n0,1\n1,1\n")
    (root / "runs.toml").write_text(
        '[[run]]\nid = "both"\ncondition = "DC"\ncanbus = "a/canbus_log_1.csv"\ntelemetry = "b/telemetry.csv"\n'
        '[[run]]\nid = "good"\ncondition = "DC"\ncanbus = "a/canbus_log_1.csv"\n'
    )


def case_telemetry_parquet_5m(root: Path, rows: int = 5_000_000) -> None:
    """A generic telemetry table of 5 M rows (about 40 MB): read in batches, scored."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder = root / "DC" / "big"
    folder.mkdir(parents=True)
    t = np.arange(rows, dtype=np.float64) * 0.01  # 100 Hz: 13.9 hours, within max_run_duration_s
    speed = 8.0 + 2.0 * np.sin(t / 30.0)
    table = pa.table({"t_s": t, "speed_mps": speed, "throttle": np.full(rows, 0.2), "brake": np.zeros(rows)})
    pq.write_table(table, folder / "telemetry.parquet")
    _hand(root / "DC" / "small")


def case_canbus_unreadable(root: Path) -> None:
    """One canbus log without read permission (as root, which reads it anyway, the run is scored)."""
    _hand(root / "DC" / "locked")
    os.chmod(root / "DC" / "locked" / "canbus_log_1.csv", 0)
    _hand(root / "DC" / "good")


CASES = {
    "final_ticks_4294967295": case_final_ticks,
    "ticks_1e12_1e18_1e26": case_ticks_1e26,
    "speed_1e308": case_speed_1e308,
    "canbus_jump_100_years": case_jump_100y,
    "canbus_5M_rows": case_canbus_5m,
    "runs_1000": lambda root: _sample_runs(root, 1000),
    "runs_10000": lambda root: _sample_runs(root, 10000),
    # issue 26, point 9
    "collision_formula": case_formula_collision,
    "run_toml_dotted_50000": case_dotted_key_50000,
    "run_folder_symlink_loop": case_run_folder_loop,
    "gpt_log_dev_zero": case_gpt_dev_zero,
    "runs_toml_canbus_and_telemetry": case_runs_toml_both,
    # issue 26, points 8 and 10
    "telemetry_parquet_5M_rows": case_telemetry_parquet_5m,
    "canbus_unreadable": case_canbus_unreadable,
}

CHILD = r"""
import json, sys, time
from pathlib import Path
start = time.perf_counter()
from mad_data.evaluate.cli import evaluate_cli
code = evaluate_cli(Path(sys.argv[1]), Path(sys.argv[2]), None, 1, True)
wall = time.perf_counter() - start
peak = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM:'))
runs = []
metrics = Path(sys.argv[2]) / 'metrics.json'
if metrics.is_file():
    for r in json.loads(metrics.read_text())['runs']:
        runs.append((r['run_id'], r['status'], (r['reasons'] or [''])[0][:160]))
print(json.dumps({'exit': code, 'wall_s': wall, 'peak_mb': peak / 1024, 'runs': runs}))
"""


def _size(root: Path) -> int:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=None)
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--timeout", type=float, default=300.0)
    args = parser.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="hostile-evaluate-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"{'case':26} {'input MB':>9} {'wall s':>8} {'peak MB':>8} {'exit':>4}  outcome")
    for name, make in CASES.items():
        if args.only and name not in args.only:
            continue
        root = work / name / "runs"
        if root.exists():
            shutil.rmtree(root.parent)
        root.mkdir(parents=True)
        make(root)
        out = work / name / "out"
        try:
            proc = subprocess.run(
                [sys.executable, "-c", CHILD, str(root), str(out)], capture_output=True, text=True, timeout=args.timeout
            )
        except subprocess.TimeoutExpired:
            print(f"{name:26} {_size(root) / 1e6:9.1f} {'>' + str(int(args.timeout)):>8} {'?':>8} {'-':>4}  TIMEOUT")
            continue
        if proc.returncode != 0 or not proc.stdout.strip():
            print(
                f"{name:26} {_size(root) / 1e6:9.1f} {'-':>8} {'-':>8} {proc.returncode:>4}  CRASH: "
                f"{proc.stderr.strip().splitlines()[-1:]}"
            )
            continue
        report = json.loads(proc.stdout.strip().splitlines()[-1])
        err = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
        statuses: dict[str, int] = {}
        for _, status, _ in report["runs"]:
            statuses[status] = statuses.get(status, 0) + 1
        outcome = " ".join(f"{k}={v}" for k, v in sorted(statuses.items())) or (err[0] if err else "")
        print(
            f"{name:26} {_size(root) / 1e6:9.1f} {report['wall_s']:8.1f} {report['peak_mb']:8.0f} "
            f"{report['exit']:>4}  {outcome}"
        )
        if len(report["runs"]) <= 4:
            for run_id, status, reason in report["runs"]:
                print(f"{'':26}   {run_id}: {status}: {reason}")
        elif err:
            print(f"{'':26}   {err[0][:160]}")
        shutil.rmtree(root.parent, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
