"""Scoring runs in batches on the executor's workers, and the tables that grow with the fleet.

A task scores a batch of runs (:func:`_score_batch`) and sends back compact records and small
tables; each run's per-step part is written where it is scored. The gpt answers, tens of rows
per run, are kept on disk as they come (:class:`SpilledTable`)."""

from __future__ import annotations

import contextlib
import math
import shutil
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pandas as pd

from mad_data.core.catalog import Results
from mad_data.core.conditions import condition_order
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.core.writers import CSV_FLOAT_FORMAT, csv_safe_frame, write_csv_parts, write_table
from mad_data.evaluate.gptstats import ANSWER_COLUMNS
from mad_data.evaluate.models import records
from mad_data.evaluate.rowtext import csv_rows, sorted_order
from mad_data.evaluate.runstore import record_texts
from mad_data.evaluate.score import COLLISION_COLUMNS, MINUTE_COLUMNS, STEP_COLUMNS, RunResult, score_run

#: the per-step table, a hive-partitioned Parquet dataset: steps/condition=MC/run=run-01/part-0.parquet
STEPS_DIR = Results.STEPS_DIR
#: columns of a steps part file (``condition`` is in the path, as hive partitioning has it)
STEP_PART_COLUMNS = [c for c in STEP_COLUMNS if c != "condition"]
_STEP_FLOATS = ("wall_s", "t_s", "speed_mps", "throttle_pct", "brake_pct", "distance_m")
#: at most this many runs per executor task
BATCH_RUNS = 16


#: values _clean returns as they are, by exact type (a subclass, numpy's float64 among them, takes
#: the general path): most of a record's ~120 values, each checked once instead of four times
_PLAIN = frozenset((str, int, bool, type(None)))


def _clean(value):
    """NaN and infinities become None (JSON has neither); numpy scalars become Python numbers."""
    kind = type(value)
    if kind in _PLAIN:
        return value
    if kind is float:
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _concat(frames: list[pd.DataFrame], columns: list[str]) -> pd.DataFrame:
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame(columns=columns)
    return pd.concat(frames, ignore_index=True)[columns]


def _sorted(frame: pd.DataFrame, *keys: str) -> pd.DataFrame:
    if frame.empty:
        return frame
    order = frame["condition"].map({c: condition_order(c) for c in frame["condition"].unique()})
    # a fleet's tables come in output order (the runs are scored in it): no sorted copy of them
    plain = isinstance(frame.index, pd.RangeIndex) and frame.index.start == 0 and frame.index.step == 1
    if plain and pd.MultiIndex.from_arrays([order, *(frame[k] for k in keys)]).is_monotonic_increasing:
        return frame
    return (
        frame.assign(_order=order)
        .sort_values(["_order", *keys], kind="mergesort")
        .drop(columns="_order")
        .reset_index(drop=True)
    )


def step_partition(condition: str, run_id: str) -> str:
    """The part file of one run in the per-step dataset, relative to the output folder: the run
    id without its ``<condition>/`` prefix, URI-encoded as pyarrow's hive partitioning reads it."""
    run = run_id[len(condition) + 1 :] if run_id.startswith(condition + "/") else run_id
    return Results.rel_step_part(quote(condition, safe=""), quote(run, safe=""))


class SpilledTable:
    """A table kept on disk as it grows: each added part (the rows of a chunk of runs, already in
    output order) is an Arrow IPC file of a private temporary folder, read back on demand, whole
    or for one condition (the parts list the conditions they hold). Memory stays that of a part;
    ``close`` (or the owner's finalizer) removes the folder."""

    def __init__(self, columns: list[str], prefix: str = "mad-data-table-"):
        self.columns = columns
        self.folder = Path(tempfile.mkdtemp(prefix=prefix))
        self.parts: list[tuple[Path, frozenset[str]]] = []

    def add(self, frame: pd.DataFrame) -> None:
        if frame.empty:
            return
        from pyarrow import feather

        path = self.folder / f"part-{len(self.parts):06d}.arrow"
        feather.write_feather(frame.reset_index(drop=True), path, compression="uncompressed")
        self.parts.append((path, frozenset(frame["condition"].unique())))

    def frames(self, condition: str | None = None, columns: list[str] | None = None):
        """The parts in order, whole or the rows of one ``condition``; ``columns``: only those
        read from disk (a condition's gpt summary reads six of eleven)."""
        from pyarrow import feather

        read = None if columns is None else list(dict.fromkeys(["condition", *columns]))
        for path, conditions in self.parts:
            if condition is None or condition in conditions:
                frame = feather.read_feather(path, columns=read)
                if condition is not None:
                    frame = frame[frame["condition"] == condition]
                yield frame if columns is None else frame[columns]

    def frame(self, condition: str | None = None, columns: list[str] | None = None) -> pd.DataFrame:
        return _concat(list(self.frames(condition, columns)), columns or self.columns).reset_index(drop=True)

    def add_text(self, text: str) -> None:
        """Rows of the table's CSV output (without header), appended to the folder's CSV body."""
        if text:
            with (self.folder / "body.csv").open("a", encoding="utf-8", newline="") as handle:
                handle.write(text)

    def write_csv(self, path: Path) -> None:
        """The table's CSV output: the header, then the rows given to :meth:`add_text`, copied."""
        body = self.folder / "body.csv"
        if not body.is_file():
            write_csv_parts([], path, self.columns)  # the header alone, as of an empty table
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", encoding="utf-8", newline="") as out, body.open(encoding="utf-8", newline="") as rows:
            out.write(",".join(self.columns) + "\n")
            shutil.copyfileobj(rows, out, 1 << 20)

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _spill_steps(result: RunResult, folder: Path) -> str | None:
    """Write one run's per-step part file (the part :func:`write_steps` writes for it) and drop
    the table from the result."""
    steps, result.steps = result.steps, None
    return _write_steps(steps, folder)


