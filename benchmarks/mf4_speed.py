"""MF4 speed (issue 25, point 1): asammdf's ``MDF.extract_bus_logging`` against mad-data's read +
decode of the same signals, per file, best of ``--repeat`` in one process (imports and the DBC
load excluded on both sides), wall and CPU time and their ratios, plus mad-data's frames against
the asammdf path's (the oracle). File: the real CANedge J1939 recording (../shared/data); the
generated 1 M-frame logs are not in it yet.

    python benchmarks/mf4_speed.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data" / "can" / "css_j1939_mf4"
sys.path.insert(0, str(Path(__file__).resolve().parent))


def timed(repeat, run):
    best = None
    for _ in range(repeat):
        cpu, wall = time.process_time(), time.perf_counter()
        result = run()
        entry = (time.perf_counter() - wall, time.process_time() - cpu, result)
        best = entry if best is None or entry[0] < best[0] else best
    return best


def asammdf_side(path: Path, dbc: Path):
    from asammdf import MDF

    mdf = MDF(str(path))
    out = mdf.extract_bus_logging({"CAN": [(str(dbc), 0)]})
    mdf.close()
    return out


def ours(path: Path, dbc: Path, signals):
    from mad_data.can.database import load_database
    from mad_data.can.decode import decode, plan_signal
    from mad_data.can.readers import mf4

    database, _ = load_database(dbc)
    plans = [(database.get_message_by_name(m), plan_signal(database.get_message_by_name(m), s)) for m, s in signals]
    found = {}
    for chunk in mf4.iter_chunks(path):
        for message, plan in plans:
            rows = (chunk.can_id & 0x3FFFF00) == (message.frame_id & 0x3FFFF00)  # J1939: match on PGN
            values, ok = decode(chunk.data[rows], plan)
            found.setdefault(plan.name, []).append(values[ok])
    return {name: np.concatenate(parts) for name, parts in found.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    dbc = SHARED / "CSS-Electronics-SAE-J1939-DEMO.dbc"
    signals = [("EEC1", "EngineSpeed"), ("CCVS1", "WheelBasedVehicleSpeed")]
    files = [("j1939 (real, unsorted, unfinished)", SHARED / "00000001.MF4")] if SHARED.exists() else []
    print(f"best of {args.repeat}, one process; wall s (CPU s)")
    print(f"{'file':<40} {'asammdf':>16} {'mad-data':>16} {'ratio':>6} {'CPU ratio':>9} same values")
    for name, path in files:
        a_wall, a_cpu, out = timed(args.repeat, lambda path=path: asammdf_side(path, dbc))
        o_wall, o_cpu, got = timed(args.repeat, lambda path=path: ours(path, dbc, signals))
        same = all(
            np.array_equal(np.sort(out.get(f"{m}.{s}").samples.astype(float)), np.sort(got[s])) for m, s in signals
        )
        print(
            f"{name:<40} {a_wall:7.4f} ({a_cpu:6.4f}) {o_wall:7.4f} ({o_cpu:6.4f}) {a_wall / o_wall:6.2f} "
            f"{a_cpu / o_cpu:9.2f} {'yes' if same else 'NO'}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
