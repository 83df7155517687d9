"""Generic telemetry from Parquet, in bounded batches and vectorised (``generic.py`` reads CSV
row by row; this module gives the same samples and problems for a Parquet table).

A 5 M-row table is 40 MB on disk; as a list of Python rows it is gigabytes. Here only the columns
the format names are read, ``BATCH_ROWS`` at a time, each straight into float64 arrays; the
samples kept are eight float columns (64 bytes a row), and the checks are array operations.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mad_data.evaluate.readers import Problems, RunFailure

#: rows converted at a time (a batch of the needed columns is a few MB)
BATCH_ROWS = 262_144


def open_parquet(path, rel: str):
    import pyarrow.parquet as pq

    try:
        return pq.ParquetFile(path)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise RunFailure(rel, f"not a readable Parquet file ({exc})") from None


def header_of(handle) -> list[str]:
    return [str(name).strip().lower() for name in handle.schema_arrow.names]


def _floats(column):
    """``(values, bad)``: a column as float64 (null and empty text are NaN: missing) and a mask of
    the values that are not numbers at all (text that does not parse, a date, a list)."""
    import pyarrow as pa
    import pyarrow.types as pt

    kind = column.type
    if pt.is_integer(kind) or pt.is_floating(kind) or pt.is_boolean(kind) or pt.is_decimal(kind) or pt.is_null(kind):
        values = column.cast(pa.float64()).to_numpy(zero_copy_only=False)
        return np.asarray(values, dtype=np.float64), np.zeros(len(values), dtype=bool)
    if pt.is_string(kind) or pt.is_large_string(kind):
        text = pd.Series(column.to_pandas(), dtype=object).str.strip()
        missing = text.isna() | (text == "")
        values = pd.to_numeric(text.where(~missing), errors="coerce").to_numpy(dtype=np.float64, copy=True)
        bad = np.isnan(values) & ~missing.to_numpy()
        for index in np.flatnonzero(bad):  # what pandas does not parse, float() may ("nan", "1_000")
            try:
                values[index] = float(text.iat[index])
                bad[index] = False
            except ValueError:
                pass
        return values, bad
    valid = ~np.asarray(column.is_null().to_numpy(zero_copy_only=False), dtype=bool)
    return np.full(len(column), np.nan), valid


class Rejects:
    """Rejected rows of the whole table, in line order per kind, handed to :class:`Problems`
    as the row-by-row reader would (the first of a kind with its message, then the lines)."""

    def __init__(self) -> None:
        self.kinds: dict[str, tuple[int, str, list[np.ndarray]]] = {}  # kind -> (first line, message, lines)

    def add(self, kind: str, lines: np.ndarray, message) -> None:
        if not len(lines):
            return
        if kind not in self.kinds:
            self.kinds[kind] = (int(lines[0]), message(0), [])
        self.kinds[kind][2].append(lines)

    def report(self, problems: Problems, rel: str) -> None:
        """Every kind in the order of its first line (the row-by-row reader's order); with
        ``on_bad_input = "fail"`` the first bad row fails the run, as there."""
        for kind, (first, message, chunks) in sorted(self.kinds.items(), key=lambda item: item[1][0]):
            problems.add(rel, first, kind, message)  # raises RunFailure when the run fails on bad input
            problems.extend_lines(rel, kind, np.concatenate(chunks)[1:].tolist())


def read_parquet_telemetry(handle, rel, problems, columns, scales, max_speed_mps):
    """Samples of a Parquet telemetry table (``generic.OUT_COLUMNS``), the checks of
    ``generic._SampleCheck`` and ``read_telemetry`` applied to whole batches."""
    names = {name: handle.schema_arrow.names[header_of(handle).index(col)] for name, col in columns.items()}
    rejects = Rejects()
    kept: list[dict[str, np.ndarray]] = []
    start = 1
    for batch in handle.iter_batches(batch_size=BATCH_ROWS, columns=sorted(set(names.values()))):
        lines = np.arange(start, start + batch.num_rows, dtype=np.int64)
        start += batch.num_rows
        ok = np.ones(batch.num_rows, dtype=bool)
        values, reasons = {}, []
        for name, col in names.items():
            raw = batch.column(batch.schema.get_field_index(col))
            values[name], bad = _floats(raw)
            reasons.append(("number", bad, name, raw))
        for kind, bad, name, raw in reasons:  # the first non-number of a row names the row's fault
            hit = bad & ok
            rejects.add(kind, lines[hit], lambda i, n=name, r=raw, h=hit: _not_number(columns[n], r, h))
            ok &= ~hit
        for name in names:
            hit = ~np.isfinite(values[name]) & ok
            rejects.add(f"nan-{name}", lines[hit], lambda i, n=name: f"{columns[n]} is missing or not finite")
            ok &= ~hit
        speed = values["speed"] * scales["speed"]
        hit = (speed < 0) & ok
        rejects.add(
            "negative",
            lines[hit],
            lambda i, h=hit, v=values: f"negative speed {v['speed'][h][0]:g} ({columns['speed']})",
        )
        ok &= ~hit
        hit = (speed > max_speed_mps) & ok
        rejects.add(
            "too-fast",
            lines[hit],
            lambda i, h=hit, v=values: (
                f"speed {v['speed'][h][0]:g} ({columns['speed']}) is above "
                f"max_speed_mps = {max_speed_mps:g} m/s, not a plausible speed"
            ),
        )
        ok &= ~hit
        values["speed"] = speed
        for pedal in ("throttle", "brake"):
            if pedal not in values:
                continue
            scaled = values[pedal] * scales[pedal]
            hit = ~((scaled >= 0) & (scaled <= 100)) & ok
            rejects.add(
                f"range-{pedal}",
                lines[hit],
                lambda i, p=pedal, h=hit, v=values: (
                    f"{columns[p]} {v[p][h][0]:g} outside {'0–100' if scales[p] == 1.0 else '0–1'}"
                ),
            )
            ok &= ~hit
            values[pedal] = scaled
        kept.append({"line": lines[ok], **{name: v[ok] for name, v in values.items()}})
    valid = {}
    for key in ["line", *names]:  # one column at a time, each batch's piece freed once joined
        valid[key] = np.concatenate([k.pop(key) for k in kept]) if kept else np.empty(0)
    del kept
    return _in_order(valid, problems, rel, rejects)


def _not_number(column: str, raw, hit: np.ndarray) -> str:
    return f"{column} is not a number: {raw[int(np.flatnonzero(hit)[0])].as_py()!r}"


def _in_order(valid: dict[str, np.ndarray], problems: Problems, rel: str, rejects: Rejects) -> pd.DataFrame:
    """The rows whose time is after the previous kept row's (and, with an odometer, whose
    reading is not below it); the others are problems, as in ``generic.read_telemetry``."""
    t = valid["t_s"]
    n = len(t)
    keep = np.zeros(n, dtype=bool)
    if "odometer_m" not in valid:
        # a row is kept iff its time exceeds every earlier valid row's: the earlier kept rows
        # hold the running maximum (a row not kept never raised it)
        before = np.maximum.accumulate(np.concatenate(([-math.inf], t[:-1]))) if n else t
        keep = t > before
        late = np.flatnonzero(~keep)
        if len(late):
            kept_index = np.flatnonzero(keep)
            previous = kept_index[np.searchsorted(kept_index, late) - 1]
            i, j = late[0], previous[0]
            rejects.add(
                "monotonic",
                valid["line"][late],
                lambda _: f"t_s {t[i]:.6f} is not after the previous sample's {t[j]:.6f} (line {valid['line'][j]})",
            )
    else:
        odometer = valid["odometer_m"]
        last_t, last_odo, last = -math.inf, -math.inf, -1
        late, low = [], []
        for index, (time, odo) in enumerate(zip(t.tolist(), odometer.tolist(), strict=True)):
            if time <= last_t:
                late.append((index, last))
            elif odo < last_odo:
                low.append((index, last_odo))
            else:
                keep[index], last_t, last_odo, last = True, time, odo, index
        if late:
            i, j = late[0]
            rejects.add(
                "monotonic",
                valid["line"][[k for k, _ in late]],
                lambda _: f"t_s {t[i]:.6f} is not after the previous sample's {t[j]:.6f} (line {valid['line'][j]})",
            )
        if low:
            i, previous = low[0]
            rejects.add(
                "odometer",
                valid["line"][[k for k, _ in low]],
                lambda _: f"odometer_m {odometer[i]:g} is below the previous sample's {previous:g}",
            )
    rejects.report(problems, rel)
    every = bool(keep.all())  # the usual case: no copy
    count = int(keep.sum())

    def column(key: str) -> np.ndarray:
        if key not in valid:
            return np.full(count, np.nan)
        return valid.pop(key) if every else valid.pop(key)[keep]

    names = {"line": "line", "t_s": "clock_s", "speed": "speed_mps", "throttle": "throttle_pct"}
    names.update({"brake": "brake_pct", "x_m": "x_m", "y_m": "y_m", "odometer_m": "odometer_m"})
    frame = pd.DataFrame({out: column(key) for key, out in names.items()})
    frame["line"] = frame["line"].astype(np.int64)
    return frame
