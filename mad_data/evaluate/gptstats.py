"""Summaries of the model's answers: action distribution, parse failures, latency, coach verdicts
and how the integrated guideline grows. The same function summarises one run or a condition."""

from __future__ import annotations

from collections.abc import Iterable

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
    return _stats(*_frame_columns(answers), with_series)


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


def gpt_stats_parts(parts: Iterable[pd.DataFrame], with_series: bool = True) -> dict | None:
    """:func:`gpt_stats` of the rows of ``parts`` taken in order as one table, a part at a time: a
    condition's answers of a whole fleet (tens of rows a run, each a handful of Python strings once
    read) are never held at once, and what stays between parts is counts and numpy arrays."""
    total: _Partial | None = None
    for frame in parts:
        if frame is None or frame.empty:
            continue
        part = _partial(*_frame_columns(frame))
        total = part if total is None else total.merge(part)
        if not with_series and len(total.lengths) > 2:
            total.lengths = [total.lengths[0], total.lengths[-1]]  # all the summary reads of them
    return None if total is None else total.finish(with_series)


def _frame_columns(
    answers: pd.DataFrame,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (
        answers["role"].to_numpy(dtype=object),
        answers["parse"].to_numpy(dtype=object),
        answers["action"].to_numpy(dtype=object),
        answers["evaluation"].to_numpy(dtype=object),
        answers["latency_s"].to_numpy(dtype=np.float64, na_value=np.nan),
        answers["guideline_chars"].to_numpy(dtype=object, na_value=None),  # type: ignore[call-overload]  # stubs: na_value None
    )


class _Partial:
    """What :func:`_stats` needs of some rows, to be added to the next rows' (``merge``): counts,
    the latencies (float64, in row order: the mean and median are those of the whole array) and
    the coach's guideline lengths (only the first and last when the series is not wanted)."""

    __slots__ = ("counts", "actions", "latency", "lengths")

    def __init__(self, counts: dict[str, int], actions: dict[str, int], latency: list, lengths: list[int]):
        self.counts, self.actions, self.latency, self.lengths = counts, actions, latency, lengths

    def merge(self, other: _Partial) -> _Partial:
        for key, value in other.counts.items():
            self.counts[key] += value
        for key, value in other.actions.items():
            self.actions[key] += value
        self.latency.extend(other.latency)
        self.lengths.extend(other.lengths)
        return self

    def finish(self, with_series: bool) -> dict:
        c, lengths = self.counts, self.lengths
        latency = np.concatenate(self.latency) if self.latency else np.empty(0)
        good, bad = c["good"], c["bad"]
        return {
            "answers": c["answers"],
            "driver_answers": c["driver"],
            "coach_answers": c["coach"],
            "unknown_role": c["unknown"] - c["failed"],
            "parsed_json": c["json"],
            "repaired": c["repaired"],
            "parse_failed": c["failed"],
            "actions": self.actions,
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
            "guideline_chars": list(lengths) if with_series else [],
        }


def _partial(role, parse, action, evaluation, latency, guideline) -> _Partial:
    # plain arrays: a run has tens of rows, and pandas' per-operation cost would dominate
    is_driver, is_coach = role == "driver", role == "coach"
    driver = action[is_driver]
    evaluation = evaluation[is_coach]
    actions = {a: 0 for a in ACTIONS}
    actions["other"] = 0
    for a in driver:
        actions[a if a in actions and a != "other" else "other"] += 1
    lengths = [int(v) for v in guideline[is_coach] if v is not None and v == v]
    counts = {
        "answers": int(role.size),
        "driver": int(is_driver.sum()),
        "coach": int(is_coach.sum()),
        "unknown": int((role == "unknown").sum()),
        "json": int((parse == "json").sum()),
        "repaired": int((parse == "repaired").sum()),
        "failed": int((parse == "failed").sum()),
        "good": int((evaluation == "good").sum()),
        "bad": int((evaluation == "bad").sum()),
    }
    return _Partial(counts, actions, [latency[~np.isnan(latency)]], lengths)


def _stats(role, parse, action, evaluation, latency, guideline, with_series: bool) -> dict:
    return _partial(role, parse, action, evaluation, latency, guideline).finish(with_series)
