"""Summaries of the model's answers: action distribution, parse failures, latency, coach verdicts
and how the integrated guideline grows. The same function summarises one run or a condition."""

from __future__ import annotations

import numpy as np
import pandas as pd

from mad_data.evaluate.readers.gpt import ACTIONS

ANSWER_COLUMNS = [
    "run_id",
    "condition",
    "file",
    "line",
    "role",
    "parse",
    "action",
    "evaluation",
    "guideline_chars",
    "latency_s",
    "error",
]

#: the columns :func:`gpt_stats` reads
GPT_STAT_COLUMNS = ["role", "parse", "action", "evaluation", "latency_s", "guideline_chars"]


def gpt_stats(answers: pd.DataFrame, with_series: bool = True) -> dict | None:
    """``GptStats`` of these answer rows (in log order), or None when there are none."""
    if answers is None or answers.empty:
        return None
    return _stats(
        answers["role"].to_numpy(dtype=object),
        answers["parse"].to_numpy(dtype=object),
        answers["action"].to_numpy(dtype=object),
        answers["evaluation"].to_numpy(dtype=object),
        answers["latency_s"].to_numpy(dtype=np.float64, na_value=np.nan),
        answers["guideline_chars"].to_numpy(dtype=object, na_value=None),  # type: ignore[call-overload]  # stubs: na_value None
        with_series,
    )


def gpt_stats_of(columns: dict, with_series: bool = True) -> dict | None:
    """:func:`gpt_stats` of one run's answer columns as the scorer makes them (plain lists of
    ANSWER_COLUMNS; empty: no answer), without a frame."""
    if not columns or not columns["role"]:
        return None
    return _stats(
        np.array(columns["role"], dtype=object),
        np.array(columns["parse"], dtype=object),
        np.array(columns["action"], dtype=object),
        np.array(columns["evaluation"], dtype=object),
        np.array(columns["latency_s"], dtype=np.float64),
        np.array(columns["guideline_chars"], dtype=object),
        with_series,
    )


def _stats(role, parse, action, evaluation, latency, guideline, with_series: bool) -> dict:
    # plain arrays: a run has tens of rows, and pandas' per-operation cost would dominate
    is_driver, is_coach = role == "driver", role == "coach"
    driver = action[is_driver]
    evaluation = evaluation[is_coach]
    actions = {a: 0 for a in ACTIONS}
    actions["other"] = 0
    for a in driver:
        actions[a if a in actions and a != "other" else "other"] += 1
    latency = latency[~np.isnan(latency)]
    good, bad = int((evaluation == "good").sum()), int((evaluation == "bad").sum())
    lengths = [int(v) for v in guideline[is_coach] if v is not None and v == v]
    failed = int((parse == "failed").sum())
    return {
        "answers": int(role.size),
        "driver_answers": int(is_driver.sum()),
        "coach_answers": int(is_coach.sum()),
        "unknown_role": int((role == "unknown").sum() - failed),
        "parsed_json": int((parse == "json").sum()),
        "repaired": int((parse == "repaired").sum()),
        "parse_failed": failed,
        "actions": actions,
        "latency_n": int(latency.size),
        "latency_mean_s": float(latency.mean()) if latency.size else None,
        "latency_median_s": float(np.median(latency)) if latency.size else None,
        "latency_max_s": float(latency.max()) if latency.size else None,
        "coach_good": good,
        "coach_bad": bad,
        "coach_good_bad_ratio": good / bad if bad else None,
        "coach_good_pct": good / (good + bad) * 100.0 if good + bad else None,
        "guideline_chars_first": lengths[0] if lengths else None,
        "guideline_chars_last": lengths[-1] if lengths else None,
        "guideline_growth_chars": lengths[-1] - lengths[0] if lengths else None,
        "guideline_chars": lengths if with_series else [],
    }
