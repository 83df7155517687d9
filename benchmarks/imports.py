"""Import cost of the light entry points and the time of a no-op build, best of three runs each.

    python benchmarks/imports.py [--raw raw] [--processed processed]

Prints, for ``mad_data.core.config``, ``mad_data.can.ingest`` and ``mad_data.cli``, the
cumulative import time Python's ``-X importtime`` reports (fresh interpreter each run) and
whether pandas, scipy or matplotlib were loaded; then the wall and CPU time of ``mad-data build``
on an already built copy of the sample (every stage skipped) and the heavy libraries it loaded,
against the time of starting the interpreter with nothing imported (the floor), and the ratio.
On a loaded machine wall time grows with the load and CPU time much less: both are printed.
Targets: ≤ 0.25 s per import, ≤ 1.0 s per no-op build.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODULES = ("mad_data.core.config", "mad_data.can.ingest", "mad_data.cli")
HEAVY = ("pandas", "scipy", "matplotlib")
#: what a no-op build should not load (the card's table once loaded pandas and pyarrow)
NO_OP_HEAVY = ("pandas", "numpy", "pyarrow", "scipy", "matplotlib", "cantools")
IMPORT_TARGET_S = 0.25
NO_OP_TARGET_S = 1.0


def import_seconds(module: str) -> tuple[float, list[str]]:
    code = f"import {module}, sys; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True, check=True)
    total = 0
    for line in done.stderr.splitlines():
        parts = line.split("|")
        if len(parts) == 3 and parts[2].strip() == module:
            total = int(parts[1])
    return total / 1e6, [m for m in done.stdout.strip().split(",") if m]


def wall(command: list[str]) -> float:
    return timed(command)[0]


def timed(command: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, of the child) of one run of ``command``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    elapsed = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return elapsed, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def loaded(command: list[str]) -> list[str]:
    """The libraries of NO_OP_HEAVY that ``command`` (a Python one) imported, by ``-X importtime``."""
    done = subprocess.run([command[0], "-X", "importtime", *command[1:]], capture_output=True, text=True, check=True)
    names = {line.split("|")[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
    return [name for name in NO_OP_HEAVY if name in names]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raw", type=Path, default=Path("raw"))
    parser.add_argument("--processed", type=Path, default=Path("processed"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'import':<24} {'best s':>8}  target  heavy modules loaded")
    for module in MODULES:
        runs = [import_seconds(module) for _ in range(args.repeat)]
        best = min(seconds for seconds, _ in runs)
        print(f"{module:<24} {best:8.3f}  {IMPORT_TARGET_S:<6}  {', '.join(runs[0][1]) or 'none'}")
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "processed"
        shutil.copytree(args.processed, out)
        build = [sys.executable, "-m", "mad_data", "build", "--raw", str(args.raw), "--out", str(out), "-q"]
        wall(build)  # the first run may rebuild what a newer toolkit writes differently
        runs = [timed(build) for _ in range(args.repeat)]
        floors = [timed([sys.executable, "-c", "pass"]) for _ in range(args.repeat)]
        heavy = loaded(build)
    no_op, no_op_cpu = min(w for w, _ in runs), min(c for _, c in runs)  # best of each
    floor, floor_cpu = min(w for w, _ in floors), min(c for _, c in floors)
    print(
        f"{'no-op mad-data build':<24} {no_op:8.3f}  {NO_OP_TARGET_S:<6}  {', '.join(heavy) or 'none'}\n"
        f"  wall {no_op:.3f} s, CPU {no_op_cpu:.3f} s; interpreter start alone (the floor): wall {floor:.3f} s, "
        f"CPU {floor_cpu:.3f} s; above the floor: wall {no_op - floor:.3f} s, CPU {no_op_cpu - floor_cpu:.3f} s; "
        f"ratio to the floor: wall {no_op / floor:.1f}x, CPU {no_op_cpu / max(floor_cpu, 1e-6):.1f}x"
    )


if __name__ == "__main__":
    main()
