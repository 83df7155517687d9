"""Hostile study files and config (issue 26, points 8 and 10), at full size, each a ``mad-data``
command in a fresh process on a copy of the sample study this script breaks: wall time, peak memory
(``/usr/bin/time``'s maximum resident set of the command), exit status, the error line, and whether
every input is byte-identical afterwards.

    python benchmarks/hostile_study.py [--only NAME]

Every case must print exit 2, one ``error:`` line, ``unchanged``, at most 2 GB and 60 s.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hostile_outputs import report_case, snapshot  # noqa: E402  (benchmarks/ is the script's folder)

REPO = Path(__file__).resolve().parents[1]
RAW = REPO / "raw"


def config_edit(raw: Path, old: str, new: str) -> None:
    toml = raw / "mad-data.toml"
    text = toml.read_text(encoding="utf-8")
    assert old in text, old
    toml.write_text(text.replace(old, new, 1), encoding="utf-8")


def interview_replaced(raw: Path, make) -> None:
    target = raw / "interviews" / "D01.txt"
    target.unlink()
    make(target)


def roster_row(raw: Path, number: int, row: str) -> None:
    path = raw / "drivers.csv"
    rows = path.read_text(encoding="utf-8").splitlines()
    rows[number - 1] = row
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def study_cases():
    """``(name, how to break a copy of the sample, command)``; the command's ``{raw}`` is the copy."""
    validate = ["validate", "{raw}", "-q", "-j", "2"]
    yield (
        "study-name-100MB",
        lambda raw: config_edit(raw, 'name = "', 'name = "' + "x" * (100 << 20)),
        validate,
    )
    yield (
        "dotted-key-100000-parts",
        lambda raw: (raw / "mad-data.toml").write_text(
            (raw / "mad-data.toml").read_text() + "\n" + ".".join(["a"] * 100_000) + " = 1\n"
        ),
        validate,
    )
    yield ("rate_hz-a-string", lambda raw: config_edit(raw, "rate_hz = 10.0", 'rate_hz = "10"'), validate)
    yield ("rate_hz-a-bool", lambda raw: config_edit(raw, "rate_hz = 10.0", "rate_hz = true"), validate)
    yield (
        "curation-leaves-the-study",
        lambda raw: (raw / "mad-data.toml").write_text(
            (raw / "mad-data.toml").read_text() + '\n[demos]\ncuration = "../../etc/passwd"\n'
        ),
        validate,
    )
    yield (
        "interview-links-to-dev-zero",
        lambda raw: interview_replaced(raw, lambda p: p.symlink_to("/dev/zero")),
        validate,
    )
    yield ("interview-is-a-fifo", lambda raw: interview_replaced(raw, lambda p: os.mkfifo(p)), validate)
    yield ("interview-is-a-folder", lambda raw: interview_replaced(raw, lambda p: p.mkdir()), validate)
    yield ("drivers-row-extra-column", lambda raw: roster_row(raw, 3, "D02,ordinary,can/D02.asc.gz,extra"), validate)
    yield ("drivers-row-short-a-column", lambda raw: roster_row(raw, 3, "D02,ordinary"), validate)
    yield (
        "drivers-row-short-then-build",
        lambda raw: roster_row(raw, 3, "D02,ordinary"),
        ["build", "--raw", "{raw}", "--out", "{raw}/../out", "-q", "-j", "2"],
    )

    def latin1(raw: Path) -> None:
        path = raw / "humaneval" / "participants.csv"
        text = path.read_text(encoding="utf-8").splitlines()
        text[2] = text[2] + "é"
        path.write_bytes(("\n".join(text) + "\n").encode("latin-1"))

    yield (
        "humaneval-participants-latin1",
        latin1,
        ["report", "--humaneval", "{raw}/humaneval", "--out", "{raw}/../r", "-q"],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run only the cases whose name contains this")
    args = parser.parse_args()
    print(f"{'case':32} {'wall s':>7} {'peak MB':>8} {'exit':>4}  inputs     outcome")
    failures = 0
    for name, breaks, command in study_cases():
        if args.only and args.only not in name:
            continue
        root = Path(tempfile.mkdtemp(prefix="hostile-study-"))
        try:
            raw = root / "raw"
            shutil.copytree(RAW, raw, ignore=shutil.ignore_patterns("runs"), symlinks=True)
            breaks(raw)
            before = snapshot(raw) if "fifo" not in name else None  # a FIFO cannot be read to hash it
            argv = [part.replace("{raw}", str(raw)) for part in command]
            started = time.perf_counter()
            done = subprocess.run(
                ["/usr/bin/time", "-f", "%M", sys.executable, "-m", "mad_data", *argv],
                capture_output=True,
                text=True,
                timeout=600,
            )
            wall = time.perf_counter() - started
            *lines, peak_kb = done.stderr.strip().splitlines()
            lines = [line for line in lines if not line.startswith("Command exited with non-zero status")]
            same = before is None or snapshot(raw) == before
            failures += not report_case(name, wall, int(peak_kb) / 1024, done.returncode, lines, same, raw)
        finally:
            shutil.rmtree(root, ignore_errors=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
