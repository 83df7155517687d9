"""The report's figures: matplotlib's object API on the Agg canvas (no pyplot, no global
state), the Okabe–Ito colour-blind-safe palette, labelled axes with units, PNG and PDF without
creation date or software stamp, so that the same numbers give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mad_data.core.figures import new_figure, private_matplotlib_config, save_figure  # noqa: F401 (re-exported)

#: Okabe & Ito (2008)
OKABE_ITO = {
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "purple": "#CC79A7",
    "grey": "#999999",
    "black": "#000000",
}
LABEL_COLOURS = {"risky": OKABE_ITO["vermillion"], "cautious": OKABE_ITO["blue"], "unlabelled": OKABE_ITO["grey"]}
LABEL_MARKERS = {"risky": "^", "cautious": "o", "unlabelled": "."}
#: rank 1 (most risky) … rank 4: vermillion, orange, sky blue, blue
RANK_COLOURS = [
    OKABE_ITO["vermillion"],
    OKABE_ITO["orange"],
    OKABE_ITO["sky_blue"],
    OKABE_ITO["blue"],
    OKABE_ITO["green"],
    OKABE_ITO["purple"],
]
RANK_HATCHES = ["", "//", "..", "xx", "\\\\", "++"]
_RC = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "font.family": "DejaVu Sans",
    "pdf.fonttype": 42,
    "svg.hashsalt": "mad-data",
    "hatch.linewidth": 0.6,
}


def save(figure, folder: Path, name: str, dpi: int) -> list[str]:
    return [f"{folder.name}/{path.name}" for path in save_figure(figure, folder, name, dpi)]


def style():
    """Fixed settings, whatever the user's matplotlibrc says."""
    private_matplotlib_config()
    import matplotlib

    defaults = {k: v for k, v in matplotlib.rcParamsDefault.items() if k != "backend"}
    return matplotlib.rc_context({**defaults, **_RC})


