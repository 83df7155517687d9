"""Per condition: its runs pooled, and mean ± sd across runs, with counts of every status.

A registered metric or field pools by its rule (:mod:`mad_data.evaluate.registry`; the means
weigh every moving sample the same: Σ values / Σ moving samples over the runs; a collision rate
is a ratio of sums, Σ collisions / Σ rate denominators over the runs that have a rate);
``across_runs`` gives the mean and the sample sd (n − 1) of the per-run values. Failed runs count
in ``n_runs`` and ``n_failed`` and contribute nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from mad_data.core.conditions import CONDITIONS, condition_order, method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate import registry
from mad_data.evaluate.gptstats import gpt_stats_parts
from mad_data.evaluate.units import MEAN_METRICS, study_denominator_m
from mad_data.intervals import mean_interval_record
from mad_data.rate_intervals import rate_interval

#: ``across_runs`` of the fields that are not in the registry (after the registry's, :func:`registry.spread_columns`)
SPREAD = ("duration_s",)


def _spread(values: list[float | None]) -> dict:
    present = np.array([v for v in values if v is not None], dtype=np.float64)
    return {
        "mean": float(present.mean()) if present.size else None,
        "sd": float(present.std(ddof=1)) if present.size > 1 else None,
        "n": int(present.size),
    }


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
    numerator = registry.STUDY_RATE_POOLING.numerator
    rows = [(r[numerator], study_denominator_m(r)) for r in scored if study_denominator_m(r) is not None]
    rate = rate_interval([c for c, _ in rows], [d / 1000.0 for _, d in rows], confidence) if rows else None
    if rate is None:
        rate = dict.fromkeys(("estimate", "ci_low", "ci_high", "df", "interval_method"), None)
        rate["interval_note"] = "no run has a study rate"
    out[registry.STUDY_RATE.name] = {"estimand": "pooled rate", **rate, "confidence": confidence, "n": len(rows)}
    return out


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
    runs: Sequence[Mapping],
    minutes_of: Callable[[str], pd.DataFrame] | pd.DataFrame,
    answers_of: Callable[[str], pd.DataFrame | Iterable[pd.DataFrame]],
    options: EvaluateSection,
) -> list[dict]:
    """One record per condition that has runs, in the study's order; ``minutes_of(code)`` and
    ``answers_of(code)`` give a condition's per-minute and gpt answer rows (read one condition at
    a time: a fleet's tables are on disk); ``minutes_of`` may be the whole per-minute table.
    ``answers_of`` may give a condition's answers in parts (the spilled table's, in order): the gpt
    summary adds them up a part at a time, so that a condition's answers are never held whole."""
    if isinstance(minutes_of, pd.DataFrame):
        minutes_of = _rows_of(minutes_of)
    out = []
    codes = sorted({r["condition"] for r in runs}, key=condition_order)
    for code in codes:
        mine = [r for r in runs if r["condition"] == code]
        scored = [r for r in mine if r["status"] != "failed"]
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
            **registry.pool(scored),
            "across_runs": {c: _spread([r[c] for r in scored]) for c in (*registry.spread_columns(), *SPREAD)},
            "intervals": condition_intervals(scored, options.confidence),
            "per_minute": condition_minutes(minutes_of(code)),
            "gpt": gpt_stats_parts(_parts(answers_of(code)), with_series=False),
        }
        out.append(record)
    return out


def _parts(answers: pd.DataFrame | Iterable[pd.DataFrame]) -> Iterable[pd.DataFrame]:
    return [answers] if isinstance(answers, pd.DataFrame) else answers


def _rows_of(table: pd.DataFrame) -> Callable[[str], pd.DataFrame]:
    """A condition's rows of a table held whole."""
    return lambda code: table[table["condition"] == code] if not table.empty else table


def missing_conditions(runs: Sequence[Mapping]) -> list[str]:
    present = {r["condition"] for r in runs}
    return [c for c in CONDITIONS if c not in present]


def finite(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))
