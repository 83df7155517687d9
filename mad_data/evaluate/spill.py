"""The fleet-sized tables of an evaluation kept on disk as the runs are scored, not in the
calling process: the per-minute and collision rows (:class:`FleetTable`) and the list of
per-step part files (:class:`StepIndex`). Each is read back whole, a condition at a time or
column by column, and written to its CSV part by part with the bytes of the whole table."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pandas as pd

from mad_data.core.conditions import condition_order
from mad_data.core.writers import write_csv_parts
from mad_data.evaluate.batches import SpilledTable, _concat, _sorted

#: rows of a fleet-sized table per CSV part written (a part as read back is a chunk of runs)
SLICE_ROWS = 65536


def slices(frame: pd.DataFrame, rows: int = SLICE_ROWS):
    """``frame`` in slices of ``rows`` rows (typed as the whole: the same CSV bytes)."""
    for start in range(0, len(frame), rows):
        yield frame.iloc[start : start + rows]


class FleetTable:
    """A table with a row per run and minute (or collision), spilled chunk by chunk to Arrow IPC
    parts (:class:`SpilledTable`). ``keys``: the output order after the condition's study order;
    the rows come in it (the runs are scored in output order) and the CSV is then written part by
    part; a chunk that breaks it makes the CSV a sorted copy of the whole, as it was before.
    ``floats``: columns made float64 in every part (a chunk whose values are all missing would
    otherwise be a column of objects, and the CSV would write the other chunks' floats unformatted)."""

    def __init__(self, columns: list[str], keys: tuple[str, ...], floats: tuple[str, ...] = (), prefix: str = ""):
        self.columns, self.keys, self.floats = columns, keys, floats
        self.parts = SpilledTable(columns, prefix=prefix or "mad-data-table-")
        self.in_order = True
        self._last: tuple | None = None  # the key of the last row added
        self.rows = 0

    def add(self, frame: pd.DataFrame) -> None:
        if frame.empty:
            return
        frame = frame.astype({c: "float64" for c in self.floats if frame[c].dtype != "float64"})
        if self.in_order:
            order = frame["condition"].map({c: condition_order(c) for c in frame["condition"].unique()})
            index = pd.MultiIndex.from_arrays([order, *(frame[k] for k in self.keys)])
            first = tuple(index[0])
            self.in_order = index.is_monotonic_increasing and (self._last is None or self._last <= first)
            self._last = tuple(index[-1])
        self.parts.add(frame)
        self.rows += len(frame)

    @property
    def empty(self) -> bool:
        return self.rows == 0

    def of(self, condition: str, columns: list[str] | None = None) -> pd.DataFrame:
        """The rows of ``condition`` (only ``columns`` of them read), in output order."""
        return self.parts.frame(condition, columns)

    def frame(self, columns: list[str] | None = None, where=None) -> pd.DataFrame:
        """The whole table (only ``columns`` read; ``where(part)``: a mask keeping the rows of each
        part that are needed, so only those are held)."""
        frames = []
        for part in self.parts.frames(None, columns):
            frames.append(part[where(part)] if where is not None else part)
        return _concat(frames, columns or self.columns).reset_index(drop=True)

    def write_csv(self, path: Path) -> None:
        if self.in_order:
            write_csv_parts(self.parts.frames(), path, self.columns)
        else:
            write_csv_parts(slices(_sorted(self.frame(), *self.keys)), path, self.columns)

    def close(self) -> None:
        self.parts.close()


class StepIndex:
    """The per-step part files of the scored runs (paths relative to the step folder), in output
    order: a line each in a file of a private temporary folder, not a string a run held here."""

    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix="mad-data-step-index-"))
        self._path = self.folder / "index.txt"
        self._handle = self._path.open("a", encoding="utf-8", newline="\n")
        self._count = 0

    def extend(self, rels) -> None:
        for rel in rels:
            if rel:
                self._handle.write(rel + "\n")
                self._count += 1

    def append(self, rel: str | None) -> None:
        self.extend((rel,))

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[str]:
        self._handle.flush()
        with self._path.open(encoding="utf-8", newline="\n") as lines:
            for line in lines:
                yield line.rstrip("\n")

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.close()
        shutil.rmtree(self.folder, ignore_errors=True)
