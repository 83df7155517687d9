"""The transcript reader's time against the transcript's size (issue 26, point 10): it must grow
linearly, not with the square of the size.

    python benchmarks/transcript_speed.py [--sizes 2 4 8] [--keep DIR]

A transcript of each size (MB) is generated from the sample study's D01.txt (its header, then
its question/answer turns repeated), and ``read_transcript`` reads it in a fresh process. Prints
the size, the wall time, the units read and the time ratio to the previous size (2.0 per
doubling is linear; 4.0 quadratic).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
from mad_data.interviews.transcript import read_transcript
start = time.perf_counter()
units, _ = read_transcript(sys.argv[1])
print(json.dumps({"s": time.perf_counter() - start, "units": len(units)}))
"""

TURNS = (
    "**Speaker 2:**\nHere you were entering the main road. Why did you drive the way you did?\n\n"
    "**Speaker 1:**\n1. The merge lane was long and there was an even gap in the main lane. I kept a generous "
    "distance from the car ahead of the gap.\n2. After joining, the right lane was full of buses. The left lane "
    "was moving, so I signalled and changed lanes.\n\n"
    "**Speaker 2:**\nNext, let's look at turning. What did you see, and what did you do?\n\n"
    "**Speaker 1:**\nIt was a plain right turn with nobody crossing // I slowed down a little before the "
    "corner // then I sped up again.\n\n"
)
HEADER = "**Post-drive Interview:**\n\n**Keywords:**\nlane change, gap\n\n**Transcript:**\n\n"


def write_transcript(path: Path, megabytes: float) -> Path:
    """A transcript of about ``megabytes`` MB: the header, then the turns repeated."""
    repeats = max(1, int(megabytes * 1e6 / len(TURNS.encode())))
    path.write_text(HEADER + TURNS * repeats, encoding="utf-8")
    return path


def measure(path: Path, timeout: float) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        return {"s": float("nan"), "units": 0, "error": proc.stderr.strip().splitlines()[-1:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="*", type=float, default=[2.0, 4.0, 8.0])
    parser.add_argument("--keep", type=Path, default=None)
    parser.add_argument("--timeout", type=float, default=600.0)
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="transcripts-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"{'MB':>6} {'seconds':>9} {'units':>8} {'ratio':>7}")
    previous = None
    for size in args.sizes:
        path = write_transcript(folder / f"D01-{size:g}MB.txt", size)
        row = measure(path, args.timeout)
        ratio = f"{row['s'] / previous:7.2f}" if previous else f"{'':>7}"
        print(f"{path.stat().st_size / 1e6:6.1f} {row['s']:9.2f} {row['units']:8d} {ratio}  {row.get('error', '')}")
        previous = row["s"]
    return 0


if __name__ == "__main__":
    sys.exit(main())
