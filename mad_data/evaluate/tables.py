"""The evaluation's flat tables: ``runs.csv``'s rows from the run records, ``conditions.csv`` and
``condition_minutes.csv`` from the condition records, the planned contrasts as rows, each with its
whole-number columns kept whole (:func:`_typed`)."""

from __future__ import annotations

import math

import pandas as pd

from mad_data.evaluate.models import EvaluationMetrics


def _flat_gpt(prefix: str, stats: dict | None) -> dict:
    keys = (
        "answers",
        "driver_answers",
        "coach_answers",
        "parse_failed",
        "repaired",
        "latency_mean_s",
        "latency_median_s",
        "coach_good",
        "coach_bad",
        "coach_good_pct",
        "guideline_chars_first",
        "guideline_chars_last",
        "guideline_growth_chars",
    )
    out = {f"{prefix}{k}": (stats or {}).get(k) for k in keys}
    for action, count in ((stats or {}).get("actions") or {}).items():
        out[f"{prefix}action_{action}"] = count
    return out


_INT64 = (-(2**63), 2**63 - 1)


def _typed(rows: list[dict]) -> pd.DataFrame:
    """A table whose whole-number columns stay whole numbers where some values are missing.

    A column with a whole number beyond int64 (the splits of scipy's exact Mann–Whitney at 40
    against 40 runs: C(80, 40) ≈ 1.1 × 10²³) keeps its Python ints, written digit for digit as
    metrics.json has them; Int64 cannot hold it."""
    frame = pd.DataFrame(rows)
    for column in frame.columns:
        values = [v for v in frame[column] if v is not None and not (isinstance(v, float) and math.isnan(v))]
        if values and all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            if not all(_INT64[0] <= v <= _INT64[1] for v in values):
                continue  # pandas made it an object column of the Python ints: to_csv writes their digits
            frame[column] = pd.array(
                [None if v is None or (isinstance(v, float) and math.isnan(v)) else int(v) for v in frame[column]],
                dtype="Int64",
            )
    return frame


def run_row(run: dict) -> dict:
    """A run's row of ``runs.csv`` from its JSON record."""
    row = {k: v for k, v in run.items() if k not in ("per_minute", "gpt", "reasons", "notes")}
    row["reasons"] = " | ".join(run["reasons"])
    row["notes"] = " | ".join(run["notes"])
    row.update(_flat_gpt("gpt_", run["gpt"]))
    return row


def run_table(metrics: EvaluationMetrics, dumped: dict | None = None) -> pd.DataFrame:
    """One row per run; ``dumped``: the metrics' JSON dump when the caller has it (not made twice)."""
    return _typed([run_row(run) for run in (dumped or metrics.model_dump(mode="json", include={"runs"}))["runs"]])


def condition_table(metrics: EvaluationMetrics) -> pd.DataFrame:
    rows = []
    for record in metrics.model_dump(mode="json", include={"conditions"})["conditions"]:
        row = {k: v for k, v in record.items() if k not in ("per_minute", "gpt", "across_runs", "run_ids")}
        row["run_ids"] = " ".join(record["run_ids"])
        for column, spread in record["across_runs"].items():
            row[f"{column}_run_mean"], row[f"{column}_run_sd"], row[f"{column}_run_n"] = (
                spread["mean"],
                spread["sd"],
                spread["n"],
            )
        row.update(_flat_gpt("gpt_", record["gpt"]))
        rows.append(row)
    return _typed(rows)


def condition_minute_table(metrics: EvaluationMetrics) -> pd.DataFrame:
    rows = [{"condition": c.condition, **m.model_dump()} for c in metrics.conditions for m in c.per_minute]
    return (
        _typed(rows)
        if rows
        else pd.DataFrame(
            columns=["condition", "minute", "n_runs", "mean_speed_mps", "mean_throttle_pct", "mean_brake_pct"]
        )
    )


def contrast_rows(contrasts: dict) -> list[dict]:
    """The planned contrasts as flat rows: weights as ``DR:+1 DC:-1``, one ``n_<condition>`` each."""
    rows = []
    for record in contrasts["contrasts"]:
        row = {k: v for k, v in record.items() if k not in ("methods", "weights", "n")}
        row["methods"] = " ".join(record["methods"])
        row["weights"] = " ".join(f"{code}:{w:+g}" for code, w in record["weights"].items())
        row.update({f"n_{code}": n for code, n in record["n"].items()})
        rows.append(row)
    return rows


#: rows of a fleet-sized table per CSV part written
_SLICE_ROWS = 65536


def _slices(frame: pd.DataFrame):
    """``frame`` in slices of :data:`_SLICE_ROWS` rows (typed as the whole: the same CSV bytes)."""
    for start in range(0, len(frame), _SLICE_ROWS):
        yield frame.iloc[start : start + _SLICE_ROWS]
