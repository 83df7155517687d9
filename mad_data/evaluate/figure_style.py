"""The evaluator's figure style, shared by its figure modules: the Okabe–Ito colour-blind-safe
palette (one colour per style), hatching and line style per method so the figures survive
greyscale, conditions grouped by method on the x axis, stamp-free PNG and PDF."""

from __future__ import annotations

from pathlib import Path

from mad_data.core.figures import save_figure

#: Okabe & Ito (2008): blue, grey, vermillion
STYLE_COLOURS = {"C": "#0072B2", "N": "#999999", "R": "#D55E00"}
STYLE_NAMES = {"C": "cautious", "N": "not aligned", "R": "risky"}
METHOD_HATCH = {"D": "", "F": "//", "M": ".."}
METHOD_LINE = {"D": "-", "F": "--", "M": ":"}
STYLE_MARKER = {"C": "o", "N": "s", "R": "^"}


def save(figure, folder: Path, name: str) -> list[str]:
    return [path.name for path in save_figure(figure, folder, name, dpi=150)]


def positions(codes: list[str]) -> list[float]:
    """x of each condition: grouped by method with a gap between methods."""
    x, out, previous = 0.0, [], None
    for code in codes:
        if previous is not None and code[0] != previous:
            x += 0.6
        out.append(x)
        x += 1.0
        previous = code[0]
    return out


def integer_ticks(axis, which: str = "x") -> None:
    """Ticks only at whole numbers (minutes, answer counts): a bin or an answer has no 1.25."""
    from matplotlib.ticker import MaxNLocator

    getattr(axis, f"{which}axis").set_major_locator(MaxNLocator(integer=True))


def legend_right(axis, figure, **kwargs) -> None:
    """One legend column right of the axes, so that no entry covers a line; the axes give up
    the room it takes."""
    axis.legend(fontsize=8, ncol=1, frameon=False, loc="center left", bbox_to_anchor=(1.01, 0.5), **kwargs)
    figure.subplots_adjust(right=0.84)
