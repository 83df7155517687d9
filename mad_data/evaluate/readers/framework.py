"""The alignment framework's own logs.

- ``canbus_log*.csv``: ``timestamp,speed,throttle,brake``; Unix wall-clock seconds, speed in
  km/h (``canbus_speed_unit``), pedals 0–1. Converted here to m/s and 0–100 %.
- ``collision*.txt``: ``collision time ticks: <int> run_time_number: <int> waypoints: <int>
  last_action: <text>``; ticks and waypoints count from the start of the current route segment
  (they restart at each destination). Later forks append ``other_actor_type: …`` and the like;
  that text stays part of ``last_action``.
- ``times*.txt``: ``run_time_number: <int> time ticks: <int> waypoints: <int>``, one line per
  destination reached: the segment's ticks and waypoints.
- ``run.toml`` (optional, written by the researcher): ``fixed_step_s``, and ``final_ticks``: the
  world tick the framework prints when it is stopped ("this is the world tick:"), i.e. the ticks
  of the segment still open at the end.
"""

from __future__ import annotations

import csv
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.errors import InputError
from mad_data.evaluate.readers import Problems, RunFailure, read_text, text_stream

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

CANBUS_COLUMNS = ("timestamp", "speed", "throttle", "brake")
SAMPLE_COLUMNS = ["line", "clock_s", "speed_mps", "throttle_pct", "brake_pct"]

_COLLISION = re.compile(
    r"^collision\s+time ticks:\s*(-?\d+)\s+run_time_number:\s*(-?\d+)\s+waypoints:\s*(-?\d+)\s+last_action:\s?(.*)$")
_TIMES = re.compile(r"^run_time_number:\s*(-?\d+)\s+time ticks:\s*(-?\d+)\s+waypoints:\s*(-?\d+)\s*$")


@dataclass(frozen=True)
class CollisionLine:
    line: int
    ticks: int
    segment: int
    waypoints: int
    last_action: str


@dataclass(frozen=True)
class Segment:
    line: int
    number: int
    ticks: int
    waypoints: int


def _float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def read_canbus(path: Path, rel: str, speed_unit: str, problems: Problems) -> pd.DataFrame:
    """Samples in file order, bad ones left out and reported: columns ``line``, ``clock_s``
    (Unix seconds), ``speed_mps``, ``throttle_pct``, ``brake_pct``."""
    text = read_text(path, rel)
    if not text.strip():
        raise RunFailure(rel, f"empty log ({len(text.encode())} bytes)")
    reader = csv.reader(text_stream(text))
    header = [h.strip().lower() for h in next(reader)]
    missing = [c for c in CANBUS_COLUMNS if c not in header]
    if missing:
        raise RunFailure(rel, f"header must name {','.join(CANBUS_COLUMNS)}; missing {','.join(missing)} "
                              f"(got {','.join(header)!r})", 1)
    index = [header.index(c) for c in CANBUS_COLUMNS]
    scale = 1 / 3.6 if speed_unit == "km/h" else 1.0
    rows: list[tuple] = []
    previous_line = 1
    last_time, last_time_line = -math.inf, None
    for fields in reader:
        line = previous_line + 1
        previous_line = reader.line_num
        if not fields or all(not f.strip() for f in fields):
            continue
        if len(fields) != len(header):
            problems.add(rel, line, "fields", f"expected {len(header)} comma-separated fields "
                                              f"({','.join(header)}), got {len(fields)}: {','.join(fields)[:60]!r}")
            continue
        values = [_float(fields[i]) for i in index]
        bad = [c for c, v in zip(CANBUS_COLUMNS, values) if v is None]
        if bad:
            problems.add(rel, line, "number", f"{bad[0]} is not a number: {fields[index[CANBUS_COLUMNS.index(bad[0])]]!r}")
            continue
        stamp, speed, throttle, brake = values
        nan = [c for c, v in zip(CANBUS_COLUMNS, values) if not math.isfinite(v)]
        if nan:
            problems.add(rel, line, f"nan-{nan[0]}", f"{nan[0]} is {fields[index[CANBUS_COLUMNS.index(nan[0])]].strip()}")
            continue
        if speed < 0:
            problems.add(rel, line, "negative", f"negative speed {speed:g} {speed_unit}")
            continue
        out = [c for c, v in (("throttle", throttle), ("brake", brake)) if not 0 <= v <= 1]
        if out:
            value = throttle if out[0] == "throttle" else brake
            problems.add(rel, line, f"range-{out[0]}", f"{out[0]} {value:g} outside 0–1")
            continue
        if stamp <= last_time:
            problems.add(rel, line, "monotonic", f"timestamp {stamp:.6f} is not after the previous sample's "
                                                 f"{last_time:.6f} (line {last_time_line})")
            continue
        last_time, last_time_line = stamp, line
        rows.append((line, stamp, speed * scale, throttle * 100.0, brake * 100.0))
    frame = pd.DataFrame(rows, columns=SAMPLE_COLUMNS)
    frame["line"] = frame["line"].astype(np.int64)
    return frame