def cohort_distribution(folder: Path, drivers: list[dict], means: dict[str, float], dpi: int) -> list[str]:
    """Histograms of the drivers' mean speed and throttle; labelled drivers as coloured lines."""
    with style():
        figure = new_figure(8.0, 3.4)
        panels = (
            ("mean_speed_mps", "mean speed of the drive (m/s)", "speed"),
            ("mean_throttle_pct", "mean throttle (%)", "throttle"),
        )
        for index, (column, label, key) in enumerate(panels, 1):
            axis = figure.add_subplot(1, 2, index)
            values = [d[column] for d in drivers if d[column] is not None]
            if values:
                axis.hist(
                    values,
                    bins=min(12, max(3, len(values) // 2)),
                    color="#DDDDDD",
                    edgecolor="black",
                    linewidth=0.5,
                    label="all drivers",
                )
            if means.get(key) is not None:
                axis.axvline(
                    means[key], color="black", linestyle="--", linewidth=1.0, label=f"cohort mean {means[key]:.2f}"
                )
            top = axis.get_ylim()[1]
            low, high = axis.get_xlim()
            marked = sorted(
                (d for d in drivers if d["label"] in ("risky", "cautious") and d[column] is not None),
                key=lambda d: d[column],
            )
            level, previous = 0, None
            for d in marked:
                # stagger the names of drivers too close to tell apart
                level = (level + 1) % 3 if previous is not None and d[column] - previous < 0.03 * (high - low) else 0
                previous = d[column]
                axis.axvline(
                    d[column],
                    color=LABEL_COLOURS[d["label"]],
                    linewidth=1.4,
                    linestyle="-" if d["label"] == "risky" else ":",
                )
                axis.text(
                    d[column],
                    top * (0.97 - 0.22 * level),
                    d["driver_id"],
                    rotation=90,
                    ha="right",
                    va="top",
                    fontsize=7,
                    color=LABEL_COLOURS[d["label"]],
                )
            axis.set_xlabel(label)
            axis.set_ylabel("drivers (count)")
            axis.grid(axis="y", linewidth=0.4, alpha=0.5)
            axis.set_axisbelow(True)
        from matplotlib.lines import Line2D

        handles = [
            Line2D([], [], color="#DDDDDD", linewidth=6, label="all drivers"),
            Line2D([], [], color="black", linestyle="--", label="cohort mean"),
            Line2D([], [], color=LABEL_COLOURS["risky"], label="labelled risky"),
            Line2D([], [], color=LABEL_COLOURS["cautious"], linestyle=":", label="labelled cautious"),
        ]
        figure.legend(handles=handles, loc="upper center", ncol=4, frameon=False)
        figure.subplots_adjust(top=0.86, bottom=0.16, wspace=0.28, left=0.08, right=0.98)
        return save(figure, folder, "cohort_distribution", dpi)


def cohort_scatter(folder: Path, drivers: list[dict], means: dict[str, float], dpi: int) -> list[str]:
    with style():
        figure = new_figure(5.6, 4.2)
        axis = figure.add_subplot(1, 1, 1)
        for label in ("unlabelled", "cautious", "risky"):
            members = [
                d
                for d in drivers
                if d["label"] == label and d["mean_speed_mps"] is not None and d["mean_throttle_pct"] is not None
            ]
            if not members:
                continue
            axis.scatter(
                [d["mean_speed_mps"] for d in members],
                [d["mean_throttle_pct"] for d in members],
                color=LABEL_COLOURS[label],
                marker=LABEL_MARKERS[label] if label != "unlabelled" else "o",
                s=36 if label != "unlabelled" else 18,
                edgecolor="black",
                linewidth=0.4,
                label=label,
                zorder=3,
            )
            if label != "unlabelled":
                for d in members:
                    axis.annotate(
                        d["driver_id"],
                        (d["mean_speed_mps"], d["mean_throttle_pct"]),
                        textcoords="offset points",
                        xytext=(4, 3),
                        fontsize=7,
                    )
        if means.get("speed") is not None:
            axis.axvline(means["speed"], color="black", linestyle="--", linewidth=0.8)
        if means.get("throttle") is not None:
            axis.axhline(means["throttle"], color="black", linestyle="--", linewidth=0.8)
        axis.set_xlabel("mean speed of the drive (m/s)")
        axis.set_ylabel("mean throttle (%)")
        axis.set_title("Drivers' means; dashed: cohort means", fontsize=9)
        axis.grid(linewidth=0.4, alpha=0.5)
        if axis.get_legend_handles_labels()[0]:  # a study without drivers' means has none to name
            axis.legend(frameon=False, loc="best")
        figure.subplots_adjust(left=0.13, bottom=0.13, right=0.97)
        return save(figure, folder, "cohort_scatter", dpi)


def rank_bars(folder: Path, groups: list[dict], dpi: int) -> list[str]:
    """Per group, per clip: the share of participants giving each rank, stacked (1 = most risky)."""
    with style():
        count = max(1, len(groups))
        figure = new_figure(3.0 * count + 0.6, 3.8)
        widest = max((g["k"] if "k" in g else len(g["clips"]) for g in groups), default=3)
        for index, group in enumerate(groups, 1):
            axis = figure.add_subplot(1, count, index)
            clips = group["clips"]
            bottom = np.zeros(len(clips))
            for r in range(len(clips)):
                shares = np.array([f["pct"][r] if f["pct"][r] is not None else 0.0 for f in group["frequencies"]])
                axis.bar(
                    range(len(clips)),
                    shares,
                    bottom=bottom,
                    color=RANK_COLOURS[r % len(RANK_COLOURS)],
                    hatch=RANK_HATCHES[r % len(RANK_HATCHES)] or None,
                    edgecolor="black",
                    linewidth=0.5,
                    label=f"rank {r + 1}",
                )
                bottom += shares
            axis.set_xticks(range(len(clips)))
            axis.set_xticklabels(clips)
            axis.set_ylim(0, 100)
            axis.set_xlabel("clip (condition)")
            if index == 1:
                axis.set_ylabel("participants (%)")
            axis.set_title(f"{group['group']} (n = {group['n']})", fontsize=9)
        from matplotlib.patches import Patch

        handles = [
            Patch(
                facecolor=RANK_COLOURS[r],
                hatch=RANK_HATCHES[r] or None,
                edgecolor="black",
                label=f"rank {r + 1}" + (" (most risky)" if r == 0 else ""),
            )
            for r in range(widest)
        ]
        figure.legend(handles=handles, loc="upper center", ncol=widest, frameon=False)
        figure.subplots_adjust(top=0.82, bottom=0.14, wspace=0.25, left=0.06, right=0.99)
        return save(figure, folder, "humaneval_ranks", dpi)


def correlation_matrix(folder: Path, pairs: list[dict], names: dict[str, str], dpi: int, p_text) -> list[str]:
    """Pearson r of the three scores, with p-values in the cells (lower triangle: repeated-measures r)."""
    order = ["riskiness", "human_likeness", "intelligence"]
    with style():
        figure = new_figure(5.6, 4.2)
        axis = figure.add_subplot(1, 1, 1)
        matrix = np.full((3, 3), np.nan)  # the diagonal stays blank (grey)
        text = [["1" if i == j else "" for j in range(3)] for i in range(3)]
        for pair in pairs:
            i, j = order.index(pair["a"]), order.index(pair["b"])
            r, p = pair["pearson_r"], pair["pearson_p"]
            rm, rm_p = pair["rmcorr_r"], pair["rmcorr_p"]
            matrix[i, j] = r if r is not None else np.nan
            matrix[j, i] = rm if rm is not None else np.nan
            text[i][j] = "–" if r is None else f"r = {r:.2f}\np {p_text(p)}"
            text[j][i] = "–" if rm is None else f"r_rm = {rm:.2f}\np {p_text(rm_p)}"
        import matplotlib

        cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="#EEEEEE")
        image = axis.imshow(matrix, cmap=cmap, vmin=-1, vmax=1)
        for i in range(3):
            for j in range(3):
                value = matrix[i, j]
                colour = "white" if np.isfinite(value) and abs(value) > 0.6 else "black"
                axis.text(j, i, text[i][j], ha="center", va="center", fontsize=8, color=colour)
        labels = [names[o] for o in order]
        axis.set_xticks(range(3))
        axis.set_xticklabels(labels)
        axis.set_yticks(range(3))
        axis.set_yticklabels(labels)
        axis.set_xlabel("score (0–10)")
        axis.set_ylabel("score (0–10)")
        axis.set_title("Lower: repeated-measures r (primary); upper: Pearson r, ratings as independent", fontsize=9)
        bar = figure.colorbar(image, ax=axis, fraction=0.046, pad=0.04)
        bar.set_label("correlation coefficient (dimensionless)")
        figure.subplots_adjust(left=0.25, bottom=0.14, right=0.92)
        return save(figure, folder, "humaneval_correlations", dpi)


def style_score_histogram(
    folder: Path, histogram: dict, cautious_below: float, risky_above: float, dpi: int
) -> list[str]:
    with style():
        figure = new_figure(5.6, 3.4)
        axis = figure.add_subplot(1, 1, 1)
        edges, counts = histogram["edges"], histogram["counts"]
        if counts:
            lefts = np.array(edges[:-1], dtype=float)
            colours = [
                LABEL_COLOURS["cautious"]
                if left < cautious_below
                else LABEL_COLOURS["risky"]
                if left > risky_above
                else OKABE_ITO["grey"]
                for left in lefts
            ]
            axis.bar(lefts, counts, width=np.diff(edges), align="edge", color=colours, edgecolor="black", linewidth=0.4)
        axis.axvline(
            cautious_below,
            color=LABEL_COLOURS["cautious"],
            linestyle="--",
            linewidth=1.0,
            label=f"cautious: S < {cautious_below:g}",
        )
        axis.axvline(
            risky_above,
            color=LABEL_COLOURS["risky"],
            linestyle="-.",
            linewidth=1.0,
            label=f"risky: S > {risky_above:g}",
        )
        axis.set_xlabel("style score S = Σ risky options − Σ cautious options (points)")
        axis.set_ylabel("participants (count)")
        axis.grid(axis="y", linewidth=0.4, alpha=0.5)
        axis.set_axisbelow(True)
        axis.legend(frameon=False)
        figure.subplots_adjust(bottom=0.16, left=0.11, right=0.97)
        return save(figure, folder, "humaneval_style_score", dpi)


def demonstration_actions(folder: Path, counts: dict[str, dict[str, int]], actions: list[str], dpi: int) -> list[str]:
    """Demonstrations per action, one bar group per style."""
    with style():
        figure = new_figure(6.4, 3.6)
        axis = figure.add_subplot(1, 1, 1)
        styles = sorted(counts)
        width = 0.8 / max(1, len(styles))
        colours = {"cautious": LABEL_COLOURS["cautious"], "risky": LABEL_COLOURS["risky"]}
        for index, name in enumerate(styles):
            x = np.arange(len(actions)) + (index - (len(styles) - 1) / 2) * width
            axis.bar(
                x,
                [counts[name].get(a, 0) for a in actions],
                width=width,
                color=colours.get(name, OKABE_ITO["grey"]),
                hatch=RANK_HATCHES[index % 6] or None,
                edgecolor="black",
                linewidth=0.5,
                label=name,
            )
        axis.set_xticks(range(len(actions)))
        axis.set_xticklabels(actions, rotation=30, ha="right")
        axis.set_xlabel("action")
        axis.set_ylabel("demonstrations (count)")
        axis.grid(axis="y", linewidth=0.4, alpha=0.5)
        axis.set_axisbelow(True)
        axis.legend(frameon=False)
        figure.subplots_adjust(bottom=0.3, left=0.1, right=0.98)
        return save(figure, folder, "demonstrations_actions", dpi)
