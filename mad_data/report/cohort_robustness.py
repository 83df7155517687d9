"""The cohort section's robustness part: the drivers' questionnaire before and after the label
rule, and the labels under a grid of outlier tests and parameters, from ``cohort.json``
(``questionnaire`` and ``sensitivity``, written by :func:`mad_data.labels.assess_cohort`). A
``cohort.json`` of an older build without them gets neither."""

from __future__ import annotations

from mad_data.report.document import Column, Formats, Paragraph, Section, Table, format_value
from mad_data.stats import OUTLIER_TEST_NAMES, OUTLIER_TESTS

_STYLES = ("risky", "cautious", "none", "missing")
_PARAMETER_NAMES = {"max_outliers": "max. outliers", "z_threshold": "threshold", "iqr_k": "k"}


def questionnaire_blocks(section: Section, cohort: dict) -> None:
    counts = cohort.get("questionnaire")
    if not isinstance(counts, dict) or "all" not in counts:
        return
    groups = counts.get("groups") or {}
    rows = [[name or "(none)", c] for name, c in sorted(groups.items())] if len(groups) > 1 else []
    rows.append(["all", counts["all"]])
    section.add(
        Table(
            "cohort_questionnaire",
            "The drivers' MDSI questionnaire before and after the label rule, per roster group: drivers, "
            "those who answered, the style they reported (none: neither style; missing: no answers or no "
            "style score), and the labels the rule gave (questionnaire and driving agree).",
            [
                Column("group", "group", "text"),
                Column("drivers", "drivers", "int"),
                Column("mdsi_answered", "answered", "int"),
                *[Column(f"reported_{s}", f"reported {s}", "int") for s in _STYLES],
                *[Column(f"labelled_{s}", f"labelled {s}", "int") for s in ("risky", "cautious", "unlabelled")],
            ],
            [
                [
                    name,
                    c["drivers"],
                    c["mdsi_answered"],
                    *[c["reported"][s] for s in _STYLES],
                    *[c["labelled_by_rule"][s] for s in ("risky", "cautious", "unlabelled")],
                ]
                for name, c in rows
            ],
        )
    )


def _labels_text(labels: dict) -> str:
    parts = [f"{', '.join(labels[s])} {s}" for s in ("risky", "cautious") if labels[s]]
    return f"labels {' and '.join(parts)}" if parts else "labels no one"


def _esd_runs(grid: list[dict], alpha: float) -> str:
    """The configured alpha's ESD settings merged into runs of max_outliers with the same labels."""
    cells = sorted((c for c in grid if c["test"] == "esd" and c["alpha"] == alpha), key=lambda c: c["max_outliers"])
    runs: list[list] = []
    for cell in cells:
        if runs and runs[-1][2] == cell["labels"] and runs[-1][1] + 1 == cell["max_outliers"]:
            runs[-1][1] = cell["max_outliers"]
        else:
            runs.append([cell["max_outliers"], cell["max_outliers"], cell["labels"]])
    return "; ".join(
        f"max_outliers {low}{'' if low == high else f'–{high}'} {_labels_text(labels)}" for low, high, labels in runs
    )


def sensitivity_sentence(sensitivity: dict) -> str:
    grid = sensitivity["grid"]
    configured = next((c for c in grid if c["configured"]), None)
    tests = []
    by_test = {t: sensitivity["by_test"][t] for t in OUTLIER_TESTS if t in sensitivity["by_test"]}
    for test, figures in by_test.items():
        values = sorted({c[figures["parameter"]] for c in grid if c["test"] == test})
        if test == "esd":
            alphas = sorted({c["alpha"] for c in grid if c["test"] == "esd"})
            shown = f"alpha {', '.join(f'{a:g}' for a in alphas)} × max_outliers {values[0]}–{values[-1]}"
        else:
            shown = f"{_PARAMETER_NAMES[figures['parameter']]} {', '.join(f'{v:g}' for v in values)}"
        tests.append(f"{OUTLIER_TEST_NAMES[test]} ({shown})")
    text = (
        f"Label sensitivity: the label rule was run under {sensitivity['settings']} settings of the speed "
        f"outlier test — {'; '.join(tests)}. {sensitivity['stable']} of {sensitivity['drivers']} drivers keep "
        f"their label in every setting"
    )
    changing = sensitivity["changing"]
    if changing:
        text += "; the others keep it in " + ", ".join(
            f"{c['kept']} of {sensitivity['settings']} ({c['driver_id']}, {c['label']})" for c in changing
        )
    text += (
        "; per test, "
        + ", ".join(f"{OUTLIER_TEST_NAMES[t]} {f['stable']} of {sensitivity['drivers']}" for t, f in by_test.items())
        + "."
    )
    if configured is not None and configured["test"] == "esd":
        text += f" Generalised ESD at alpha {configured['alpha']:g}: {_esd_runs(grid, configured['alpha'])}."
    return text


def sensitivity_blocks(section: Section, cohort: dict, formats: Formats) -> None:
    sensitivity = cohort.get("sensitivity")
    if not isinstance(sensitivity, dict):
        return
    if "grid" not in sensitivity:
        if sensitivity.get("note"):
            section.add(Paragraph(f"Label sensitivity: {sensitivity['note']}."))
        return
    sentence = sensitivity_sentence(sensitivity)
    section.numbers["sensitivity"] = {
        "stable": sensitivity["stable"],
        "drivers": sensitivity["drivers"],
        "settings": sensitivity["settings"],
        "by_test": {t: f["stable"] for t, f in sensitivity["by_test"].items()},
        "notes": sensitivity["notes"],
        "sentence": sentence,
    }
    section.add(Paragraph(sentence))
    for note in sensitivity["notes"]:
        section.add(Paragraph(f"Caveat: {note}."))
    section.add(
        Table(
            "cohort_label_sensitivity",
            "Labels under each setting of the speed outlier test (the rest of the label rule as configured): "
            "the test, its parameters, the speed outliers it finds, the drivers it labels and those whose "
            "label differs from the configured setting's.",
            [
                Column("test", "test", "text"),
                Column("alpha", "alpha", "float"),
                Column("parameter", "parameter", "text"),
                Column("speed_outliers", "speed outliers", "int"),
                Column("risky", "risky", "text"),
                Column("cautious", "cautious", "text"),
                Column("changed", "label changed", "text"),
                Column("configured", "configured", "bool"),
            ],
            [
                [
                    OUTLIER_TEST_NAMES[c["test"]],
                    c.get("alpha"),
                    _parameter(c, formats),
                    c["speed_outliers"],
                    ", ".join(c["labels"]["risky"]) or "–",
                    ", ".join(c["labels"]["cautious"]) or "–",
                    ", ".join(c["changed"]) or "–",
                    c["configured"],
                ]
                for c in sensitivity["grid"]
            ],
        )
    )


def _parameter(cell: dict, formats: Formats) -> str:
    for key, name in _PARAMETER_NAMES.items():
        if key in cell:
            value = cell[key]
            shown = str(value) if isinstance(value, int) else format_value(value, "float", formats, 2)
            return f"{name} = {shown}"
    return ""
