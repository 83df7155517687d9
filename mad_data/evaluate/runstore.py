"""The run records of an evaluation, on disk as they are scored, and the outputs streamed from them.

A fleet's run records (per-minute series, notes, gpt summaries: ~13 KB a run) must not pile up in
the calling process. :class:`RunStore` appends each run's validated JSON record to a JSON-lines
file of a private temporary folder as its batch comes back; the condition pooling and the stats
work on compact records (:func:`compact`: the scalars, a few hundred bytes a run).
``metrics.json`` and ``runs.csv`` are then written run by run from the store
(:func:`write_metrics_json`, :func:`write_runs_csv`): the same bytes as ``write_json`` of the
whole dump and ``write_csv`` of the whole run table, without holding either.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import sys
import tempfile
from array import array
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mad_data.core.writers import CSV_FLOAT_FORMAT, csv_safe_frame, write_csv_parts
from mad_data.evaluate.rowtext import indented_json, typed_rows

#: fields of a run record that no pooling or statistic reads (the large ones): they stay on disk
_ON_DISK_ONLY = ("per_minute", "notes", "gpt")


class CompactRun(Mapping):
    """A run's scalars, read-only, as a dict reads them: the values in a tuple, the field names
    in an index shared by every run with the same fields (a dict per run would cost its keys
    again for each of a fleet's runs)."""

    __slots__ = ("_index", "_values")

    def __init__(self, index: dict[str, int], values: tuple | _RunValues):
        self._index, self._values = index, values

    def __getitem__(self, key: str):
        index = self._index[key]  # KeyError for a field the run has not
        values = self._values
        return values.get(key) if isinstance(values, _RunValues) else values[index]

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def __repr__(self) -> str:
        return f"CompactRun({dict(self)!r})"


_INDEXES: dict[tuple[str, ...], dict[str, int]] = {}


def compact(record: dict) -> CompactRun:
    """What the condition pooling, the comparisons and the command's summary read of a run:
    every field but the large ones (:data:`_ON_DISK_ONLY`)."""
    keys = tuple(k for k in record if k not in _ON_DISK_ONLY)
    index = _INDEXES.get(keys)
    if index is None:
        index = _INDEXES.setdefault(keys, {k: i for i, k in enumerate(keys)})
    return CompactRun(index, tuple(record[k] for k in keys))


_NO_INT = -(2**63)  # an int column's None (the one int64 a run's count never is)
_NAN = math.nan


class _Column:
    """One field of every run: floats in an ``array('d')`` (None as NaN: the records are
    cleaned, they hold no NaN), whole numbers in an ``array('q')`` (None as ``_NO_INT``), anything
    else (strings, lists, bools, a column mixing ints and floats) in a list, so that each run
    reads back the value it gave, of the same type."""

    __slots__ = ("kind", "data")

    def __init__(self) -> None:
        self.kind = "none"  # until the first value: ``data`` counts the Nones
        self.data: Any = 0

    def __len__(self) -> int:
        return self.data if self.kind == "none" else len(self.data)

    def append(self, value) -> None:
        kind = self.kind
        if value is None:
            if kind == "none":
                self.data += 1
            else:
                self.data.append(_NAN if kind == "float" else _NO_INT if kind == "int" else None)
            return
        if type(value) is float:
            wanted = "float"
        elif type(value) is int and _NO_INT < value < 2**63:
            wanted = "int"
        else:
            wanted = "obj"
            if type(value) is str:
                value = sys.intern(value)  # conditions, statuses: one string for the fleet
        if kind == "none":
            count = self.data
            if wanted == "float":
                self.data = array("d", [_NAN]) * count
            elif wanted == "int":
                self.data = array("q", [_NO_INT]) * count
            else:
                self.data = [None] * count
            self.kind = kind = wanted
        elif kind != wanted and kind != "obj":
            self.data = [self.get(i) for i in range(len(self.data))]
            self.kind = kind = "obj"
        self.data.append(value)

    def get(self, i: int):
        kind = self.kind
        if kind == "none":
            return None
        value = self.data[i]
        if kind == "float":
            return None if value != value else value
        if kind == "int":
            return None if value == _NO_INT else value
        return value


class CompactRuns(Sequence):
    """The compact records of a fleet's runs (:func:`compact`'s fields) stored by column: a run
    costs its values in typed arrays, not a dict or tuple of Python objects. Indexing and
    iterating give :class:`CompactRun` views, read-only mappings as a dict reads them."""

    def __init__(self, records: Iterable[dict] = ()) -> None:
        self._columns: dict[str, _Column] = {}
        self._fields: list[dict[str, int]] = []  # the field sets seen, each run's in _field_of
        self._field_of = array("H")
        for record in records:
            self.append(record)

    def append(self, record: Mapping) -> None:
        keys = tuple(k for k in record if k not in _ON_DISK_ONLY)
        index = _INDEXES.get(keys)
        if index is None:
            index = _INDEXES.setdefault(keys, {k: i for i, k in enumerate(keys)})
        at = next((k for k, known in enumerate(self._fields) if known is index), None)
        if at is None:
            at = len(self._fields)
            self._fields.append(index)
        n = len(self._field_of)
        for key in keys:
            column = self._columns.get(key)
            if column is None:
                column = self._columns[key] = _Column()
                for _ in range(n):
                    column.append(None)
            column.append(record[key])
        self._field_of.append(at)
        for column in self._columns.values():  # fields this run lacks: a gap in the column
            if len(column) == n:
                column.append(None)

    def __len__(self) -> int:
        return len(self._field_of)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        return CompactRun(self._fields[self._field_of[i]], _RunValues(self._columns, i))

    def __iter__(self) -> Iterator[CompactRun]:
        for i in range(len(self)):
            yield self[i]


class _RunValues:
    """A run's values read from the columns, by field position in its index."""

    __slots__ = ("_columns", "_i")

    def __init__(self, columns: dict[str, _Column], i: int):
        self._columns, self._i = columns, i

    def get(self, key: str):
        return self._columns[key].get(self._i)


class RunStore:
    """Run records (JSON-ready dicts, in output order) in a JSON-lines file; iterating reads them
    back one at a time (each iteration reads the file again). ``close`` removes the folder."""

    def __init__(self, prefix: str = "mad-data-runs-"):
        self.folder = Path(tempfile.mkdtemp(prefix=prefix))
        self.path = self.folder / "runs.jsonl"
        self._handle = self.path.open("w", encoding="utf-8", newline="\n")
        # each record as metrics.json indents it (record_texts), length-prefixed: made where the
        # run was scored, so the calling process only copies it
        self.bodies_path = self.folder / "bodies.txt"
        self._bodies = self.bodies_path.open("w", encoding="utf-8", newline="\n")
        self.count = 0

    def add(self, record: dict) -> None:
        self.add_texts(*record_texts(record))

    def add_texts(self, line: str, body: str) -> None:
        """A record given as :func:`record_texts` made it."""
        self._handle.write(line)
        self._handle.write("\n")
        self._bodies.write(f"{len(body)}\n")
        self._bodies.write(body)
        self.count += 1

    def bodies(self) -> Iterator[str]:
        """Each record's text in ``metrics.json`` (``write_metrics_json`` takes them as runs)."""
        if not self._bodies.closed:
            self._bodies.flush()
        with self.bodies_path.open(encoding="utf-8", newline="\n") as handle:
            while size := handle.readline():
                yield handle.read(int(size))

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[dict]:
        if not self._handle.closed:
            self._handle.flush()
        with self.path.open(encoding="utf-8") as handle:
            for line in handle:
                yield json.loads(line)

    def close(self) -> None:
        for handle in (self._handle, self._bodies):
            if not handle.closed:
                handle.close()
        shutil.rmtree(self.folder, ignore_errors=True)


class InputDigests:
    """The sha256 of every input file (path relative to RUNS → digest), on disk as batches come
    back: each added part is written sorted to a file of a private temporary folder, and
    :meth:`items` merges the parts in path order (a path met twice, e.g. a file two runs share,
    once). ``close`` removes the folder."""

    def __init__(self, prefix: str = "mad-data-inputs-"):
        self.folder = Path(tempfile.mkdtemp(prefix=prefix))
        self.parts: list[Path] = []

    def add(self, digests: Mapping[str, str]) -> None:
        if not digests:
            return
        path = self.folder / f"part-{len(self.parts):06d}.jsonl"
        with path.open("w", encoding="utf-8", newline="\n") as handle:
            for item in sorted(digests.items()):
                handle.write(json.dumps(item, ensure_ascii=False))
                handle.write("\n")
        self.parts.append(path)

    def items(self) -> Iterator[tuple[str, str]]:
        import contextlib
        import heapq

        with contextlib.ExitStack() as stack:
            streams = [
                (tuple(json.loads(line)) for line in stack.enter_context(path.open(encoding="utf-8")))
                for path in self.parts
            ]
            last = None
            for path, digest in heapq.merge(*streams):
                if path != last:
                    yield path, digest
                last = path

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def record_texts(record: dict) -> tuple[str, str]:
    """A JSON-ready run record as the store keeps it: one JSON line (in field order, the order of
    runs.csv's columns; json round-trips Python floats exactly and keeps ints ints), and its text
    as an item of ``metrics.json``'s ``runs`` (indent 2, sorted keys, indented four spaces: JSON
    strings hold no newline). Both are made where the run is scored."""
    # the indented text without json's pure-Python indenting encoder (~0.4 ms a run): the same bytes
    return json.dumps(record, ensure_ascii=False), "    " + indented_json(record, "    ")


_RUNS_SLOT = '\n  "runs": []'


_PROVENANCE = '\n  "provenance": {'
_INPUTS_SLOT = '\n    "inputs": {}'


def _write_inputs(text: str, inputs: Iterable[tuple[str, str]] | None, handle) -> None:
    """``text`` (the head's JSON before its runs) with ``provenance.inputs`` streamed from
    ``inputs`` into its empty dict, as ``json.dumps(indent=2)`` lays out a dict at depth 2."""
    if inputs is None:
        handle.write(text)
        return
    at = text.index(_INPUTS_SLOT, text.index(_PROVENANCE))  # provenance's own key, indented by 4
    handle.write(text[:at])
    first = True
    for key, digest in inputs:
        handle.write('\n    "inputs": {\n      ' if first else ",\n      ")
        first = False
        handle.write(f"{json.dumps(key, ensure_ascii=False)}: {json.dumps(digest, ensure_ascii=False)}")
    handle.write(_INPUTS_SLOT if first else "\n    }")
    handle.write(text[at + len(_INPUTS_SLOT) :])


def write_metrics_json(
    head: dict, runs: Iterable[dict | str], path: Path, inputs: Iterable[tuple[str, str]] | None = None
) -> None:
    """``head`` (the evaluation's dump with ``"runs": []``) with ``runs`` in its place, written as
    :func:`mad_data.core.writers.write_json` writes the whole dict (indent 2, sorted keys), one
    run at a time; a run given as text is its :func:`record_texts` body. ``inputs``: the
    provenance's input digests in path order, written into the head's empty
    ``provenance.inputs`` (None: the head's as they are)."""
    text = json.dumps(head, indent=2, sort_keys=True, ensure_ascii=False)
    at = text.index(_RUNS_SLOT)  # a top-level key: the only line indented by two spaces that says so
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="\n") as handle:
        _write_inputs(text[:at], inputs, handle)
        first = True
        for run in runs:
            handle.write('\n  "runs": [\n' if first else ",\n")
            first = False
            handle.write(run if isinstance(run, str) else record_texts(run)[1])
        handle.write(_RUNS_SLOT if first else "\n  ]")
        handle.write(text[at + len(_RUNS_SLOT) :])
        handle.write("\n")