def _write_steps(steps: dict | None, folder: Path) -> str | None:
    """Write one run's per-step columns (:func:`mad_data.evaluate.score._steps_columns`) as its
    part file; its path relative to ``folder`` (None: no samples)."""
    if steps is None:
        return None
    rel = step_partition(str(steps["condition"]), str(steps["run_id"]))
    write_table(_step_table(steps), folder / rel)
    return rel


def _step_table(steps: dict):
    """A run's per-step part as an Arrow table, column by column (the table ``write_parquet``
    would make of it, without pandas' per-frame conversion cost, which dominates at a thousand
    rows): floats as float64 with NaN as null, ``run_id`` as large_string."""
    import pyarrow as pa

    n = len(steps["line"])
    columns = {}
    for name in STEP_PART_COLUMNS:
        values = steps[name]
        if name in _STEP_FLOATS:
            columns[name] = pa.array(np.asarray(values, dtype=np.float64), from_pandas=True)
        elif name == "run_id":
            columns[name] = pa.repeat(pa.scalar(values, pa.large_string()), n)
        else:
            columns[name] = pa.array(np.asarray(values))
    return pa.table(columns)


def _merged(parts: list[dict], columns: list[str]) -> dict[str, list]:
    merged: dict[str, list] = {c: [] for c in columns}
    for part in parts:
        for c in columns:
            merged[c].extend(part[c])
    return merged


def collision_frame(parts: list[dict]) -> pd.DataFrame:
    """The collision rows of a batch of runs (each run's columns from the scorer), one frame,
    typed as the table is everywhere: counts Int64 (a count may be unknown), floats with NaN."""
    parts = [p for p in parts if p]
    if not parts:
        return pd.DataFrame(columns=COLLISION_COLUMNS)
    c = _merged(parts, COLLISION_COLUMNS)
    typed = {
        "line": np.array(c["line"], dtype=np.int64),
        "segment": pd.array(c["segment"], dtype="Int64"),
        "ticks": pd.array(c["ticks"], dtype="Int64"),
        "waypoints": pd.array(c["waypoints"], dtype="Int64"),
        "t_s": np.array(c["t_s"], dtype=np.float64),
        "distance_m": np.array(c["distance_m"], dtype=np.float64),
        "counted": np.array(c["counted"], dtype=bool),
        "ticks_from_waypoints": np.array(c["ticks_from_waypoints"], dtype=bool),
    }
    return pd.DataFrame({name: typed.get(name, c[name]) for name in COLLISION_COLUMNS})


def answer_frame(parts: list[dict]) -> pd.DataFrame:
    """The gpt answer rows of a batch of runs, one frame (``guideline_chars`` Int64)."""
    parts = [p for p in parts if p]
    if not parts:
        return pd.DataFrame(columns=ANSWER_COLUMNS)
    c = _merged(parts, ANSWER_COLUMNS)
    typed = {
        "line": np.array(c["line"], dtype=np.int64),
        "guideline_chars": pd.array(c["guideline_chars"], dtype="Int64"),
        "latency_s": np.array(c["latency_s"], dtype=np.float64),
    }
    return pd.DataFrame({name: typed.get(name, c[name]) for name in ANSWER_COLUMNS})


def minute_frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=MINUTE_COLUMNS) if rows else pd.DataFrame(columns=MINUTE_COLUMNS)


@dataclass
class _Batch:
    """What a batch of runs scored on a worker sends back: compact records and small tables
    (the per-step tables are written on the worker, or carried back when there is no shared
    folder to write them into)."""

    metrics: list[dict] = field(default_factory=list)
    #: each run's validated record as the run store keeps it (runstore.record_texts)
    texts: list[tuple[str, str]] = field(default_factory=list)
    step_files: list[str] = field(default_factory=list)
    steps: list[dict] = field(default_factory=list)
    minutes: pd.DataFrame | None = None
    collisions: pd.DataFrame | None = None
    answers: pd.DataFrame | None = None
    #: the answer rows as gpt_answers.csv writes them (no header), formatted here on the worker
    answers_csv: str = ""
    inputs: dict[str, str] = field(default_factory=dict)


