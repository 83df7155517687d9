"""The tidy time base: a regular grid, last value held, nothing held across long gaps."""

from __future__ import annotations

import numpy as np


def make_grid(duration_s: float, rate_hz: float) -> np.ndarray:
    """Grid times ``k / rate_hz`` (seconds from the first frame) covering ``[0, duration_s]``."""
    count = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return np.arange(count, dtype=np.float64) / rate_hz


def hold(times: np.ndarray, values: np.ndarray, grid: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, int]:
    """Sample ``values`` (at sorted ``times``) on ``grid``: each grid point takes the last value
    at or before it, unless the gap between that frame and the next one is longer than
    ``max_gap_s`` (after the last frame: unless the grid point is more than ``max_gap_s`` past it).
    Returns the resampled values (NaN where there is none) and the number of long gaps."""
    out = np.full(grid.shape, np.nan)
    if times.size == 0:
        return out, 0
    index = np.searchsorted(times, grid, side="right") - 1
    has = index >= 0
    safe = np.where(has, index, 0)
    following = np.append(times[1:], np.inf)
    gap = following - times
    ok = has & ((gap[safe] <= max_gap_s) | ((following[safe] == np.inf) & (grid - times[safe] <= max_gap_s)))
    out[ok] = values[safe[ok]]
    long_gaps = int(np.count_nonzero(gap[:-1] > max_gap_s))
    return out, long_gaps
