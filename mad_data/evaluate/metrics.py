"""The study's metrics on one run, as pure functions of arrays (definitions: ``docs/evaluate.md``).

``t`` is the time base in seconds from the run's first sample, strictly increasing; speeds are
m/s; pedals 0–100 %. Nothing here reads files or knows about formats.
"""

from __future__ import annotations

import math

import numpy as np


def cumulative_distance(t: np.ndarray, speed: np.ndarray, integration: str) -> np.ndarray:
    """Distance driven from the first sample to each sample, metres.

    ``trapezoid``: each interval at the mean of its two samples' speeds; ``hold``: at the speed of
    the sample that starts it."""
    if t.size == 0:
        return np.zeros(0)
    dt = np.diff(t)
    if integration == "trapezoid":
        steps = (speed[:-1] + speed[1:]) / 2 * dt
    elif integration == "hold":
        steps = speed[:-1] * dt
    else:
        raise ValueError(f"unknown integration {integration!r}")
    return np.concatenate([[0.0], np.cumsum(steps)])


def path_length(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    if x.size == 0:
        return np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])


def distance_at(times, t: np.ndarray, cumulative: np.ndarray):
    """Cumulative distance at arbitrary times: linear between samples, clamped to the run."""
    return np.interp(np.asarray(times, dtype=np.float64), t, cumulative)


def moving(speed: np.ndarray, stationary_speed_mps: float) -> np.ndarray:
    """A sample moves when its speed is above the threshold (0: any speed that is not exactly 0)."""
    return speed > stationary_speed_mps


def moving_time(t: np.ndarray, is_moving: np.ndarray) -> float:
    """Intervals that start at a moving sample, summed."""
    if t.size < 2:
        return 0.0
    return float(np.sum(np.diff(t) * is_moving[:-1]))


def mean_or_none(values: np.ndarray) -> float | None:
    values = values[~np.isnan(values)]
    return float(np.mean(values)) if values.size else None


def share_pct(values: np.ndarray, threshold: float) -> float | None:
    values = values[~np.isnan(values)]
    return float(np.mean(values > threshold) * 100.0) if values.size else None


def minute_bins(
    t: np.ndarray,
    speed: np.ndarray,
    throttle: np.ndarray,
    brake: np.ndarray,
    is_moving: np.ndarray,
    cumulative: np.ndarray | None,
    collision_times: np.ndarray,
    minute_s: float,
    partial: str,
) -> list[dict]:
    """Per-minute means: bins ``[k·minute_s, (k+1)·minute_s)`` of the time base from the run's
    first sample. A bin is kept when the run spends time in it (``span_s > 0``); with
    ``partial = "drop"`` only bins the run covers whole are kept. Means are over the bin's moving
    samples; ``distance_m`` is the cumulative distance across the bin's edges; ``collisions``
    counts the collision times in the bin (a collision after the last sample is in none)."""
    if t.size == 0:
        return []
    end = float(t[-1])
    index = np.floor(t / minute_s).astype(np.int64)
    ordered = bool(np.all(index[1:] >= index[:-1]))  # t increases: each bin is one slice of the samples
    rows = []
    for k in range(int(math.floor(end / minute_s)) + 1):
        start, stop = k * minute_s, (k + 1) * minute_s
        span = min(end, stop) - start
        if span <= 0 or (partial == "drop" and stop > end):
            continue
        if ordered:
            inside = slice(int(np.searchsorted(index, k, "left")), int(np.searchsorted(index, k, "right")))
        else:
            inside = index == k
        used = is_moving[inside]
        count = int(used.size)
        bin_speed, bin_throttle, bin_brake = speed[inside][used], throttle[inside][used], brake[inside][used]
        distance = None
        if cumulative is not None:
            low, high = distance_at([start, min(stop, end)], t, cumulative)
            distance = float(high - low)
        hits = int(np.sum((collision_times >= start) & (collision_times < stop) & (collision_times <= end)))
        rows.append(
            {
                "minute": k,
                "t_start_s": float(start),
                "span_s": float(span),
                "samples": count,
                "moving_samples": int(used.sum()),
                "mean_speed_mps": mean_or_none(bin_speed),
                "mean_throttle_pct": mean_or_none(bin_throttle),
                "mean_brake_pct": mean_or_none(bin_brake),
                "distance_m": distance,
                "collisions": hits,
            }
        )
    return rows


def collision_rates(collisions: int | None, to_last_m: float | None, whole_m: float | None, when_none: str) -> dict:
    """Collisions per metre and per km by both definitions, and the study rate's denominator.

    study: ``collisions / distance up to the last collision``; a run without collision has rate 0
    over its whole distance (``when_none = "zero"``) or none (``"null"``). whole_run:
    ``collisions / whole distance``. A zero or unknown denominator gives none (a run without
    collision still has the study rate 0 under ``"zero"``)."""
    study = study_d = whole = None
    if collisions is not None:
        if collisions == 0:
            if when_none == "zero":
                study, study_d = 0.0, whole_m
        elif to_last_m is not None and to_last_m > 0:
            study, study_d = collisions / to_last_m, to_last_m
        if whole_m is not None and whole_m > 0:
            whole = collisions / whole_m
    return {
        "collisions_per_m_study": study,
        "collisions_per_km_study": per_km(study),
        "study_rate_denominator_m": study_d,
        "collisions_per_m_whole_run": whole,
        "collisions_per_km_whole_run": per_km(whole),
    }


def per_km(value: float | None) -> float | None:
    return None if value is None else value * 1000.0
