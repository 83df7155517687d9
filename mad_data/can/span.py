"""The checks on a log's timestamps while it is ingested: the span of its frames (earliest,
latest, where each was) and the jumps between frames one after the other in the file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk
from mad_data.core.errors import InputError


def _where(chunk, where: int) -> dict:
    return {"line": where} if chunk.where_kind == "line" else {"field": f"frame {where}"}


def _describe(at: tuple[str, int]) -> str:
    kind, where = at
    return f"line {where}" if kind == "line" else f"frame {where}"


def _check_jumps(log_path: Path, chunk, previous, max_jump_s: float):
    """An :class:`InputError` when two frames one after the other in the file are more than
    ``resample.max_jump_s`` apart in time (one corrupt timestamp stretches the grid by its
    whole jump); returns the chunk's last frame for the next call."""
    t = chunk.t
    steps = np.abs(np.diff(t))
    far = np.flatnonzero(steps > max_jump_s)
    before: tuple | None = None
    after: tuple | None = None
    if previous is not None and abs(float(t[0]) - previous[0]) > max_jump_s:
        before, after = previous, (float(t[0]), chunk.where_kind, int(chunk.where[0]))
    elif far.size:
        row = int(far[0])
        before = (float(t[row]), chunk.where_kind, int(chunk.where[row]))
        after = (float(t[row + 1]), chunk.where_kind, int(chunk.where[row + 1]))
    if before is not None and after is not None and np.isfinite(before[0]) and np.isfinite(after[0]):
        jump = after[0] - before[0]
        where = {"line": after[2]} if after[1] == "line" else {"field": f"frame {after[2]}"}
        raise InputError(
            log_path,
            f"timestamp jumps {jump:+.6g} s from the frame before ({_describe(before[1:])}), "
            f"more than resample.max_jump_s = {max_jump_s:g}; a corrupt timestamp? (raise the limit "
            "for a log that really pauses this long)",
            **where,
        )
    return float(t[-1]), chunk.where_kind, int(chunk.where[-1])


@dataclass
class _Span:
    """The earliest and latest frame time so far, and where in the log each was."""

    first: float | None = None
    last: float | None = None
    first_at: tuple[str, int] = ("line", 0)
    last_at: tuple[str, int] = ("line", 0)

    def add(self, log_path: Path, chunk: FrameChunk, max_duration_s: float) -> None:
        """Take in a chunk's times: a time that is not a number, or a span past
        ``resample.max_duration_s``, is an :class:`InputError` naming where."""
        finite = np.isfinite(chunk.t)
        if not finite.all():
            where = int(chunk.where[int(np.argmin(finite))])
            raise InputError(log_path, "timestamp is not a number", **_where(chunk, where))
        low_row, high_row = int(np.argmin(chunk.t)), int(np.argmax(chunk.t))
        low, high = float(chunk.t[low_row]), float(chunk.t[high_row])
        if self.first is None or low < self.first:
            self.first, self.first_at = low, (chunk.where_kind, int(chunk.where[low_row]))
        if self.last is None or high > self.last:
            self.last, self.last_at = high, (chunk.where_kind, int(chunk.where[high_row]))
        if self.last - self.first > max_duration_s:
            raise InputError(
                log_path,
                f"frames span {self.last - self.first:.0f} s (earliest at "
                f"{_describe(self.first_at)}, latest at {_describe(self.last_at)}), more than "
                f"resample.max_duration_s = {max_duration_s:g}; a corrupt timestamp?",
            )
