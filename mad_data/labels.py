"""Cohort statistics and the labelling rule (the outlier tests are in :mod:`mad_data.stats`).

A driver is labelled risky when the questionnaire says risky *and* the driving agrees: speed an
outlier above the cohort by the configured test, throttle above the cohort mean (by default).
Cautious symmetrically. Everyone else stays unlabelled, with the reason in words. With
``style.require_questionnaire = false`` the outlier tests alone decide (studies without MDSI);
when no driver has throttle data (throttle unmapped) the throttle part of the rule does not
apply, and the reason says so.

All statistics are over the drivers that have a value; the cohort mean is the mean of the
drivers' means (each driver weighs the same, however long their drive), the standard deviation
is the sample one (n - 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mad_data.core.records import p_column
from mad_data.stats import OUTLIER_TEST_NAMES, OUTLIER_TESTS, outlier_test


@dataclass(frozen=True)
class Judgement:
    label: str  # risky, cautious, unlabelled
    reason: str


def label_driver(
    mdsi_style: str | None,
    speed_dev: float | None,
    speed_outlier: bool,
    throttle_dev: float | None,
    throttle_outlier: bool,
    test: str,
    throttle_rule: str,
    require_questionnaire: bool = True,
) -> Judgement:
    """Both the questionnaire and the driving must agree; otherwise unlabelled, with the reason.

    ``require_questionnaire=False``: the questionnaire is not asked, the outlier tests alone
    decide (the side of the cohort the driver is on gives the style). ``throttle_rule`` may be
    ``unrecorded`` (no driver has throttle data): the throttle part does not apply."""
    name = OUTLIER_TEST_NAMES[test]
    if speed_dev is None:
        return Judgement("unlabelled", "no driving data (no speed samples)")
    speed = f"speed {speed_dev:+.2f} %"
    if not require_questionnaire:
        if speed_dev == 0 or not speed_outlier:
            return Judgement("unlabelled", f"driving only; {speed}, not an outlier ({name})")
        return _throttle_part(
            "risky" if speed_dev > 0 else "cautious",
            "driving only",
            f"{speed} (outlier, {name})",
            throttle_dev,
            throttle_outlier,
            name,
            throttle_rule,
        )
    if mdsi_style is None:
        return Judgement("unlabelled", f"no MDSI style (questionnaire missing or incomplete); {speed}")
    if mdsi_style == "none":
        if speed_outlier:
            return Judgement("unlabelled", f"questionnaire reports no style; {speed} (outlier, {name})")
        return Judgement("unlabelled", f"questionnaire reports no style; {speed}")
    above = mdsi_style == "risky"
    side = "above" if above else "below"
    prefix = f"questionnaire {mdsi_style}"
    if (speed_dev > 0) != above or speed_dev == 0:
        return Judgement("unlabelled", f"{prefix}; {speed}, not {side} the cohort")
    if not speed_outlier:
        return Judgement("unlabelled", f"{prefix}; {speed}, not an outlier ({name})")
    return _throttle_part(
        mdsi_style, prefix, f"{speed} (outlier, {name})", throttle_dev, throttle_outlier, name, throttle_rule
    )


def _throttle_part(
    style: str, prefix: str, speed: str, throttle_dev: float | None, throttle_outlier: bool, name: str, rule: str
) -> Judgement:
    """The throttle condition of a label whose speed condition holds."""
    if rule == "ignore":
        return Judgement(style, f"{prefix}; {speed}")
    if rule == "unrecorded":
        return Judgement(style, f"{prefix}; {speed}; throttle rule not applied (no throttle data in the study)")
    if throttle_dev is None:
        return Judgement("unlabelled", f"{prefix}; {speed}; no throttle data")
    above = style == "risky"
    side = "above" if above else "below"
    throttle = f"throttle {throttle_dev:+.2f} %"
    if (throttle_dev > 0) != above or throttle_dev == 0:
        return Judgement("unlabelled", f"{prefix}; {speed}; {throttle}, not {side} the cohort mean")
    if rule == "outlier" and not throttle_outlier:
        return Judgement("unlabelled", f"{prefix}; {speed}; {throttle}, not an outlier ({name})")
    return Judgement(style, f"{prefix}; {speed}; {throttle}")


def assess_cohort(table, mdsi: dict, options) -> tuple[list[dict], dict]:
    """Deviations, z-scores, outlier tests and labels for a cohort, with the labels' sensitivity
    to the outlier test and its parameters (``cohort["sensitivity"]``, see
    :func:`label_sensitivity`) and the questionnaire's counts before and
    after the label rule (``cohort["questionnaire"]``).

    ``table``: rows with ``driver_id``, ``mean_speed_mps``, ``mean_throttle_pct`` (None where a
    driver has no driving data); ``mdsi``: driver → :class:`~mad_data.survey.mdsi.DriverScores`
    (absent: no questionnaire); ``options``: the config's ``[style]`` section.
    Returns the per-driver columns (in table order) and the cohort figures."""
    rows, cohort = label_cohort(table, mdsi, options)
    cohort["sensitivity"] = label_sensitivity(table, mdsi, options, rows)
    cohort["questionnaire"] = questionnaire_counts(rows, mdsi)
    return rows, cohort


def label_cohort(table, mdsi: dict, options) -> tuple[list[dict], dict]:
    """:func:`assess_cohort` under one setting of the options, without the sensitivity grid."""
    rows = [dict(r) for r in table]
    cohort: dict = {"drivers": len(rows), "outlier_test": options.speed_test, "throttle_rule": options.throttle_rule}
    for channel, column in (("speed", "mean_speed_mps"), ("throttle", "mean_throttle_pct")):
        present = [i for i, r in enumerate(rows) if r[column] is not None and not math.isnan(r[column])]
        values = np.array([rows[i][column] for i in present], dtype=np.float64)
        for r in rows:
            r.update({f"{channel}_dev_pct": None, f"{channel}_z": None})
            for test in OUTLIER_TESTS:
                r.update(
                    {
                        f"{channel}_{test}_stat": None,
                        f"{channel}_{test}_crit": None,
                        p_column(channel, test): None,
                        f"{channel}_{test}_outlier": None,
                    }
                )
        if values.size < 3:
            cohort[channel] = {"n": int(values.size), "note": "fewer than 3 drivers: no cohort statistics"}
            continue
        mean, sd = float(values.mean()), float(values.std(ddof=1))
        max_outliers = options.max_outliers or max(1, values.size // 4)
        results = {
            test: outlier_test(test, values, options.alpha, max_outliers, options.z_threshold, options.iqr_k)
            for test in OUTLIER_TESTS
        }
        for k, i in enumerate(present):
            r = rows[i]
            r[f"{channel}_dev_pct"] = (values[k] / mean - 1) * 100
            r[f"{channel}_z"] = (values[k] - mean) / sd if sd > 0 else 0.0
            for test, result in results.items():
                r[f"{channel}_{test}_stat"] = _clean(result.statistic[k])
                r[f"{channel}_{test}_crit"] = _clean(result.critical[k])
                r[p_column(channel, test)] = _clean(result.p_value[k])
                r[f"{channel}_{test}_outlier"] = bool(result.outlier[k])
        cohort[channel] = {
            "n": int(values.size),
            "mean": mean,
            "sd": sd,
            "tests": {test: result.detail for test, result in results.items()},
        }
    test = options.speed_test
    throttle_rule = options.throttle_rule
    if throttle_rule != "ignore" and all(r["throttle_dev_pct"] is None for r in rows) and cohort["speed"]["n"] >= 3:
        throttle_rule = "unrecorded"  # throttle unmapped or never sent: the speed test alone decides
        cohort["throttle_rule_applied"] = False
    for r in rows:
        scores = mdsi.get(r["driver_id"])
        style = (
            scores.style if scores is not None and (scores.risky is not None or scores.cautious is not None) else None
        )
        judgement = label_driver(
            style,
            r["speed_dev_pct"],
            bool(r[f"speed_{test}_outlier"]),
            r["throttle_dev_pct"],
            bool(r[f"throttle_{test}_outlier"]),
            test,
            throttle_rule,
            getattr(options, "require_questionnaire", True),
        )
        r["label"], r["label_reason"] = judgement.label, judgement.reason
    return rows, cohort


def _clean(value) -> float | None:
    value = float(value)
    return None if math.isnan(value) else value


# -- how robust the labels are -----------------------------------------------------------------

#: the settings the labels are recomputed under (the configured ones are always added)
SENSITIVITY_ALPHAS = (0.01, 0.05, 0.10)
SENSITIVITY_MAX_OUTLIERS = tuple(range(1, 9))
SENSITIVITY_Z_THRESHOLDS = (2.0, 2.5, 3.0)
SENSITIVITY_IQR_K = (1.0, 1.5, 3.0)
#: Rosner (1983): the generalised ESD's approximate critical values are very accurate for n >= 25
ESD_ACCURATE_N = 25
_PARAMETER = {"esd": "max_outliers", "z": "z_threshold", "iqr": "iqr_k"}


def sensitivity_grid(options, n: int) -> list[dict]:
    """The settings of :func:`label_sensitivity`: the generalised ESD under every ``alpha`` ×
    ``max_outliers`` of the grid, the z-score under every threshold, the IQR fences under every
    k; the configured value of each is in its grid."""
    default_max = options.max_outliers or max(1, n // 4)
    cells = [
        {"test": "esd", "alpha": alpha, "max_outliers": m}
        for alpha in sorted({*SENSITIVITY_ALPHAS, options.alpha})
        for m in sorted({*SENSITIVITY_MAX_OUTLIERS, default_max})
    ]
    cells += [{"test": "z", "z_threshold": t} for t in sorted({*SENSITIVITY_Z_THRESHOLDS, options.z_threshold})]
    cells += [{"test": "iqr", "iqr_k": k} for k in sorted({*SENSITIVITY_IQR_K, options.iqr_k})]
    for cell in cells:
        cell["configured"] = cell["test"] == options.speed_test and all(
            cell[key] == (default_max if key == "max_outliers" else getattr(options, key))
            for key in cell
            if key not in ("test", "configured")
        )
    return cells


def label_sensitivity(table, mdsi: dict, options, rows: list[dict] | None = None) -> dict:
    """The labels the rule gives under each setting of :func:`sensitivity_grid`, how many
    drivers keep their configured label in every setting (overall and per test), and the
    caveats (the ESD's critical values below n = 25). ``rows``: the configured labelling, when
    already computed."""
    rows = rows if rows is not None else label_cohort(table, mdsi, options)[0]
    n = sum(r["speed_dev_pct"] is not None for r in rows)
    if n < 3:
        return {"note": "fewer than 3 drivers with speed data: no outlier tests, no sensitivity"}
    configured = {r["driver_id"]: r["label"] for r in rows}
    cells = sensitivity_grid(options, n)
    seen: dict[str, list[str]] = {d: [] for d in configured}
    for cell in cells:
        update = {"speed_test": cell["test"], **{k: v for k, v in cell.items() if k not in ("test", "configured")}}
        labelled, _ = label_cohort(table, mdsi, options.model_copy(update=update))
        cell["speed_outliers"] = sum(bool(r[f"speed_{cell['test']}_outlier"]) for r in labelled)
        cell["labels"] = {s: sorted(r["driver_id"] for r in labelled if r["label"] == s) for s in ("risky", "cautious")}
        cell["changed"] = sorted(r["driver_id"] for r in labelled if r["label"] != configured[r["driver_id"]])
        for r in labelled:
            seen[r["driver_id"]].append(r["label"])
    changing = {d: labels for d, labels in seen.items() if set(labels) != {configured[d]}}
    by_test = {}
    for test in OUTLIER_TESTS:
        changed = {d for cell in cells if cell["test"] == test for d in cell["changed"]}
        by_test[test] = {
            "settings": sum(cell["test"] == test for cell in cells),
            "parameter": _PARAMETER[test],
            "stable": len(configured) - len(changed),
        }
    notes = []
    if n < ESD_ACCURATE_N:
        notes.append(
            f"n = {n} drivers is below {ESD_ACCURATE_N}: the generalised ESD's critical values are "
            f"approximations that Rosner (1983) found very accurate for n >= {ESD_ACCURATE_N} and "
            "reasonably accurate for n >= 15"
        )
    return {
        "n": n,
        "settings": len(cells),
        "grid": cells,
        "drivers": len(configured),
        "stable": len(configured) - len(changing),
        "by_test": by_test,
        "changing": [
            {
                "driver_id": d,
                "label": configured[d],
                "kept": labels.count(configured[d]),
                **{s: labels.count(s) for s in ("risky", "cautious", "unlabelled")},
            }
            for d, labels in sorted(changing.items())
        ],
        "notes": notes,
    }


def questionnaire_counts(rows: list[dict], mdsi: dict) -> dict:
    """The drivers' questionnaire before and after the label rule: per roster group and in all,
    how many drivers answered the MDSI, the style each reported (``missing``: no answers or an
    incomplete style score), and the labels the rule gave them (before any label given in
    drivers.csv replaces it)."""
    styles = ("risky", "cautious", "none", "missing")

    def reported(driver_id: str) -> str:
        scores = mdsi.get(driver_id)
        if scores is None or (scores.risky is None and scores.cautious is None):
            return "missing"
        return scores.style

    def count(members: list[dict]) -> dict:
        return {
            "drivers": len(members),
            "mdsi_answered": sum(r["driver_id"] in mdsi for r in members),
            "reported": {s: sum(reported(r["driver_id"]) == s for r in members) for s in styles},
            "labelled_by_rule": {s: sum(r["label"] == s for r in members) for s in ("risky", "cautious", "unlabelled")},
        }

    groups = sorted({r.get("group") or "" for r in rows})
    return {
        "all": count(rows),
        "groups": {g: count([r for r in rows if (r.get("group") or "") == g]) for g in groups},
    }