def read_collisions(path: Path, rel: str, problems: Problems) -> list[CollisionLine]:
    out = []
    for number, raw in enumerate(read_text(path, rel).splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        match = _COLLISION.match(line)
        if not match or any(int(match.group(g)) < 0 for g in (1, 2, 3)):
            problems.add(rel, number, "collision",
                         "not a collision line (expected `collision time ticks: <int> run_time_number: <int> "
                         f"waypoints: <int> last_action: <text>`): {line[:60]!r}")
            continue
        out.append(CollisionLine(number, int(match.group(1)), int(match.group(2)), int(match.group(3)),
                                 match.group(4).strip()))
    return out


def read_times(path: Path, rel: str, problems: Problems) -> list[Segment]:
    """Completed route segments, by run number; a repeated number is reported and the first kept,
    a missing number is reported (its ticks and waypoints count as 0)."""
    seen: dict[int, Segment] = {}
    for number, raw in enumerate(read_text(path, rel).splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        match = _TIMES.match(line)
        if not match or any(int(match.group(g)) < 0 for g in (1, 2, 3)):
            problems.add(rel, number, "times", "not a times line (expected `run_time_number: <int> time ticks: <int> "
                                               f"waypoints: <int>`): {line[:60]!r}")
            continue
        segment = Segment(number, int(match.group(1)), int(match.group(2)), int(match.group(3)))
        if segment.number in seen:
            problems.add(rel, number, "times-repeat", f"run_time_number {segment.number} again "
                                                      f"(first at line {seen[segment.number].line}); first kept")
            continue
        seen[segment.number] = segment
    segments = [seen[k] for k in sorted(seen)]
    expected = set(range(len(segments) and segments[-1].number + 1))
    gaps = sorted(expected - set(seen))
    if gaps:
        problems.add(rel, None, "times-gap", f"no line for run_time_number {', '.join(map(str, gaps))}: "
                                             "those segments count 0 ticks and 0 waypoints")
    return segments


RUN_META_KEYS = {"fixed_step_s": float, "final_ticks": int}


def read_run_meta(path: Path) -> dict:
    """``run.toml``: ``fixed_step_s`` (seconds per tick) and ``final_ticks`` (ticks of the open
    segment when the run was stopped). Bad content is an :class:`InputError`, like any config."""
    rel = path
    text = path.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        raise InputError(rel, f"not valid TOML: {exc}", line=int(match.group(1)) if match else None) from None
    out = {}
    for key, value in data.items():
        line = next((n for n, t in enumerate(text.splitlines(), 1) if re.match(rf"\s*{re.escape(key)}\s*=", t)), None)
        if key not in RUN_META_KEYS:
            raise InputError(rel, f"unknown key; expected {', '.join(RUN_META_KEYS)}", line=line, field=key)
        kind = RUN_META_KEYS[key]
        if kind is int and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
            raise InputError(rel, f"expected a whole number of ticks ≥ 0, got {value!r}", line=line, field=key)
        if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1):
            raise InputError(rel, f"expected seconds per tick in (0, 1], got {value!r}", line=line, field=key)
        out[key] = kind(value)
    return out
