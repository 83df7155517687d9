"""The calling process's peak (VmHWM) of ``mad-data evaluate`` at two fleet sizes, and its growth a run.

    python benchmarks/evaluate_peak.py --runs 500 3000 [--jobs 2] [--figures]

Fleets are ``fleet_evaluate.write_fleet``'s (a pool of 100 generated runs, hard-linked); each is
evaluated by ``python -m mad_data.cli evaluate RUNS --out OUT --jobs N --config CFG`` (CFG: the
fleet's ``mad-data.toml``, with ``figures = false`` unless ``--figures``), in a child process that
reads its own ``/proc/self/status`` at exit: the workers' memory is not in it. Linux only.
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

from fleet_evaluate import write_fleet  # noqa: E402

#: runs the command in this process and prints its VmHWM on stderr at exit
_WRAPPER = """
import atexit, runpy, sys
def report():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            sys.stderr.write("VMHWM " + line.split()[1] + "\\n")
atexit.register(report)
sys.argv = ["mad-data", *sys.argv[1:]]
runpy.run_module("mad_data.cli", run_name="__main__")
"""


def peak_kb(runs: int, folder: Path, jobs: int, figures: bool) -> tuple[int, float, float]:
    """VmHWM (KB), wall and CPU seconds of the calling process for a fleet of ``runs``."""
    root = folder / f"fleet-{runs}" / "runs"
    write_fleet(root, runs, 100)
    config = folder / f"fleet-{runs}" / "cfg.toml"
    text = (root / "mad-data.toml").read_text(encoding="utf-8")
    if not figures:
        text = text.replace("[evaluate]\n", "[evaluate]\nfigures = false\n", 1)
    config.write_text(text, encoding="utf-8")
    command = [sys.executable, "-c", _WRAPPER, "evaluate", str(root), "--out", str(folder / f"out-{runs}")]
    command += ["--jobs", str(jobs), "--config", str(config)]
    before, start = os.times(), time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    wall, after = time.perf_counter() - start, os.times()
    cpu = (after.children_user + after.children_system) - (before.children_user + before.children_system)
    (line,) = [x for x in done.stderr.splitlines() if x.startswith("VMHWM ")]
    return int(line.split()[1]), wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, nargs=2, default=[500, 3000])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--figures", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="mad-data-peak-") as tmp:
        results = [(n, *peak_kb(n, Path(tmp), args.jobs, args.figures)) for n in args.runs]
    for n, kb, wall, cpu in results:
        print(f"{n:>7} runs  VmHWM {kb:>9,} KB  wall {wall:6.1f} s  CPU {cpu:6.1f} s (with the workers)")
    (small, a, *_), (large, b, *_) = results
    print(f"growth: {(b - a) / (large - small):.2f} KB a run between {small} and {large} runs")


if __name__ == "__main__":
    main()
