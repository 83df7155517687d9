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


def gpt_stats(answers: pd.DataFrame, with_series: bool = True) -> dict | None:
    """``GptStats`` of these answer rows (in log order), or None when there are none."""
    if answers is None or answers.empty:
        return None
    # plain arrays: a run has tens of rows, and pandas' per-operation cost would dominate
    role = answers["role"].to_numpy(dtype=object)
    parse = answers["parse"].to_numpy(dtype=object)
    is_driver, is_coach = role == "driver", role == "coach"
    driver = answers["action"].to_numpy(dtype=object)[is_driver]
    evaluation = answers["evaluation"].to_numpy(dtype=object)[is_coach]
    actions = {a: 0 for a in ACTIONS}
    actions["other"] = 0
    for action in driver:
        actions[action if action in actions and action != "other" else "other"] += 1
    latency = answers["latency_s"].to_numpy(dtype=np.float64, na_value=np.nan)
    latency = latency[~np.isnan(latency)]
    good, bad = int((evaluation == "good").sum()), int((evaluation == "bad").sum())
    lengths = [int(v) for v in answers["guideline_chars"][is_coach].dropna()]
    failed = int((parse == "failed").sum())
    return {
        "answers": int(len(answers)),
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
