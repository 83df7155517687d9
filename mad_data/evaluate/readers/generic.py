"""The generic telemetry format, for simulators other than the framework (``docs/evaluate.md``).

``telemetry*.csv`` / ``telemetry*.parquet``: one row per sample.

| column | required | meaning |
| --- | --- | --- |
| ``t_s`` | yes | simulator time, seconds (any origin), strictly increasing |
| ``speed_mps`` / ``speed_kmh`` / ``speed_mph`` | exactly one | speed; the suffix is the unit |
| ``throttle_pct`` (0–100) or ``throttle`` (0–1) | no | accelerator |
| ``brake_pct`` (0–100) or ``brake`` (0–1) | no | brake |
| ``x_m``, ``y_m`` | no (both or neither) | position, metres |
| ``odometer_m`` | no | distance driven, metres, non-decreasing |

``events*.csv`` / ``events*.parquet``: ``t_s``, ``type`` (``collision`` counts; other types are
ignored), optional ``detail``. Line numbers of Parquet files are 1-based row numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.evaluate.readers import Problems, RunFailure, csv_log, read_text
from mad_data.evaluate.readers.generic_parquet import BATCH_ROWS, header_of, open_parquet, read_parquet_telemetry

SPEED_UNITS = {"speed_mps": 1.0, "speed_kmh": 1 / 3.6, "speed_mph": 0.44704}
PEDALS = {"throttle": ("throttle_pct", "throttle"), "brake": ("brake_pct", "brake")}
OUT_COLUMNS = ["line", "clock_s", "speed_mps", "throttle_pct", "brake_pct", "x_m", "y_m", "odometer_m"]


@dataclass(frozen=True)
class Event:
    line: int
    t_s: float
    type: str
    detail: str


def _table(
    path: Path, rel: str, limit: int | None = None
) -> tuple[list[str], Iterable[tuple[int, list[str | float | None]]], bool]:
    """Header and (line, values) rows of a CSV or Parquet table; CSV values stay text."""
    if path.name.lower().endswith(".parquet"):
        handle = open_parquet(path, rel)
        return header_of(handle), _parquet_rows(handle, rel), True
    text = read_text(path, rel, limit)
    if not text.strip():
        raise RunFailure(rel, f"empty table ({len(text.encode())} bytes)")
    header, records = csv_log(text, rel)
    return header, list(records), False


def _parquet_rows(handle, rel: str) -> Iterator[tuple[int, list]]:
    """(row number, values) of a Parquet table, a batch at a time (never the whole table in rows)."""
    line = 0
    try:
        for batch in handle.iter_batches(batch_size=BATCH_ROWS):
            for values in zip(*(column.to_pylist() for column in batch.columns), strict=True):
                line += 1
                yield line, list(values)
    except RunFailure:
        raise
    except Exception as exc:  # a damaged page
        raise RunFailure(rel, f"not a readable Parquet file ({exc})", line + 1) from None


def _number(value) -> float | None:
    if value is None:
        return math.nan
    if isinstance(value, str):
        value = value.strip()
        if value == "":
            return math.nan
        try:
            return float(value)
        except ValueError:
            return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _telemetry_columns(header: list[str], rel: str) -> tuple[dict[str, str], dict[str, float]]:
    """The column of each quantity the table holds (``t_s``, ``speed``, the pedals, ``x_m``/``y_m``,
    ``odometer_m``) and the factor to SI units / 0–100 % of the speed and pedals."""
    if "t_s" not in header:
        raise RunFailure(rel, f"no t_s column (got {','.join(header)!r})", 1)
    speeds = [c for c in SPEED_UNITS if c in header]
    if len(speeds) != 1:
        raise RunFailure(
            rel,
            f"exactly one speed column is needed, one of {', '.join(SPEED_UNITS)} (got {', '.join(speeds) or 'none'})",
            1,
        )
    columns = {"t_s": "t_s", "speed": speeds[0]}
    scales = {"speed": SPEED_UNITS[speeds[0]]}
    for pedal, (pct, frac) in PEDALS.items():
        if pct in header and frac in header:
            raise RunFailure(rel, f"both {pct} and {frac}: give one", 1)
        if pct in header:
            columns[pedal], scales[pedal] = pct, 1.0
        elif frac in header:
            columns[pedal], scales[pedal] = frac, 100.0
    if ("x_m" in header) != ("y_m" in header):
        raise RunFailure(rel, "x_m and y_m come together", 1)
    for extra in ("x_m", "y_m", "odometer_m"):
        if extra in header:
            columns[extra] = extra
    return columns, scales


class _SampleCheck:
    """One telemetry row's quantities (speed and pedals scaled), or None after reporting why the
    row is not a sample (its field count, a value that is not a finite number, a negative or
    implausible speed, a pedal out of range). Order in time is checked by the caller."""

    def __init__(self, rel: str, header: list[str], problems: Problems, max_speed_mps: float) -> None:
        self.rel, self.width, self.problems, self.max_speed_mps = rel, len(header), problems, max_speed_mps
        self.columns, self.scales = _telemetry_columns(header, rel)
        self.position = {name: header.index(col) for name, col in self.columns.items()}

    def __call__(self, line: int, values: list) -> dict[str, float] | None:
        rel, columns, problems = self.rel, self.columns, self.problems
        if len(values) != self.width:
            problems.add(rel, line, "fields", f"expected {self.width} fields, got {len(values)}")
            return None
        parsed = {name: _number(values[i]) for name, i in self.position.items()}
        bad = [n for n, v in parsed.items() if v is None]
        if bad:
            problems.add(rel, line, "number", f"{columns[bad[0]]} is not a number: {values[self.position[bad[0]]]!r}")
            return None
        nan = [n for n, v in parsed.items() if not math.isfinite(v)]
        if nan:
            problems.add(rel, line, f"nan-{nan[0]}", f"{columns[nan[0]]} is missing or not finite")
            return None
        return self._scaled(line, parsed)

    def _scaled(self, line: int, parsed: dict[str, float]) -> dict[str, float] | None:
        rel, columns, scales, problems = self.rel, self.columns, self.scales, self.problems
        speed = parsed["speed"] * scales["speed"]
        if speed < 0:
            problems.add(rel, line, "negative", f"negative speed {parsed['speed']:g} ({columns['speed']})")
            return None
        if speed > self.max_speed_mps:
            problems.add(
                rel,
                line,
                "too-fast",
                f"speed {parsed['speed']:g} ({columns['speed']}) is above "
                f"max_speed_mps = {self.max_speed_mps:g} m/s, not a plausible speed",
            )
            return None
        pedals = {pedal: parsed[pedal] * scales[pedal] for pedal in PEDALS if pedal in parsed}
        out_of_range = [p for p, v in pedals.items() if not 0 <= v <= 100]
        if out_of_range:
            p = out_of_range[0]
            problems.add(
                rel, line, f"range-{p}", f"{columns[p]} {parsed[p]:g} outside {'0–100' if scales[p] == 1.0 else '0–1'}"
            )
            return None
        return {**parsed, "speed": speed, **pedals}


def read_telemetry(
    path: Path, rel: str, problems: Problems, *, max_speed_mps: float = math.inf, limit: int | None = None
) -> tuple[pd.DataFrame, dict]:
    """Samples (SI units) and what the table holds: ``{"pedals": [...], "xy": bool, "odometer": bool}``.
    A speed above ``max_speed_mps`` is a bad sample."""
    header, rows, parquet = _table(path, rel, limit)
    check = _SampleCheck(rel, header, problems, max_speed_mps)
    if parquet:  # vectorised, in batches: a table of millions of rows in bounded memory
        frame = read_parquet_telemetry(
            open_parquet(path, rel), rel, problems, check.columns, check.scales, max_speed_mps
        )
        return frame, _info(check.columns)
    out, last_t, last_line, last_odo = [], -math.inf, None, -math.inf
    for line, values in rows:
        sample = check(line, values)
        if sample is None:
            continue
        t = sample["t_s"]
        if t <= last_t:
            problems.add(
                rel,
                line,
                "monotonic",
                f"t_s {t:.6f} is not after the previous sample's {last_t:.6f} (line {last_line})",
            )
            continue
        odo = sample.get("odometer_m", math.nan)
        if "odometer_m" in sample and odo < last_odo:
            problems.add(rel, line, "odometer", f"odometer_m {odo:g} is below the previous sample's {last_odo:g}")
            continue
        last_t, last_line = t, line
        if "odometer_m" in sample:
            last_odo = odo
        out.append(
            (
                line,
                t,
                sample["speed"],
                sample.get("throttle", math.nan),
                sample.get("brake", math.nan),
                sample.get("x_m", math.nan),
                sample.get("y_m", math.nan),
                odo,
            )
        )
    frame = pd.DataFrame(out, columns=OUT_COLUMNS)
    frame["line"] = frame["line"].astype(np.int64)
    return frame, _info(check.columns)


def _info(columns: dict[str, str]) -> dict:
    return {
        "pedals": sorted(p for p in PEDALS if p in columns),
        "xy": "x_m" in columns,
        "odometer": "odometer_m" in columns,
    }


def read_events(path: Path, rel: str, problems: Problems, limit: int | None = None) -> list[Event]:
    """Collision events in time order (other event types are ignored)."""
    header, rows, _ = _table(path, rel, limit)
    for column in ("t_s", "type"):
        if column not in header:
            raise RunFailure(rel, f"an events table needs t_s and type columns (got {','.join(header)!r})", 1)
    it, iy = header.index("t_s"), header.index("type")
    idetail = header.index("detail") if "detail" in header else None
    events = []
    for line, values in rows:
        if len(values) != len(header):
            problems.add(rel, line, "fields", f"expected {len(header)} fields, got {len(values)}")
            continue
        t = _number(values[it])
        if t is None or not math.isfinite(t):
            problems.add(rel, line, "event-time", f"t_s is not a number: {values[it]!r}")
            continue
        kind = str(values[iy]).strip().lower()
        if kind != "collision":
            continue
        detail = "" if idetail is None or values[idetail] is None else str(values[idetail]).strip()
        events.append(Event(line, t, kind, detail))
    return sorted(events, key=lambda e: (e.t_s, e.line))
