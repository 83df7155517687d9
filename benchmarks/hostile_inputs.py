"""Hostile inputs at full size (issue 12): each attack in a fresh subprocess, printing wall time,
peak memory (VmHWM of the child, from /proc/self/status) and the outcome.

- xlsx 6 MB / 199k cells: one sheet, 8 columns, every cell cut into ten decision processes (``//``);
- xlsx ~20 MB / 199k cells of incompressible text;
- xlsx whose last row is numbered 900,000,000 (openpyxl yields every empty row before it);
- ``interviews.driver_id_pattern = "(a+)+b"`` in mad-data.toml, loaded.

    python benchmarks/hostile_inputs.py [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

CHILD = r"""
import json, sys, time
start = time.monotonic()
kind, arg = sys.argv[1], sys.argv[2]
try:
    if kind == "xlsx":
        from mad_data.interviews import read_xlsx
        units, _ = read_xlsx(arg)
        outcome = f"read {len(units)} units"
    else:
        from mad_data.study_plan.config import load_config
        load_config(arg)
        outcome = "loaded"
except Exception as exc:
    outcome = f"{type(exc).__name__}: {exc}"
hwm = next(l.split()[1] for l in open("/proc/self/status") if l.startswith("VmHWM"))
print(json.dumps({"s": time.monotonic() - start, "mb": int(hwm) / 1024, "outcome": outcome}))
"""

HEADS = ["司机编号/工况类别", "转弯", "进入主路", "稳速直行", "直线加速", "变道超车", "掉头", "通过路口"]


def write_xlsx(path: Path, rows: int, cell) -> Path:
    import openpyxl

    book = openpyxl.Workbook(write_only=True)
    sheet = book.create_sheet("S")
    sheet.append(HEADS)
    for r in range(1, rows):
        sheet.append([f"D{r:06d}"] + [cell(r, c) for c in range(1, len(HEADS))])
    book.save(path)
    return path


def far_row(path: Path) -> Path:
    small = write_xlsx(path.with_name("small.xlsx"), 3, lambda r, c: "x")
    with zipfile.ZipFile(small) as archive:
        parts = {name: archive.read(name) for name in archive.namelist()}
    sheet = next(name for name in parts if name.startswith("xl/worksheets/sheet"))
    parts[sheet] = parts[sheet].replace(b'r="3"', b'r="900000000"').replace(b'3"', b'900000000"')
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in parts.items():
            archive.writestr(name, data)
    return path


def regex_study(folder: Path) -> Path:
    subprocess.run([sys.executable, "-m", "mad_data", "sample", "--out", str(folder)], check=True, capture_output=True)
    raw = folder / "raw" if (folder / "raw" / "mad-data.toml").is_file() else folder
    config = raw / "mad-data.toml"
    text = config.read_text(encoding="utf-8")
    config.write_text(
        text.replace("[interviews]\n", '[interviews]\ndriver_id_pattern = "(a+)+b"\n', 1), encoding="utf-8"
    )
    return raw


def measure(kind: str, arg: Path) -> dict:
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-c", CHILD, kind, str(arg)], capture_output=True, text=True, timeout=900)
    if result.returncode != 0:
        return {"s": time.monotonic() - start, "mb": float("nan"), "outcome": result.stderr.strip()[-300:]}
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--keep", type=Path, help="write the inputs here and keep them")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="hostile-"))
    folder.mkdir(parents=True, exist_ok=True)
    import random
    import string

    rnd = random.Random(12)
    alphabet = string.ascii_letters + string.digits
    attacks = [
        (
            "xlsx 199k cells, 10 units per cell",
            "xlsx",
            write_xlsx(folder / "units.xlsx", 24_875, lambda r, c: "ab//" * 9 + f"{r}.{c}" + "x" * 20),
        ),
        (
            "xlsx 199k cells of random text",
            "xlsx",
            write_xlsx(folder / "random.xlsx", 24_875, lambda r, c: "".join(rnd.choices(alphabet, k=100))),
        ),
        ("xlsx last row r=900000000", "xlsx", far_row(folder / "far.xlsx")),
        ("driver_id_pattern (a+)+b", "toml", regex_study(folder / "regex")),
    ]
    print(f"{'attack':38} {'input':>9} {'wall s':>8} {'peak MB':>8}  outcome")
    for name, kind, path in attacks:
        size = f"{path.stat().st_size / 1e6:.1f} MB" if path.is_file() else "study"
        row = measure(kind, path)
        print(f"{name:38} {size:>9} {row['s']:8.1f} {row['mb']:8.0f}  {row['outcome'][:150]}")


if __name__ == "__main__":
    main()
