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

import math
import re
from array import array
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.core.errors import InputError
from mad_data.evaluate.readers import Problems, RunFailure, csv_log, decode_text, load_toml, read_bytes, read_text

CANBUS_COLUMNS = ("timestamp", "speed", "throttle", "brake")
SAMPLE_COLUMNS = ["line", "clock_s", "speed_mps", "throttle_pct", "brake_pct"]

_COLLISION = re.compile(
    r"^collision\s+time ticks:\s*(-?\d+)\s+run_time_number:\s*(-?\d+)\s+waypoints:\s*(-?\d+)\s+last_action:\s?(.*)$"
)
#: a collision line whose tick count is garbled but whose run number and waypoints are whole
#: numbers: the collision is real (the logger wrote it), so it counts, placed by its waypoints
_COLLISION_BAD_TICKS = re.compile(
    r"^collision\s+time ticks:\s*(\S*)\s+run_time_number:\s*(\d{1,16})\s+waypoints:\s*(\d{1,16})\s+last_action:\s?(.*)$"
)
_TIMES = re.compile(r"^run_time_number:\s*(-?\d+)\s+time ticks:\s*(-?\d+)\s+waypoints:\s*(-?\d+)\s*$")


@dataclass(frozen=True)
class CollisionLine:
    line: int
    ticks: int | None  # None: the tick count was unreadable (the line counts, placed by its waypoints)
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


def read_canbus(
    path: Path,
    rel: str,
    speed_unit: str,
    problems: Problems,
    *,
    max_speed_mps: float = math.inf,
    max_gap_s: float = math.inf,
    limit: int | None = None,
) -> pd.DataFrame:
    """Samples in file order, bad ones left out and reported: columns ``line``, ``clock_s``
    (Unix seconds), ``speed_mps``, ``throttle_pct``, ``brake_pct``. A speed above
    ``max_speed_mps`` is a bad sample; a timestamp more than ``max_gap_s`` after the previous
    kept sample's makes the run fail (its wall clock jumps). Kept samples are held in compact
    arrays (memory proportional to the samples, not one object per cell)."""
    data = read_bytes(path, rel, limit)
    fast = _canbus_fast(data, speed_unit, max_speed_mps, max_gap_s)
    if fast is not None:
        return fast
    text = decode_text(data, rel)
    del data
    if not text.strip():
        raise RunFailure(rel, f"empty log ({len(text.encode())} bytes)")
    header, records = csv_log(text, rel)
    missing = [c for c in CANBUS_COLUMNS if c not in header]
    if missing:
        raise RunFailure(
            rel,
            f"header must name {','.join(CANBUS_COLUMNS)}; missing {','.join(missing)} (got {','.join(header)!r})",
            1,
        )
    check = _SampleCheck(rel, header, speed_unit, max_speed_mps, problems)
    lines, values_out = array("q"), array("d")
    last_time, last_time_line = -math.inf, None
    for line, fields in records:
        values = check(line, fields)
        if values is None:
            continue
        stamp, speed, throttle, brake = values
        if stamp <= last_time:
            problems.add(
                rel,
                line,
                "monotonic",
                f"timestamp {stamp:.6f} is not after the previous sample's {last_time:.6f} (line {last_time_line})",
            )
            continue
        if last_time_line is not None and stamp - last_time > max_gap_s:
            raise RunFailure(
                rel,
                f"timestamp {stamp:.6f} is {stamp - last_time:.6g} s after the previous sample's "
                f"(line {last_time_line}), more than max_sample_gap_s = {max_gap_s:g} s: the wall "
                "clock jumps, so the samples have no consistent time base",
                line,
            )
        last_time, last_time_line = stamp, line
        lines.append(line)
        values_out.extend((stamp, speed * check.scale, throttle * 100.0, brake * 100.0))
    del text
    table = np.frombuffer(values_out, dtype=np.float64).reshape(-1, 4) if len(values_out) else np.zeros((0, 4))
    frame = pd.DataFrame(
        {
            "line": np.frombuffer(lines, dtype=np.int64) if len(lines) else np.zeros(0, np.int64),
            "clock_s": table[:, 0].copy(),
            "speed_mps": table[:, 1].copy(),
            "throttle_pct": table[:, 2].copy(),
            "brake_pct": table[:, 3].copy(),
        },
        columns=SAMPLE_COLUMNS,
    )
    frame["line"] = frame["line"].astype(np.int64)
    return frame