def _score_batch(runs_dir: str, specs: list, options: EvaluateSection, step_dir: str | None) -> _Batch:
    """Score ``specs`` in order (one executor task: at fleet scale a task per run costs more in
    scheduling and pickling than the run's scoring); each run's per-step part goes into
    ``step_dir`` where it is scored (the output's staging folder, which workers see at the same
    path), or back to the caller when ``step_dir`` is None."""
    batch = _Batch()
    tables: dict[str, list] = {"minutes": [], "collisions": [], "answers": []}
    run_model = records().run  # the metrics registered here, where the runs are scored
    for spec in specs:
        result = score_run(runs_dir, spec, options)
        if step_dir is None:
            if result.steps is not None:
                batch.steps.append(result.steps)
            result.steps = None
        else:
            rel = _spill_steps(result, Path(step_dir))
            if rel:
                batch.step_files.append(rel)
        metrics = _clean(result.metrics)
        batch.metrics.append(metrics)
        # validated and made text here, on the workers: the calling process only appends them
        batch.texts.append(record_texts(run_model.model_validate(metrics).model_dump(mode="json")))
        batch.inputs.update(result.inputs)
        tables["minutes"].extend(result.minutes)
        tables["collisions"].append(result.collisions)
        tables["answers"].append(result.answers)
    batch.minutes = minute_frame(tables["minutes"])
    batch.collisions = collision_frame(tables["collisions"])
    batch.answers, batch.answers_csv = _answers(tables["answers"])
    return batch


def _answers(parts: list[dict]) -> tuple[pd.DataFrame, str]:
    """A batch's answer rows sorted as gpt_answers.csv has them (runs come in that order: a check
    only), as a frame and as the CSV rows, formatted from the columns (rowtext.csv_rows: pandas'
    CSV writer cost ~1 ms a run); pandas writes them when a cell is of a type not handled there."""
    parts = [p for p in parts if p]
    if not parts:
        return answer_frame([]), ""
    merged = _merged(parts, ANSWER_COLUMNS)
    order = sorted_order(merged, "run_id", "file", "line")
    if order is not None:
        merged = {name: [values[i] for i in order] for name, values in merged.items()}
    frame = answer_frame([merged])
    text = csv_rows(merged, ANSWER_COLUMNS)
    return frame, csv_body(frame) if text is None else text


def csv_body(frame: pd.DataFrame) -> str:
    """A part of a CSV output without its header: the rows ``write_csv_parts`` writes for it."""
    if frame.empty:
        return ""
    return csv_safe_frame(frame).to_csv(index=False, header=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")


def _batch_size(runs: int, workers: int) -> int:
    """Runs per task: up to :data:`BATCH_RUNS`, and at least four tasks per worker and chunk so
    that the workers stay balanced."""
    return max(1, min(BATCH_RUNS, math.ceil(runs / (4 * max(1, workers)))))


def release_freed_memory() -> None:
    """Hand the heap that a chunk's tables freed back to the operating system (glibc keeps it
    otherwise, and a fleet's evaluation would grow by the fragments of every chunk); a no-op
    where the C library has no ``malloc_trim``."""
    global _TRIM
    if _TRIM is None:
        import ctypes
        import ctypes.util

        try:
            _TRIM = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _TRIM = False
    pa = sys.modules.get("pyarrow")
    if pa is not None:  # Arrow's own pool (mimalloc or jemalloc) keeps what it freed otherwise
        for pool in {id(p): p for p in (*_RETAINING, pa.default_memory_pool())}.values():
            pool.release_unused()
    if _TRIM:
        _TRIM(0)


_TRIM = None
#: Arrow's pools set aside by :func:`system_arrow_pool` (the C++ code that takes no pool, e.g.
#: pandas' Arrow-backed strings' operations, still allocates from it)
_RETAINING: list = []


@contextlib.contextmanager
def system_arrow_pool() -> Iterator[None]:
    """Arrow's buffers from the C library's heap while the block runs (then the pool before it
    again). Arrow's default pool (mimalloc or jemalloc) keeps what it frees: reading the spilled
    parts back, a condition at a time, grew the calling process by ~8 KB a run of the fleet
    (3,000 runs: 274 MB peak, 221 MB on the system pool), which ``release_freed_memory`` cannot
    reach; the C heap's is handed back by it."""
    import pyarrow as pa

    before = pa.default_memory_pool()
    pa.set_memory_pool(pa.system_memory_pool())
    _RETAINING.append(before)
    try:
        yield
    finally:
        _RETAINING.pop()
        pa.set_memory_pool(before)
