"""Generic Parquet telemetry (issue 26, point 10): read in bounded batches and vectorised, with
the same samples and problems as the row-by-row reader, and a 5 M-row table scored in bounded
memory (the issue: ``MemoryError`` in a worker, exit 1, no results)."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import mad_data.evaluate.readers.generic as generic
from mad_data.evaluate.readers import Problems, RunFailure
from mad_data.evaluate.readers.generic import read_telemetry


def _table(n=2000, odometer=False, text_speed=False):
    rng = np.random.default_rng(1)
    t = np.arange(n) * 0.1
    t[50] = t[49]  # not after the previous sample
    t[300] = 1.0  # far back
    speed = rng.uniform(0, 20, n)
    speed[10], speed[20], speed[30] = -1, np.nan, 500
    throttle = rng.uniform(0, 1, n)
    throttle[40] = 1.5
    columns = {"t_s": t, "speed_kmh": speed, "throttle": throttle, "brake": rng.uniform(0, 1, n)}
    if odometer:
        odo = np.cumsum(np.nan_to_num(speed).clip(0, 30) * 0.1)
        odo[70] = 0
        columns["odometer_m"] = odo
    table = pa.table(columns)
    if text_speed:
        text = [f"{v:.17g}" for v in speed]
        text[60], text[61] = "fast", " "
        table = table.set_column(1, "speed_kmh", pa.array(text))
    return table


def _both(path, monkeypatch, fail=False):
    """(frame, info, problems) of the vectorised reader, then of the row-by-row one."""
    out = []
    for rowwise in (False, True):
        real = generic._table.__wrapped__ if hasattr(generic._table, "__wrapped__") else generic._table
        if rowwise:
            monkeypatch.setattr(generic, "_table", lambda *a, real=real: real(*a)[:2] + (False,))
        problems = Problems(fail=fail)
        try:
            frame, info = read_telemetry(path, path.name, problems, max_speed_mps=100)
        except RunFailure as exc:
            out.append(str(exc))
            continue
        finally:
            monkeypatch.setattr(generic, "_table", real)
        out.append((frame, info, problems.texts()))
    return out


@pytest.mark.parametrize("odometer", [False, True])
@pytest.mark.parametrize("text_speed", [False, True])
def test_parquet_batches_read_what_the_row_reader_reads(tmp_path, monkeypatch, odometer, text_speed):
    path = tmp_path / "telemetry.parquet"
    pq.write_table(_table(odometer=odometer, text_speed=text_speed), path, row_group_size=700)
    monkeypatch.setattr("mad_data.evaluate.readers.generic_parquet.BATCH_ROWS", 512)  # several batches
    (fast, fast_info, fast_problems), (rows, rows_info, rows_problems) = _both(path, monkeypatch)
    pd.testing.assert_frame_equal(fast, rows)
    assert fast_info == rows_info
    assert fast_problems == rows_problems
    assert "telemetry.parquet:11: negative speed -1 (speed_kmh)" in fast_problems
    if not odometer:
        assert (
            "telemetry.parquet:51: t_s 4.900000 is not after the previous sample's 4.900000 (line 50) "
            "(2 such lines: 51, 301)"
        ) in fast_problems
    if text_speed:
        assert "telemetry.parquet:61: speed_kmh is not a number: 'fast'" in fast_problems


def test_parquet_fail_mode_stops_at_the_first_bad_row(tmp_path, monkeypatch):
    path = tmp_path / "telemetry.parquet"
    pq.write_table(_table(), path)
    fast, rows = _both(path, monkeypatch, fail=True)
    assert fast == rows == f"{path.name}:11: negative speed -1 (speed_kmh)"


CHILD = r"""
import json, sys, time
from pathlib import Path
from mad_data.evaluate.readers import Problems
from mad_data.evaluate.readers.generic import read_telemetry
start = time.perf_counter()
frame, info = read_telemetry(Path(sys.argv[1]), "telemetry.parquet", Problems(), max_speed_mps=100)
wall = time.perf_counter() - start
peak = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM:'))
print(json.dumps({"rows": len(frame), "mean": float(frame.speed_mps.mean()), "wall_s": wall, "peak_mb": peak / 1024}))
"""


@pytest.mark.slow
def test_a_5m_row_parquet_is_read_in_bounded_memory(tmp_path):
    rows = 5_000_000
    t = np.arange(rows, dtype=np.float64) * 0.01
    path = tmp_path / "telemetry.parquet"
    pq.write_table(pa.table({"t_s": t, "speed_mps": 8.0 + np.sin(t), "throttle": np.full(rows, 0.2)}), path)
    assert path.stat().st_size > 30e6
    result = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["rows"] == rows
    assert report["mean"] == pytest.approx(8.0, abs=1e-3)
    assert report["peak_mb"] < 1536, (
        report
    )  # the row lists took gigabytes; issue 26 asks <= 2 GB (pyarrow's pools vary by release)
    assert report["wall_s"] < 30, report
