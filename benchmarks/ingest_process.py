"""Whole-process ingest: ``mad-data ingest LOG --dbc DBC ...`` against a python-can + cantools
script doing the same job, each a fresh subprocess timed end to end, as a user runs them.

The job: read a 1,000,000-frame BLF (python-can's writer layout of :mod:`can_traffic`, a DBC with
Motorola, Intel, signed and multiplexed messages and unrelated traffic), decode the mapped signals,
hold them on a 10 Hz grid, write the same Parquet table. mad-data runs twice: with an empty
database cache (``cold``: cantools parses the DBC and the entry is written) and with the entry
there (``warm``: no cantools import). Best of ``--repeat`` (and the median wall), wall time and the child's CPU time
(user + system, from ``os.wait4``) with the ratios of both.

    python benchmarks/ingest_process.py [--frames 1000000] [--repeat 3] [--seed 7] [--logs DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from can_traffic import benchmark_dbc, frames, write_blf  # noqa: E402  (beside this file)

REPO = Path(__file__).resolve().parents[1]
MAPPED = {
    "speed_mps": "VEHICLE_SPEED.SPEED",
    "throttle_pct": "PEDALS.THROTTLE",
    "brake_pct": "PEDALS.BRAKE",
    "steering_deg": "STEERING.STEER_ANGLE",
}

#: the obvious script: python-can's LogReader, cantools' decode_message for every frame of a
#: mapped id, the last value held on a 10 Hz grid (none across a gap over 1 s), pandas to Parquet
BASELINE = r"""
import sys
import can, cantools
import numpy as np, pandas as pd

log, dbc, out = sys.argv[1:4]
mapped = dict(pair.split("=") for pair in sys.argv[4:])
db = cantools.database.load_file(dbc)
wanted = {}
for channel, name in mapped.items():
    message, signal = name.split(".")
    wanted.setdefault(db.get_message_by_name(message).frame_id, []).append((channel, signal))
samples = {channel: ([], []) for channel in mapped}
first = last = None
for msg in can.LogReader(log):
    first = msg.timestamp if first is None else min(first, msg.timestamp)
    last = msg.timestamp if last is None else max(last, msg.timestamp)
    targets = wanted.get(msg.arbitration_id)
    if targets is None:
        continue
    values = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
    for channel, signal in targets:
        if signal in values:
            samples[channel][0].append(msg.timestamp)
            samples[channel][1].append(float(values[signal]))
grid = np.arange(int(np.floor((last - first) * 10 + 1e-9)) + 1) / 10.0
table = {"driver_id": np.full(grid.shape, "LOG", dtype=object), "t_s": grid}
for channel in ("speed_mps", "throttle_pct", "brake_pct", "steering_deg"):
    column = np.full(grid.shape, np.nan)
    if channel in samples and samples[channel][0]:
        times = np.asarray(samples[channel][0]) - first
        values = np.asarray(samples[channel][1])
        order = np.argsort(times, kind="stable")
        times, values = times[order], values[order]
        index = np.searchsorted(times, grid, side="right") - 1
        ok = (index >= 0) & (grid - times[np.maximum(index, 0)] <= 1.0)
        column[ok] = values[np.maximum(index, 0)[ok]]
    table[channel] = column
pd.DataFrame(table).to_parquet(out, index=False)
"""


def run(command: list[str], env: dict) -> tuple[float, float]:
    """``(wall seconds, CPU seconds of the child)`` of one fresh process."""
    started = time.perf_counter()
    child = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - started
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(command)}\n{child.stderr.read().decode()}")
    return wall, usage.ru_utime + usage.ru_stime


def best(repeat: int, once) -> tuple[float, float, float]:
    """(wall, CPU) of the fastest of ``repeat`` runs, and the median wall of all of them."""
    runs = sorted((once() for _ in range(repeat)), key=lambda r: r[0])
    return runs[0][0], runs[0][1], runs[len(runs) // 2][0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--logs", type=Path, help="write the log here (reused when there)")
    args = parser.parse_args()
    folder = args.logs or Path(tempfile.mkdtemp(prefix="mad-data-process-"))
    folder.mkdir(parents=True, exist_ok=True)
    dbc = benchmark_dbc(folder)
    log = folder / f"process-{args.frames}-{args.seed}.blf"
    if not log.exists():
        write_blf(log, *frames(args.frames, seed=args.seed))
    out = folder / "out.parquet"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    # as installed: pip byte-compiles a package it installs, and a default interpreter caches what
    # it compiles; with PYTHONDONTWRITEBYTECODE set and the tree run from source, every run would
    # compile mad_data's modules again (~0.07 s), a cost no installed copy pays
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(REPO / "mad_data")], check=True, env=env)
    ours = [sys.executable, "-m", "mad_data.cli", "ingest", str(log), "--dbc", str(dbc), "--out", str(out)]
    ours += [part for channel, name in MAPPED.items() for part in ("--channel", f"{channel}={name}")]
    ours += ["--force", "-q"]
    theirs = [sys.executable, "-c", BASELINE, str(log), str(dbc), str(out)] + [f"{c}={n}" for c, n in MAPPED.items()]

    def cold():
        cache = tempfile.mkdtemp(prefix="mad-data-cache-", dir=folder)  # an empty cache each run
        return run(ours, {**env, "XDG_CACHE_HOME": cache})

    warm_env = {**env, "XDG_CACHE_HOME": str(folder / "cache")}
    run(ours, warm_env)  # the entry written once
    base = best(args.repeat, lambda: run(theirs, env))
    first = best(args.repeat, cold)
    again = best(args.repeat, lambda: run(ours, warm_env))
    floor = best(args.repeat, lambda: run([sys.executable, "-c", "pass"], env))
    print(
        f"python {sys.version.split()[0]}; {args.frames:,} frames ({log.stat().st_size / 2**20:.1f} MiB BLF), "
        f"seed {args.seed}; fresh process each run, best of {args.repeat} (median: the middle run), bytecode cached as installed"
    )
    print(f"{'side':<34} {'wall s':>7} {'CPU s':>7} {'ratio':>7} {'CPU ratio':>9} {'median':>7} {'ratio':>7}")
    print(f"{'python-can + cantools script':<34} {base[0]:7.3f} {base[1]:7.3f} {'':>7} {'':>9} {base[2]:7.3f}")
    for name, (wall, cpu, median) in (("mad-data ingest, cold cache", first), ("mad-data ingest, warm cache", again)):
        print(
            f"{name:<34} {wall:7.3f} {cpu:7.3f} {base[0] / wall:6.1f}x {base[1] / cpu:8.1f}x "
            f"{median:7.3f} {base[2] / median:6.1f}x"
        )
    print(f"{'interpreter start alone':<34} {floor[0]:7.3f} {floor[1]:7.3f} {'':>7} {'':>9} {floor[2]:7.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
