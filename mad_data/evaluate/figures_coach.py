"""The coach loop's figures, from the gpt logs the evaluator reads (:mod:`mad_data.evaluate.gptstats`):
the coach's good/bad judgements per condition, how the integrated guideline grows over the coach
answers of each run, and the driver's action distribution per condition.

Same conventions as :mod:`mad_data.evaluate.figures`: the object API on the Agg canvas, the
Okabe–Ito palette, line style per method, stamp-free PNG and PDF.
"""

from __future__ import annotations

import sys
from array import array
from pathlib import Path

import numpy as np

from mad_data.core.figures import new_figure
from mad_data.evaluate.figure_style import METHOD_LINE, STYLE_COLOURS, integer_ticks, legend_right, positions, save

COACH_FIGURES = ("coach_judgements", "guideline_growth", "driver_actions")
#: above this many runs with a guideline, the growth figure draws each condition's median and
#: quartiles instead of one line per run
MAX_RUN_LINES = 60
#: Okabe–Ito colours for the seven atomic actions and "other"
ACTION_COLOURS = ("#0072B2", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#D55E00", "#CC79A7", "#999999")


def _empty(axis, text: str) -> None:
    axis.text(0.5, 0.5, text, ha="center", va="center", transform=axis.transAxes, fontsize=9)


def coach_figures(folder: Path, runs: list[dict], conditions: list[dict]) -> list[str]:
    written = []
    codes = [c["condition"] for c in conditions]
    gpt = {c["condition"]: c["gpt"] or {} for c in conditions}

    figure = new_figure(6.4, 4.0)
    axis = figure.add_subplot(1, 1, 1)
    x = positions(codes)
    good = [gpt[c].get("coach_good", 0) for c in codes]
    bad = [gpt[c].get("coach_bad", 0) for c in codes]
    axis.bar(x, good, width=0.8, color="#009E73", edgecolor="black", linewidth=0.6, label="good")
    axis.bar(x, bad, width=0.8, bottom=good, color="#D55E00", edgecolor="black", linewidth=0.6, label="bad")
    for xi, g, b in zip(x, good, bad, strict=True):
        if g + b:
            axis.text(xi, g + b, f"{g / (g + b) * 100:.0f} %", ha="center", va="bottom", fontsize=7)
    axis.set_xticks(x)
    axis.set_xticklabels(codes)
    axis.set_xlabel("condition (labels: good share of the coach's judgements)")
    axis.set_ylabel("coach answers")
    axis.set_title("Coach judgements of the driver's short-term memory, per condition", fontsize=9)
    axis.legend(fontsize=8, frameon=False)
    if not any(good) and not any(bad):
        _empty(axis, "no coach answers in the gpt logs")
    written += save(figure, folder, "coach_judgements")

    figure = new_figure(7.2, 4.2)
    axis = figure.add_subplot(1, 1, 1)
    # each run's series as 4-byte lengths (a fleet's records are read one at a time from the
    # store: the lists of Python ints would cost ~30 bytes a value in the calling process)
    series_of = [
        (sys.intern(run["condition"]), array("i", s))
        for run in runs
        if (s := (run.get("gpt") or {}).get("guideline_chars") or [])
    ]
    drawn = len(series_of)
    if drawn <= MAX_RUN_LINES:
        labelled: set[str] = set()
        for code, series in series_of:
            axis.plot(
                np.arange(1, len(series) + 1),
                series,
                color=STYLE_COLOURS[code[1]],
                linestyle=METHOD_LINE[code[0]],
                linewidth=1.0,
                label=code if code not in labelled else None,
            )
            labelled.add(code)
        title = "Guideline growth: length of the integrated guideline, one line per run"
    else:  # a fleet: per condition the median over its runs at each coach answer, and the quartiles
        for code in codes:
            mine = [s for c, s in series_of if c == code]
            if not mine:
                continue
            longest = max(map(len, mine))
            table = np.full((len(mine), longest), np.nan)
            for i, s in enumerate(mine):
                table[i, : len(s)] = s
            x_answers = np.arange(1, longest + 1)
            low, mid, high = np.nanpercentile(table, [25, 50, 75], axis=0)
            colour = STYLE_COLOURS[code[1]]
            axis.plot(x_answers, mid, color=colour, linestyle=METHOD_LINE[code[0]], linewidth=1.2, label=code)
            axis.fill_between(x_answers, low, high, color=colour, alpha=0.15, linewidth=0)
        title = f"Guideline growth over {drawn:,} runs: median per condition, band: quartiles of the runs"
    axis.set_xlabel("coach answer (log order within the run)")
    axis.set_ylabel("integrated guideline (characters)")
    axis.set_title(title, fontsize=9)
    axis.grid(linewidth=0.4, alpha=0.5)
    integer_ticks(axis)
    if drawn:
        legend_right(axis, figure)
    else:
        _empty(axis, "no integrated guideline in the gpt logs")
    written += save(figure, folder, "guideline_growth")

    figure = new_figure(7.2, 4.2)
    axis = figure.add_subplot(1, 1, 1)
    actions = list(next((g["actions"] for g in gpt.values() if g.get("actions")), {}))
    totals = [sum((gpt[c].get("actions") or {}).values()) for c in codes]
    bottom = np.zeros(len(codes))
    # the palette has more colours than there are actions: only the first len(actions) are used
    for colour, action in zip(ACTION_COLOURS, actions, strict=False):
        share = np.array(
            [(gpt[c]["actions"][action] / t * 100.0) if t else 0.0 for c, t in zip(codes, totals, strict=True)],
            dtype=np.float64,
        )
        axis.bar(x, share, width=0.8, bottom=bottom, color=colour, edgecolor="black", linewidth=0.4, label=action)
        bottom += share
    axis.set_xticks(x)
    axis.set_xticklabels(codes)
    axis.set_xlabel("condition")
    axis.set_ylabel("driver answers (%)")
    axis.set_title("Driver action distribution per condition (share of the driver's answers)", fontsize=9)
    if actions:
        axis.legend(fontsize=7, ncol=1, frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5))
    figure.subplots_adjust(right=0.75)
    if not any(totals):
        _empty(axis, "no driver answers in the gpt logs")
    written += save(figure, folder, "driver_actions")
    return written
