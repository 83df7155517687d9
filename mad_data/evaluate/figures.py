"""The paper's result figures, from the condition table: collision rate per condition; throttle,
brake and speed per condition; per-minute speed, throttle and brake lines; and the coach loop's
figures (:mod:`mad_data.evaluate.figures_coach`).

Matplotlib's object API on the Agg canvas (no pyplot, no global state); the Okabe–Ito
colour-blind-safe palette, one colour per style, hatching and line style per method so that the
figures survive greyscale; PNG and PDF with the creation date and software stamps removed, so the
same metrics give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mad_data.core.conditions import METHODS
from mad_data.core.figures import new_figure
from mad_data.evaluate.figure_style import (
    METHOD_HATCH,
    METHOD_LINE,
    STYLE_COLOURS,
    STYLE_MARKER,
    STYLE_NAMES,
    integer_ticks,
    legend_right,
    positions,
    save,
)
from mad_data.evaluate.figures_coach import coach_figures

#: per-minute figures: column → figure name
PER_MINUTE = {
    "mean_speed_mps": "per_minute_speed",
    "mean_throttle_pct": "per_minute_throttle",
    "mean_brake_pct": "per_minute_brake",
}
PER_MINUTE_LABELS = {
    "mean_speed_mps": ("mean speed of moving samples (m/s)", "mean speed"),
    "mean_throttle_pct": ("mean throttle of moving samples (%)", "mean throttle"),
    "mean_brake_pct": ("mean brake of moving samples (%)", "mean brake"),
}
#: the collision rate each ``collision_rate`` choice draws, and its definition in words
RATE_KEYS = {"study": "collisions_per_km_study", "whole_run": "collisions_per_km_whole_run"}
RATE_DEFINITIONS = {
    "study": "collisions / distance up to the last collision (study rate)",
    "whole_run": "collisions / the whole run's distance (whole-run rate)",
}
FIGURES = (
    "collision_rate",
    "pedals_speed",
    *PER_MINUTE.values(),
    "coach_judgements",
    "guideline_growth",
    "driver_actions",
)


def _bars(axis, codes, values, errors=None, runs=None):
    x = positions(codes)
    for xi, code, value in zip(x, codes, values, strict=True):
        if value is None:
            axis.text(xi, 0, "n/a", ha="center", va="bottom", fontsize=8)
            continue
        axis.bar(
            xi,
            value,
            width=0.8,
            color=STYLE_COLOURS[code[1]],
            hatch=METHOD_HATCH[code[0]],
            edgecolor="black",
            linewidth=0.6,
        )
    if errors is not None:
        for xi, value, error in zip(x, values, errors, strict=True):
            if value is not None and error is not None:
                axis.errorbar(xi, value, yerr=error, color="black", capsize=3, linewidth=0.8)
    if runs is not None:
        for xi, points in zip(x, runs, strict=True):
            if points:
                offsets = np.linspace(-0.2, 0.2, len(points)) if len(points) > 1 else [0.0]
                axis.scatter([xi + o for o in offsets], points, s=10, color="black", zorder=3)
    axis.set_xticks(x)
    axis.set_xticklabels(codes)
    axis.set_xlabel("condition (method D/F/M × style C/N/R)")
    axis.grid(axis="y", linewidth=0.4, alpha=0.5)
    axis.set_axisbelow(True)


def _legend(figure, columns: int = 6):
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=STYLE_COLOURS[s], edgecolor="black", label=STYLE_NAMES[s]) for s in "CNR"]
    handles += [
        Patch(facecolor="white", edgecolor="black", hatch=METHOD_HATCH[m] or None, label=name)
        for m, name in METHODS.items()
    ]
    if columns == 3:  # legends fill column by column: first row the styles, second the methods
        handles = [h for pair in zip(handles[:3], handles[3:], strict=True) for h in pair]
    figure.legend(handles=handles, loc="upper center", ncol=columns, fontsize=8, frameon=False)


def write_figures(folder: Path, runs, conditions: list[dict], options, records=None) -> list[str]:
    """The figures of an evaluation. ``runs``: the run records (iterated once per condition:
    compact ones do); ``records``: the full records (iterated once, for the coach's guideline
    series; default ``runs``)."""
    folder.mkdir(parents=True, exist_ok=True)
    codes = [c["condition"] for c in conditions]
    written = []
    clock = "simulator time" if options.time_base == "sim" else "wall-clock time"

    figure = new_figure(6.4, 4.2)
    axis = figure.add_subplot(1, 1, 1)
    key = RATE_KEYS[options.collision_rate]
    per_run = [[r[key] for r in runs if r["condition"] == c and r[key] is not None] for c in codes]
    _bars(axis, codes, [c[key] for c in conditions], runs=per_run)
    axis.set_ylabel(f"{key} (1/km)")
    axis.set_title(
        f"{key}: {RATE_DEFINITIONS[options.collision_rate]}\npooled over runs (dots: runs); "
        f"distance from {options.distance_source}",
        fontsize=9,
    )
    _legend(figure, columns=3)
    figure.subplots_adjust(top=0.76, bottom=0.14)
    written += save(figure, folder, "collision_rate")

    figure = new_figure(12.0, 4.0)
    panels = (
        ("mean_throttle_pct", "mean throttle (%)", "Throttle"),
        ("mean_brake_pct", "mean brake (%)", "Brake"),
        ("mean_speed_mps", "mean speed (m/s)", "Speed"),
    )
    for index, (column, label, title) in enumerate(panels, 1):
        axis = figure.add_subplot(1, 3, index)
        errors = [c["across_runs"][column]["sd"] for c in conditions]
        _bars(axis, codes, [c[column] for c in conditions], errors=errors)
        axis.set_ylabel(label)
        axis.set_title(f"{title} (moving samples: speed > {options.stationary_speed_mps:g} m/s)", fontsize=9)
    _legend(figure)
    figure.subplots_adjust(top=0.82, bottom=0.15, wspace=0.3, left=0.06, right=0.98)
    written += save(figure, folder, "pedals_speed")

    for column, name in PER_MINUTE.items():
        written += _per_minute(folder, conditions, options, clock, column, name)
    written += coach_figures(folder, runs if records is None else records, conditions)
    return written


def _per_minute(folder: Path, conditions: list[dict], options, clock: str, column: str, name: str) -> list[str]:
    return save(per_minute_figure(conditions, options, clock, column), folder, name)


def per_minute_figure(conditions: list[dict], options, clock: str, column: str):
    """One per-minute line per condition: x is the bin's number (1: the first ``minute_s``
    seconds), on whole-number ticks; the legend sits right of the axes, clear of the lines."""
    label, what = PER_MINUTE_LABELS[column]
    figure = new_figure(7.2, 4.2)
    axis = figure.add_subplot(1, 1, 1)
    drawn = 0
    for c in conditions:
        rows = [(m["minute"], m[column]) for m in c["per_minute"] if m[column] is not None]
        if not rows:
            continue
        code = c["condition"]
        axis.plot(
            [k + 1 for k, _ in rows],
            [v for _, v in rows],
            color=STYLE_COLOURS[code[1]],
            linestyle=METHOD_LINE[code[0]],
            marker=STYLE_MARKER[code[1]],
            markersize=4,
            linewidth=1.2,
            label=code,
        )
        drawn += 1
    unit = "minute" if options.minute_s == 60 else f"bin of {options.minute_s:g} s"
    axis.set_xlabel(f"{clock}: {unit} (1 = the first {options.minute_s:g} s)")
    axis.set_ylabel(label)
    axis.set_title(f"Per-minute {what}, mean over each condition's runs", fontsize=9)
    axis.grid(linewidth=0.4, alpha=0.5)
    integer_ticks(axis)
    if drawn:
        legend_right(axis, figure)
    else:
        axis.text(
            0.5,
            0.5,
            f"no per-minute means: no run covers a whole {options.minute_s:g} s bin",
            ha="center",
            va="center",
            transform=axis.transAxes,
            fontsize=9,
        )
    figure.subplots_adjust(bottom=0.14)
    return figure