class _SampleCheck:
    """The four numbers of one canbus record in the log's units, or None after reporting why the
    record is not a sample (its field count, a value that is not a finite number, a negative or
    implausible speed, a pedal outside 0–1)."""

    def __init__(self, rel: str, header: list[str], speed_unit: str, max_speed_mps: float, problems: Problems):
        self.rel, self.header, self.speed_unit, self.problems = rel, header, speed_unit, problems
        self.index = [header.index(c) for c in CANBUS_COLUMNS]
        self.scale = 1 / 3.6 if speed_unit == "km/h" else 1.0
        self.max_speed_mps = max_speed_mps

    def __call__(self, line: int, fields: list[str]) -> list[float] | None:
        rel, header, index, problems = self.rel, self.header, self.index, self.problems
        if len(fields) != len(header):
            problems.add(
                rel,
                line,
                "fields",
                f"expected {len(header)} comma-separated fields "
                f"({','.join(header)}), got {len(fields)}: {','.join(fields)[:60]!r}",
            )
            return None
        values = [_float(fields[i]) for i in index]
        bad = [c for c, v in zip(CANBUS_COLUMNS, values, strict=True) if v is None]
        if bad:
            problems.add(
                rel, line, "number", f"{bad[0]} is not a number: {fields[index[CANBUS_COLUMNS.index(bad[0])]][:60]!r}"
            )
            return None
        nan = [c for c, v in zip(CANBUS_COLUMNS, values, strict=True) if not math.isfinite(v)]
        if nan:
            problems.add(
                rel, line, f"nan-{nan[0]}", f"{nan[0]} is {fields[index[CANBUS_COLUMNS.index(nan[0])]].strip()[:60]}"
            )
            return None
        return values if self._plausible(line, *values[1:]) else None

    def _plausible(self, line: int, speed: float, throttle: float, brake: float) -> bool:
        rel, unit = self.rel, self.speed_unit
        if speed < 0:
            self.problems.add(rel, line, "negative", f"negative speed {speed:g} {unit}")
            return False
        if speed * self.scale > self.max_speed_mps:
            self.problems.add(
                rel,
                line,
                "too-fast",
                f"speed {speed:g} {unit} is above max_speed_mps = {self.max_speed_mps:g} m/s, not a plausible speed",
            )
            return False
        out = [c for c, v in (("throttle", throttle), ("brake", brake)) if not 0 <= v <= 1]
        if out:
            value = throttle if out[0] == "throttle" else brake
            self.problems.add(rel, line, f"range-{out[0]}", f"{out[0]} {value:g} outside 0–1")
            return False
        return True


