"""Per condition: its runs pooled, and mean ± sd across runs, with counts of every status.

A registered metric pools by its rule (:data:`mad_data.evaluate.registry.METRICS`; the means
weigh every moving sample the same: Σ values / Σ moving samples over the runs); the pooled collision rate is Σ collisions / Σ rate denominators over the runs that have a rate;
``across_runs`` gives the mean and the sample sd (n − 1) of the per-run values. Failed runs count
in ``n_runs`` and ``n_failed`` and contribute nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from mad_data.core.conditions import CONDITIONS, condition_order, method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate import registry
from mad_data.evaluate.gptstats import gpt_stats
from mad_data.evaluate.metrics import per_km
from mad_data.evaluate.units import MEAN_METRICS, study_denominator_m
from mad_data.intervals import mean_interval_record
from mad_data.rate_intervals import rate_interval

#: ``across_runs`` of the fields that are not registered metrics (after those of the metrics with ``spread``)
SPREAD = (
    "collisions_per_km_study",
    "collisions_per_km_whole_run",
    "distance_m",
    "duration_s",
)


def _spread(values: list[float | None]) -> dict:
    present = np.array([v for v in values if v is not None], dtype=np.float64)
    return {
        "mean": float(present.mean()) if present.size else None,
        "sd": float(present.std(ddof=1)) if present.size > 1 else None,
        "n": int(present.size),
    }


def _pooled_rate(runs: Sequence[Mapping], rate: str, denominator_of) -> tuple[float | None, float | None]:
    n = d = 0.0
    have = False
    for run in runs:
        denominator = denominator_of(run)
        if run[rate] is None or denominator is None:
            continue
        have = True
        n += run["collisions"]
        d += denominator
    if not have or d <= 0:
        return None, None
    return n / d, d


def _whole_denominator(run: dict) -> float | None:
    return run["distance_m"] if run["collisions_per_m_whole_run"] is not None else None


def _source_denominator(source: str):
    """The study denominator of a run under one distance source (``speed`` or ``waypoints``)."""

    def denominator(run: dict) -> float | None:
        if run[f"collisions_per_km_study_by_{source}"] is None:
            return None
        return run[f"distance_to_last_collision_{source}_m"] if run["collisions"] else run[f"distance_{source}_m"]

    return denominator


def condition_intervals(scored: Sequence[Mapping], confidence: float) -> dict[str, dict]:
    """Per channel the mean of the runs' means with its t interval, and the pooled study rate
    with its interval by :data:`mad_data.rate_intervals.RATE_MIN_RUNS` (none below, with why)."""
    out = {}
    for metric, column in MEAN_METRICS.items():
        values = [r[column] for r in scored if r[column] is not None]
        record = {"estimand": "mean of the runs' means", "estimate": float(np.mean(values)) if values else None}
        if values:
            record.update(mean_interval_record([values], [1.0], confidence))
        else:
            record.update(ci_low=None, ci_high=None, df=None, interval_method=None, interval_note="no runs")
        out[metric] = {**record, "confidence": confidence, "n": len(values)}
    rows = [(r["collisions"], study_denominator_m(r)) for r in scored if study_denominator_m(r) is not None]
    rate = rate_interval([c for c, _ in rows], [d / 1000.0 for _, d in rows], confidence) if rows else None
    if rate is None:
        rate = dict.fromkeys(("estimate", "ci_low", "ci_high", "df", "interval_method"), None)
        rate["interval_note"] = "no run has a study rate"
    out["collisions_per_km_study"] = {"estimand": "pooled rate", **rate, "confidence": confidence, "n": len(rows)}
    return out


def _sum(runs: Sequence[Mapping], column: str) -> float | None:
    values = [r[column] for r in runs if r[column] is not None]
    return float(sum(values)) if values else None


def condition_minutes(minutes: pd.DataFrame) -> list[dict]:
    rows = []
    if minutes.empty:
        return rows
    for minute, group in minutes.groupby("minute", sort=True):
        used = group[group["moving_samples"] > 0]
        rows.append(
            {
                "minute": int(minute),
                "n_runs": int(used["run_id"].nunique()),
                **{
                    c: (float(used[c].mean()) if used[c].notna().any() else None)
                    for c in ("mean_speed_mps", "mean_throttle_pct", "mean_brake_pct")
                },
            }
        )
    return rows


def aggregate(
    runs: Sequence[Mapping], minutes: pd.DataFrame, answers_of: Callable[[str], pd.DataFrame], options: EvaluateSection
) -> list[dict]:
    """One record per condition that has runs, in the study's order; ``answers_of(code)`` gives a
    condition's gpt answer rows (read one condition at a time)."""
    out = []
    codes = sorted({r["condition"] for r in runs}, key=condition_order)
    for code in codes:
        mine = [r for r in runs if r["condition"] == code]
        scored = [r for r in mine if r["status"] != "failed"]
        study, study_d = _pooled_rate(scored, "collisions_per_m_study", study_denominator_m)
        whole, _ = _pooled_rate(scored, "collisions_per_m_whole_run", _whole_denominator)
        by_speed, _ = _pooled_rate(scored, "collisions_per_km_study_by_speed", _source_denominator("speed"))
        by_waypoints, _ = _pooled_rate(scored, "collisions_per_km_study_by_waypoints", _source_denominator("waypoints"))
        record = {
            "condition": code,
            "method": method_of(code),
            "style": style_of(code),
            "n_runs": len(mine),
            "n_scored": len(scored),
            "n_ok": sum(r["status"] == "ok" for r in mine),
            "n_partial": sum(r["status"] == "partial" for r in mine),
            "n_failed": sum(r["status"] == "failed" for r in mine),
            "run_ids": [r["run_id"] for r in mine],
            "time_base": options.time_base,
            "distance_source": options.distance_source,
            "collision_rate": options.collision_rate,
            "samples": sum(r["samples"] for r in scored),
            "moving_samples": sum(r["moving_samples"] for r in scored),
            "duration_s": float(sum(r["duration_s"] or 0.0 for r in scored)),
            "wall_duration_s": float(sum(r["wall_duration_s"] or 0.0 for r in scored)),
            "moving_time_s": float(sum(r["moving_time_s"] or 0.0 for r in scored)),
            "distance_m": float(sum(r["distance_m"] or 0.0 for r in scored)),
            "distance_speed_m": float(sum(r["distance_speed_m"] or 0.0 for r in scored)),
            "distance_waypoints_m": _sum(scored, "distance_waypoints_m"),
            "collisions": int(sum(r["collisions"] or 0 for r in scored)),
            "collisions_per_km_study": per_km(study),
            "study_rate_denominator_m": study_d,
            "collisions_per_km_study_by_speed": per_km(by_speed),
            "collisions_per_km_study_by_waypoints": per_km(by_waypoints),
            "collisions_per_km_whole_run": per_km(whole),
            **registry.pool(scored),
            "across_runs": {c: _spread([r[c] for r in scored]) for c in (*registry.spread_columns(), *SPREAD)},
            "intervals": condition_intervals(scored, options.confidence),
            "per_minute": condition_minutes(minutes[minutes["condition"] == code] if not minutes.empty else minutes),
            "gpt": gpt_stats(answers_of(code), with_series=False),
        }
        out.append(record)
    return out


def missing_conditions(runs: Sequence[Mapping]) -> list[str]:
    present = {r["condition"] for r in runs}
    return [c for c in CONDITIONS if c not in present]


def finite(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))