#: rows of runs.csv per written part (a part of 2,048 rows was ~20 MB of the calling process's peak)
_PART_ROWS = 512


def _kept_rows(runs: Iterable[dict], row_of: Callable[[dict], dict], handle) -> tuple[dict[str, list], int]:
    """Write each run's row (``row_of``) to ``handle`` as a JSON line; per column (in order of
    first appearance) ``[present, whole, numeric]`` over the rows, and the number of rows."""
    state: dict[str, list] = {}
    total = 0
    for run in runs:
        total += 1
        row = row_of(run)
        handle.write(json.dumps(row, ensure_ascii=False))
        handle.write("\n")
        for key, value in row.items():
            seen = state.get(key)
            if seen is None:
                seen = state[key] = [0, True, True]
            kind = type(value)
            if value is None or (isinstance(value, float) and value != value):
                continue  # missing: None or NaN
            seen[0] += 1
            if kind is int or (isinstance(value, int) and not isinstance(value, bool)):
                continue  # whole and numeric
            seen[1] = False
            if not (kind is float or isinstance(value, float)):
                seen[2] = False
    return state, total


def write_runs_csv(runs: Iterable[dict], row_of: Callable[[dict], dict], path: Path) -> None:
    """``runs.csv`` from the run records, in parts: the bytes ``write_csv(_typed(DataFrame(all
    rows)))`` gives. One pass over the records makes each row (``row_of``), keeps it as a JSON line
    in a temporary file (a row is a tenth of its record: the records are read and decoded once)
    and finds the columns (in order of first appearance, as a frame of dicts has them) and how
    the whole table types each (whole numbers: Int64; numbers: float64); the rows are then read
    back and written in parts typed the same way (JSON gives back the same values: floats, NaN
    included, round-trip exactly, ints stay ints)."""
    import numpy as np
    import pandas as pd

    folder = Path(tempfile.mkdtemp(prefix="mad-data-rows-"))
    try:
        rows_path = folder / "rows.jsonl"
        with rows_path.open("w", encoding="utf-8", newline="\n") as handle:
            state, total = _kept_rows(runs, row_of, handle)
        names = list(state)
        # how pandas types the whole table's column: numbers with a gap anywhere are float64 (the
        # whole numbers too: _typed sees floats then), whole numbers without one Int64
        as_int = {
            n for n, (present, whole, numeric) in state.items() if present and numeric and whole and present == total
        }
        as_float = {n for n, (present, _, numeric) in state.items() if present and numeric and n not in as_int}

        def typed(rows: list[dict]) -> pd.DataFrame:
            frame = pd.DataFrame(rows, columns=names)
            for name in as_int:
                frame[name] = pd.array([int(v) for v in frame[name]], dtype="Int64")
            for name in as_float:
                frame[name] = frame[name].astype(np.float64)
            return frame

        def parts() -> Iterator[list[dict]]:
            rows: list[dict] = []
            with rows_path.open(encoding="utf-8") as handle:
                for line in handle:
                    rows.append(json.loads(line))
                    if len(rows) == _PART_ROWS:
                        yield rows
                        rows = []
            if rows:
                yield rows

        if not total:
            write_csv_parts([], path, names)
            return
        # each part's text made from its cells (rowtext.typed_rows: the bytes pandas' writer gives
        # the typed frame, at a fraction of its cost), through pandas when a cell is of another type
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", encoding="utf-8", newline="") as out:
            header = io.StringIO()
            csv.writer(header, lineterminator="\n").writerow(names)
            out.write(header.getvalue())
            for rows in parts():
                text = typed_rows(rows, names, as_int, as_float)
                if text is None:
                    text = csv_safe_frame(typed(rows)).to_csv(
                        index=False, header=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n"
                    )
                out.write(text)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