def _canbus_fast(data: bytes, speed_unit: str, max_speed_mps: float, max_gap_s: float) -> pd.DataFrame | None:
    """The samples of a clean log, parsed by pyarrow into float columns; None when the log is not
    plainly clean (quotes, carriage returns, non-ASCII bytes, blank or short lines, a value that is
    not a plain number or fails a check), so that the line-by-line reader names each defect. Both
    give the same numbers: pyarrow's and Python's float parsing are both correctly rounded."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if not data.isascii() or b'"' in data or b"\r" in data or not data.strip():
        return None
    first_end = data.find(b"\n")
    if first_end < 0:
        return None
    raw_header = data[:first_end].decode("ascii").split(",")
    header = [h.strip().lower() for h in raw_header]
    if any(c not in header for c in CANBUS_COLUMNS) or len(set(header)) != len(header):
        return None
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{i}" for i in range(len(header))]
    wanted = [names[header.index(c)] for c in CANBUS_COLUMNS]
    try:
        table = pacsv.read_csv(
            pa.py_buffer(data),
            # one thread: a log of a thousand rows costs pyarrow's thread pool more than its parse
            # (0.44 ms against 0.19 a log), and the workers are one per core already
            read_options=pacsv.ReadOptions(skip_rows=1, column_names=names, use_threads=False),
            parse_options=pacsv.ParseOptions(quote_char=False),
            convert_options=pacsv.ConvertOptions(
                column_types={n: pa.float64() for n in wanted}, include_columns=wanted
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError):
        return None
    lines_in_file = data.count(b"\n") + (0 if data.endswith(b"\n") else 1)
    if table.num_rows != lines_in_file - 1 or table.num_rows == 0 or any(table.column(n).null_count for n in wanted):
        return None
    stamp, speed, throttle, brake = (table.column(n).to_numpy() for n in wanted)
    del table
    scale = 1 / 3.6 if speed_unit == "km/h" else 1.0
    speed_mps = speed * scale
    gaps = np.diff(stamp)
    if not (
        np.isfinite(stamp).all()
        and np.isfinite(speed).all()
        and np.isfinite(throttle).all()
        and np.isfinite(brake).all()
        and (speed >= 0).all()
        and (speed_mps <= max_speed_mps).all()
        and ((throttle >= 0) & (throttle <= 1)).all()
        and ((brake >= 0) & (brake <= 1)).all()
        and (gaps > 0).all()
        and (gaps <= max_gap_s).all()
    ):
        return None
    # the keys in SAMPLE_COLUMNS' order: no columns= (its reindex was half the frame's cost)
    return pd.DataFrame(
        {
            "line": np.arange(2, stamp.size + 2, dtype=np.int64),
            "clock_s": stamp,
            "speed_mps": speed_mps,
            "throttle_pct": throttle * 100.0,
            "brake_pct": brake * 100.0,
        },
        copy=False,
    )


#: the largest count a collision or times line may give (ticks, run number, waypoints): exact in
#: a float64 and an int64; a larger number is not a count (the line is bad)
MAX_COUNT = 2**53


def _counts(
    match: re.Match | None, problems: Problems, rel: str, number: int, kind: str, expected: str, line: str
) -> list[int] | None:
    """The three whole numbers of a collision or times line, or None after reporting the line
    (not such a line, a negative number, or a number too large to be a count)."""
    if match is None or any(match.group(g).startswith("-") for g in (1, 2, 3)):
        problems.add(rel, number, kind, f"{expected}: {line[:60]!r}")
        return None
    if any(len(match.group(g)) > 16 or int(match.group(g)) > MAX_COUNT for g in (1, 2, 3)):
        problems.add(
            rel,
            number,
            f"{kind}-count",
            f"a count above {MAX_COUNT} (2**53) is not a tick, run or waypoint count: {line[:60]!r}",
        )
        return None
    return [int(match.group(g)) for g in (1, 2, 3)]


def read_collisions(path: Path, rel: str, problems: Problems, limit: int | None = None) -> list[CollisionLine]:
    out = []
    for number, raw in enumerate(read_text(path, rel, limit).splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        match = _COLLISION.match(line)
        if match is None or _bad_count(match):
            salvaged = _salvage_collision(line, number, rel, problems)
            if salvaged is not None:
                out.append(salvaged)
                continue
        counts = _counts(
            match,
            problems,
            rel,
            number,
            "collision",
            "not a collision line (expected `collision time "
            "ticks: <int> run_time_number: <int> waypoints: <int> last_action: <text>`)",
            line,
        )
        if counts is None:
            continue
        out.append(CollisionLine(number, *counts, match.group(4).strip()))
    return out


def _bad_count(match: re.Match) -> bool:
    return any(len(match.group(g)) > 16 or int(match.group(g)) > MAX_COUNT for g in (1, 2, 3))


def _salvage_collision(line: str, number: int, rel: str, problems: Problems) -> CollisionLine | None:
    """A collision line with a garbled tick count but a whole run number and waypoint count:
    counted, with its ticks to be placed by its waypoints (:mod:`mad_data.evaluate.timebase`),
    and reported so the run is ``partial`` and says why."""
    match = _COLLISION_BAD_TICKS.match(line)
    if match is None or int(match.group(2)) > MAX_COUNT or int(match.group(3)) > MAX_COUNT:
        return None
    problems.add(
        rel,
        number,
        "collision-bad-ticks",
        f"tick count {match.group(1)[:24]!r} is not a count; the collision counts, its time placed by its "
        f"waypoints ({int(match.group(3))} in run_time_number {int(match.group(2))})",
    )
    return CollisionLine(number, None, int(match.group(2)), int(match.group(3)), match.group(4).strip())


def read_times(path: Path, rel: str, problems: Problems, limit: int | None = None) -> list[Segment]:
    """Completed route segments, by run number; a repeated number is reported and the first kept,
    a missing number is reported (its ticks and waypoints count as 0)."""
    seen: dict[int, Segment] = {}
    for number, raw in enumerate(read_text(path, rel, limit).splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        counts = _counts(
            _TIMES.match(line),
            problems,
            rel,
            number,
            "times",
            "not a times line (expected `run_time_number: <int> time ticks: <int> waypoints: <int>`)",
            line,
        )
        if counts is None:
            continue
        segment = Segment(number, *counts)
        if segment.number in seen:
            problems.add(
                rel,
                number,
                "times-repeat",
                f"run_time_number {segment.number} again (first at line {seen[segment.number].line}); first kept",
            )
            continue
        seen[segment.number] = segment
    segments = [seen[k] for k in sorted(seen)]
    missing = (segments[-1].number + 1 - len(segments)) if segments else 0
    if missing:
        gaps, expected = [], 0  # the first few numbers without a line, found without listing them all
        for segment in segments:
            gaps.extend(range(expected, min(segment.number, expected + 10 - len(gaps))))
            expected = segment.number + 1
            if len(gaps) >= 10:
                break
        shown = ", ".join(map(str, gaps[:10])) + (f", … ({missing} in all)" if missing > 10 else "")
        problems.add(
            rel, None, "times-gap", f"no line for run_time_number {shown}: those segments count 0 ticks and 0 waypoints"
        )
    return segments


RUN_META_KEYS = {"fixed_step_s": float, "final_ticks": int}


def read_run_meta(path: Path) -> dict:
    """``run.toml``: ``fixed_step_s`` (seconds per tick) and ``final_ticks`` (ticks of the open
    segment when the run was stopped). Bad content is an :class:`InputError`, like any config."""
    data, text = load_toml(path, InputError)
    return {key: _run_meta_value(path, text, key, value) for key, value in data.items()}


def _run_meta_value(path: Path, text: str, key: str, value) -> float | int:
    line = next((n for n, t in enumerate(text.splitlines(), 1) if re.match(rf"\s*{re.escape(key)}\s*=", t)), None)
    if key not in RUN_META_KEYS:
        raise InputError(path, f"unknown key; expected {', '.join(RUN_META_KEYS)}", line=line, field=key)
    kind = RUN_META_KEYS[key]
    if kind is int and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
        raise InputError(path, f"expected a whole number of ticks ≥ 0, got {value!r}", line=line, field=key)
    if kind is float and (isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1):
        raise InputError(path, f"expected seconds per tick in (0, 1], got {value!r}", line=line, field=key)
    return kind(value)
