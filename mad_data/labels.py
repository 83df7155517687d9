"""Cohort statistics, outlier tests and the labelling rule.

A driver is labelled risky when the questionnaire says risky *and* the driving agrees: speed an
outlier above the cohort by the configured test, throttle above the cohort mean (by default).
Cautious symmetrically. Everyone else stays unlabelled, with the reason in words.

All statistics are over the drivers that have a value; the cohort mean is the mean of the
drivers' means (each driver weighs the same, however long their drive), the standard deviation
is the sample one (n - 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

TESTS = ("esd", "z", "iqr")
TEST_NAMES = {"esd": "generalised ESD", "z": "z-score", "iqr": "IQR fences"}


@dataclass(frozen=True)
class OutlierResult:
    """Per driver (aligned with the input values): statistic, critical value, p-value, flag."""

    statistic: np.ndarray
    critical: np.ndarray
    p_value: np.ndarray
    outlier: np.ndarray
    detail: dict  # cohort-level figures of the test (fences, critical values, ...)


def z_test(values: np.ndarray, threshold: float) -> OutlierResult:
    mean, sd = float(np.mean(values)), float(np.std(values, ddof=1))
    z = (values - mean) / sd if sd > 0 else np.zeros_like(values)
    p = 2 * stats.norm.sf(np.abs(z))
    return OutlierResult(z, np.full(values.shape, threshold), p, np.abs(z) > threshold,
                         {"mean": mean, "sd": sd, "threshold": threshold})


def iqr_test(values: np.ndarray, k: float) -> OutlierResult:
    q1, q3 = (float(q) for q in np.percentile(values, [25, 75]))
    low, high = q1 - k * (q3 - q1), q3 + k * (q3 - q1)
    # statistic: distance beyond the nearer fence in IQRs (negative inside the fences)
    iqr = q3 - q1
    beyond = np.where(values > q3, values - high, low - values)
    statistic = beyond / iqr if iqr > 0 else np.zeros_like(values)
    return OutlierResult(statistic, np.zeros(values.shape), np.full(values.shape, np.nan),
                         (values < low) | (values > high),
                         {"q1": q1, "q3": q3, "iqr": iqr, "k": k, "lower_fence": low, "upper_fence": high})


def grubbs_critical(n: int, alpha: float) -> float:
    """Two-sided Grubbs critical value for a sample of ``n``."""
    t = stats.t.ppf(1 - alpha / (2 * n), n - 2)
    return (n - 1) / math.sqrt(n) * math.sqrt(t * t / (n - 2 + t * t))


def grubbs_p(g: float, n: int) -> float:
    """Two-sided p-value of the Grubbs statistic ``g`` for a sample of ``n`` (Bonferroni bound)."""
    denominator = (n - 1) ** 2 - n * g * g
    if denominator <= 0:
        return 0.0
    t = math.sqrt(n * (n - 2) * g * g / denominator)
    return min(1.0, 2 * n * float(stats.t.sf(t, n - 2)))


def esd_test(values: np.ndarray, alpha: float, max_outliers: int) -> OutlierResult:
    """Generalised ESD (Rosner 1983): Grubbs' test iterated up to ``max_outliers`` times; the
    number of outliers is the largest step whose statistic exceeds its critical value.

    Per driver: the statistic, critical value and p-value of the step that removed them (NaN for
    drivers never removed)."""
    n = values.size
    statistic, critical, p_value = (np.full(n, np.nan) for _ in range(3))
    remaining = list(range(n))
    steps = []
    for step in range(1, min(max_outliers, n - 2) + 1):
        sample = values[remaining]
        mean, sd = sample.mean(), sample.std(ddof=1)
        if sd == 0:
            break
        position = int(np.argmax(np.abs(sample - mean)))
        index = remaining.pop(position)
        size = sample.size
        r = float(abs(values[index] - mean) / sd)
        lam = grubbs_critical(size, alpha)
        statistic[index], critical[index], p_value[index] = r, lam, grubbs_p(r, size)
        steps.append({"step": step, "index": index, "n": size, "statistic": r, "critical": lam,
                      "p_value": p_value[index]})
    count = max((s["step"] for s in steps if s["statistic"] > s["critical"]), default=0)
    outlier = np.zeros(n, dtype=bool)
    for s in steps[:count]:
        outlier[s["index"]] = True
    return OutlierResult(statistic, critical, p_value, outlier,
                         {"alpha": alpha, "max_outliers": max_outliers, "outliers": count,
                          "steps": [{k: v for k, v in s.items() if k != "index"} for s in steps]})


def run_test(name: str, values: np.ndarray, alpha: float, max_outliers: int, z_threshold: float,
             iqr_k: float) -> OutlierResult:
    if name == "esd":
        return esd_test(values, alpha, max_outliers)
    if name == "z":
        return z_test(values, z_threshold)
    if name == "iqr":
        return iqr_test(values, iqr_k)
    raise ValueError(f"unknown outlier test {name!r}; expected one of {TESTS}")


@dataclass(frozen=True)
class Judgement:
    label: str  # risky, cautious, unlabelled
    reason: str


def label_driver(mdsi_style: str | None, speed_dev: float | None, speed_outlier: bool,
                 throttle_dev: float | None, throttle_outlier: bool, test: str, throttle_rule: str) -> Judgement:
    """Both the questionnaire and the driving must agree; otherwise unlabelled, with the reason."""
    name = TEST_NAMES[test]
    if speed_dev is None:
        return Judgement("unlabelled", "no driving data (no speed samples)")
    if mdsi_style is None:
        return Judgement("unlabelled", f"no MDSI style (questionnaire missing or incomplete); speed {speed_dev:+.2f} %")
    speed = f"speed {speed_dev:+.2f} %"
    if mdsi_style == "none":
        if speed_outlier:
            return Judgement("unlabelled", f"questionnaire reports no style; {speed} (outlier, {name})")
        return Judgement("unlabelled", f"questionnaire reports no style; {speed}")
    above = mdsi_style == "risky"
    side = "above" if above else "below"
    if (speed_dev > 0) != above or speed_dev == 0:
        return Judgement("unlabelled", f"questionnaire {mdsi_style}; {speed}, not {side} the cohort")
    if not speed_outlier:
        return Judgement("unlabelled", f"questionnaire {mdsi_style}; {speed}, not an outlier ({name})")
    speed = f"{speed} (outlier, {name})"
    if throttle_rule != "ignore":
        if throttle_dev is None:
            return Judgement("unlabelled", f"questionnaire {mdsi_style}; {speed}; no throttle data")
        throttle = f"throttle {throttle_dev:+.2f} %"
        if (throttle_dev > 0) != above or throttle_dev == 0:
            return Judgement("unlabelled", f"questionnaire {mdsi_style}; {speed}; {throttle}, not {side} the cohort mean")
        if throttle_rule == "outlier" and not throttle_outlier:
            return Judgement("unlabelled", f"questionnaire {mdsi_style}; {speed}; {throttle}, not an outlier ({name})")
        return Judgement(mdsi_style, f"questionnaire {mdsi_style}; {speed}; {throttle}")
    return Judgement(mdsi_style, f"questionnaire {mdsi_style}; {speed}")


def assess_cohort(table, mdsi: dict, options) -> tuple[list[dict], dict]:
    """Deviations, z-scores, outlier tests and labels for a cohort.

    ``table``: rows with ``driver_id``, ``mean_speed_mps``, ``mean_throttle_pct`` (None where a
    driver has no driving data); ``mdsi``: driver → :class:`~mad_data.survey.mdsi.DriverScores`
    (absent: no questionnaire); ``options``: the config's ``[style]`` section.
    Returns the per-driver columns (in table order) and the cohort figures."""
    rows = [dict(r) for r in table]
    cohort: dict = {"drivers": len(rows), "outlier_test": options.speed_test, "throttle_rule": options.throttle_rule}
    for channel, column in (("speed", "mean_speed_mps"), ("throttle", "mean_throttle_pct")):
        present = [i for i, r in enumerate(rows) if r[column] is not None and not math.isnan(r[column])]
        values = np.array([rows[i][column] for i in present], dtype=np.float64)
        for r in rows:
            r.update({f"{channel}_dev_pct": None, f"{channel}_z": None})
            for test in TESTS:
                r.update({f"{channel}_{test}_stat": None, f"{channel}_{test}_crit": None,
                          f"{channel}_{test}_p": None, f"{channel}_{test}_outlier": None})
        if values.size < 3:
            cohort[channel] = {"n": int(values.size), "note": "fewer than 3 drivers: no cohort statistics"}
            continue
        mean, sd = float(values.mean()), float(values.std(ddof=1))
        max_outliers = options.max_outliers or max(1, values.size // 4)
        results = {test: run_test(test, values, options.alpha, max_outliers, options.z_threshold, options.iqr_k)
                   for test in TESTS}
        for k, i in enumerate(present):
            r = rows[i]
            r[f"{channel}_dev_pct"] = (values[k] / mean - 1) * 100
            r[f"{channel}_z"] = (values[k] - mean) / sd if sd > 0 else 0.0
            for test, result in results.items():
                r[f"{channel}_{test}_stat"] = _clean(result.statistic[k])
                r[f"{channel}_{test}_crit"] = _clean(result.critical[k])
                r[f"{channel}_{test}_p"] = _clean(result.p_value[k])
                r[f"{channel}_{test}_outlier"] = bool(result.outlier[k])
        cohort[channel] = {"n": int(values.size), "mean": mean, "sd": sd,
                           "tests": {test: result.detail for test, result in results.items()}}
    test = options.speed_test
    for r in rows:
        scores = mdsi.get(r["driver_id"])
        style = scores.style if scores is not None and (scores.risky is not None or scores.cautious is not None) else None
        judgement = label_driver(
            style, r["speed_dev_pct"], bool(r[f"speed_{test}_outlier"]), r["throttle_dev_pct"],
            bool(r[f"throttle_{test}_outlier"]), test, options.throttle_rule)
        r["label"], r["label_reason"] = judgement.label, judgement.reason
    return rows, cohort


def _clean(value) -> float | None:
    value = float(value)
    return None if math.isnan(value) else value
