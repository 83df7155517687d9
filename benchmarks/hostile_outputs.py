"""Outputs that must not overwrite what they did not make (issue 26, point 1), each case a
``mad-data`` command in a fresh process on a folder this script lays out from the sample study:
wall time, peak memory of the child, exit status, the error line, and whether every file that was
there before is byte-identical afterwards.

    python benchmarks/hostile_outputs.py [--only NAME]

Every case must print exit 2, one ``error:`` line and ``unchanged``.
"""

from __future__ import annotations

import argparse
import hashlib
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RAW, PROCESSED = REPO / "raw", REPO / "processed"
CHANNEL = ["--channel", "speed_mps=VEHICLE_SPEED.SPEED"]


def snapshot(folder: Path) -> dict[str, str]:
    """Every file and link under ``folder``: its sha256 (a link: where it points)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        key = path.relative_to(folder).as_posix()
        if path.is_symlink():
            out[key] = "-> " + str(path.readlink())
        elif path.is_file():
            out[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def report_case(name: str, wall: float, peak_mb: float, code: int, lines: list[str], same: bool, root: Path) -> bool:
    """Print one case's row; whether it held: exit 2, one ``error:`` line, nothing changed, at most
    60 s and 2 GB."""
    good = code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and same
    good = good and wall <= 60 and peak_mb <= 2048
    outcome = (lines[0] if len(lines) == 1 else f"{len(lines)} lines: {lines[:2]}").replace(str(root) + "/", "")
    print(
        f"{name:34} {wall:>7.2f} {peak_mb:>8.0f} {code:>4}  {'unchanged' if same else 'CHANGED  '}  {outcome[:170]}",
        flush=True,
    )
    return good


def ingest(log: Path, out: Path) -> list[str]:
    return ["ingest", str(log), "--dbc", str(RAW / "can" / "vehicle.dbc"), *CHANNEL, "--out", str(out), "-q"]


def cases(root: Path):
    """``(name, arguments)`` after laying out what the case needs under ``root``."""
    log = root / "D03.log"
    subprocess.run(["sh", "-c", f"gzip -dc {RAW / 'can' / 'D03.log.gz'} > {log}"], check=True)
    csv_log = root / "panda.csv"  # a log that is a CSV, named as ingest's output would be
    csv_log.write_text("Time,Addr,Bus,Data\n0.0,180,0,0000000000000000\n0.1,180,0,0064000000000000\n")
    mine = root / "mine.csv"
    mine.write_text("notes,of,mine\n1,2,3\n")
    yield "ingest-out-is-its-log", ingest(csv_log, csv_log)
    yield "ingest-out-is-a-users-csv", ingest(log, mine)
    yield "ingest-out-missing-folder", ingest(log, root / "typo" / "t.csv")

    results = root / "results"
    subprocess.run(
        [sys.executable, "-m", "mad_data", "evaluate", str(RAW / "runs"), "--out", str(results), "-q"], check=True
    )
    (results / "notes.txt").write_text("my notes\n")
    (results / "figures" / "my_plot.png").write_bytes(b"\x89PNG mine")
    yield "evaluate-out-holds-user-files", ["evaluate", str(RAW / "runs"), "--out", str(results), "-q"]

    processed = root / "processed"
    shutil.copytree(PROCESSED, processed)
    report = root / "report"
    subprocess.run(
        [sys.executable, "-m", "mad_data", "report", "--processed", str(processed), "--out", str(report), "-q"],
        check=True,
    )
    (report / "mine.txt").write_text("mine\n")
    yield "report-out-holds-a-user-file", ["report", "--processed", str(processed), "--out", str(report), "-q"]
    yield (
        "report-out-is-the-builds-report",
        ["report", "--processed", str(processed), "--out", str(processed / "report")],
    )
    yield "report-out-inside-processed", ["report", "--processed", str(processed), "--out", str(processed / "r")]
    yield "report-out-inside-results", ["report", "--results", str(results), "--out", str(results / "r")]

    schemas = root / "schemas"
    schemas.mkdir()
    (schemas / "driver_row.schema.json").write_text('{"title": "my own schema"}\n')
    yield "schemas-out-a-users-file", ["schemas", "--out", str(schemas)]

    target = root / "my-folder"
    target.mkdir()
    (target / "thesis.tex").write_text("\\documentclass{article}\n")
    (root / "sample-link").symlink_to(target)
    yield "sample-out-a-link-to-user-files", ["sample", "--out", str(root / "sample-link"), "-q"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run only the cases whose name contains this")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="hostile-outputs-"))
    print(f"{'case':34} {'wall s':>7} {'peak MB':>8} {'exit':>4}  files      outcome")
    failures = 0
    try:
        for name, arguments in cases(root):
            if args.only and args.only not in name:
                continue
            before = snapshot(root)
            started = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "mad_data", *arguments], capture_output=True, text=True)
            wall = time.perf_counter() - started
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # the largest child so far
            lines = done.stderr.strip().splitlines()
            failures += not report_case(name, wall, peak, done.returncode, lines, snapshot(root) == before, root)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
