"""Import cost of the light entry points and the time of a no-op build, best of three runs each.

    python benchmarks/imports.py [--raw raw] [--processed processed]

Prints, for ``mad_data.core.config``, ``mad_data.can.ingest`` and ``mad_data.cli``, the
cumulative import time Python's ``-X importtime`` reports (fresh interpreter each run) and
whether pandas, scipy or matplotlib were loaded; then the wall time of ``mad-data build`` on an
already built copy of the sample (every stage skipped), against the time of starting the
interpreter with nothing imported (the floor). Targets: ≤ 0.25 s per import, ≤ 1.0 s per no-op
build.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODULES = ("mad_data.core.config", "mad_data.can.ingest", "mad_data.cli")
HEAVY = ("pandas", "scipy", "matplotlib")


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
    started = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--raw", type=Path, default=Path("raw"))
    parser.add_argument("--processed", type=Path, default=Path("processed"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'import':<24} {'best s':>8}  heavy modules loaded")
    for module in MODULES:
        runs = [import_seconds(module) for _ in range(args.repeat)]
        best = min(seconds for seconds, _ in runs)
        print(f"{module:<24} {best:8.3f}  {', '.join(runs[0][1]) or 'none'}")
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "processed"
        shutil.copytree(args.processed, out)
        build = [sys.executable, "-m", "mad_data", "build", "--raw", str(args.raw), "--out", str(out), "-q"]
        wall(build)  # the first run may rebuild what a newer toolkit writes differently
        no_op = min(wall(build) for _ in range(args.repeat))
        floor = min(wall([sys.executable, "-c", "pass"]) for _ in range(args.repeat))
    print(
        f"{'no-op mad-data build':<24} {no_op:8.3f}  (interpreter start alone {floor:.3f} s; "
        f"ratio {no_op / floor:.1f}x)"
    )


if __name__ == "__main__":
    main()
