"""The tidy time base: a regular grid, last value held, nothing held across long gaps."""

from __future__ import annotations

import numpy as np

from mad_data.core.errors import InputError


def check_grid(path, duration_s: float, resample) -> int:
    """The number of grid samples a log of ``duration_s`` needs; an :class:`InputError` naming
    ``resample.max_samples`` when that is more than the limit (checked before any allocation)."""
    count = float(np.floor(duration_s * resample.rate_hz + 1e-9)) + 1
    if not np.isfinite(count) or count > resample.max_samples:
        raise InputError(
            path,
            f"the log spans {duration_s:.6g} s, {count:.6g} samples at resample.rate_hz = "
            f"{resample.rate_hz:g}, more than resample.max_samples = {resample.max_samples}; "
            "a corrupt timestamp? (raise the limit for a log that is really this long)",
        )
    return int(count)


def make_grid(duration_s: float, rate_hz: float) -> np.ndarray:
    """Grid times ``k / rate_hz`` (seconds from the first frame) covering ``[0, duration_s]``."""
    count = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return np.arange(count, dtype=np.float64) / rate_hz


def hold(times: np.ndarray, values: np.ndarray, grid: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, int]:
    """Sample ``values`` (at sorted ``times``) on ``grid``: each grid point takes the last value
    received at or before it, if that value is at most ``max_gap_s`` old; otherwise NaN. So a
    value is never carried across a gap between frames longer than ``max_gap_s``.
    Returns the resampled values and the number of gaps between frames longer than ``max_gap_s``."""
    out = np.full(grid.shape, np.nan)
    if times.size == 0:
        return out, 0
    index = np.searchsorted(times, grid, side="right") - 1
    safe = np.maximum(index, 0)
    ok = (index >= 0) & (grid - times[safe] <= max_gap_s)
    out[ok] = values[safe[ok]]
    return out, int(np.count_nonzero(np.diff(times) > max_gap_s))
