"""The evaluation section's primary family: the paper's claim "multi-alignment separates the styles
most, demonstrations least" as planned contrasts (:mod:`mad_data.evaluate.contrasts`), shown before
the all-pairs tests; and the style check with each condition's effect, interval and the smallest
effect the design can detect."""

from __future__ import annotations

from mad_data.report.document import Column, Formats, Paragraph, Section, Table, format_value

_UNITS = {"speed": "m/s", "throttle": "% points", "brake": "% points", "collisions_per_km_study": "1/km"}
_WORDS = {
    "supported": "the data support it",
    "refuted": "the data refute it",
    "undetermined": "the data cannot decide (undetermined)",
}


def contrast_blocks(section: Section, comparisons, formats: Formats) -> None:
    contrasts = comparisons.contrasts
    if not contrasts.contrasts:
        return
    level = format_value(contrasts.confidence * 100, "float", formats, 0)
    section.heading("Planned contrasts: the paper's claim")
    per_metric = "; ".join(f"{c.metric}: {c.verdict}" for c in contrasts.claims)
    text = (
        f'The paper claims that "{contrasts.claim}". Tested as the primary family of planned contrasts per '
        "metric — each method's risky − cautious separation and the differences between the methods' "
        "separations (the method × style interaction) — with the Welch–Satterthwaite t on the "
        f"{'runs' if comparisons.unit == 'run' else 'per-minute means'}, Holm-adjusted over each metric's family "
        f"at alpha = {contrasts.alpha:g}. Overall, {_WORDS[contrasts.verdict]}; per metric: {per_metric}. "
        "Separations are signed in the direction the styles should differ (risky faster, more throttle, less "
        "brake, more collisions; −[…] marks a metric risky lowers), so a positive estimate is the expected "
        "direction. The claim is supported on a metric only where all three differences of separations are "
        "significant in the claimed order, refuted where one is significant the other way."
    )
    if comparisons.unit == "run" and any(c.metric == "collisions_per_km_study" for c in contrasts.claims):
        text += (
            " The collision rate here is the mean of the runs' study rates, not the pooled rate of the "
            "separation table."
        )
    section.add(Paragraph(text))
    for claim in contrasts.claims:
        section.add(Paragraph(f"{claim.metric}: {claim.verdict} — {claim.reason}."))
    section.add(
        Table(
            "evaluation_contrasts",
            f"Planned contrasts (primary family): estimate with its {level} % Welch–Satterthwaite interval "
            "(unadjusted), df, two-sided p and Holm-adjusted p over the metric's family; MDE: the smallest "
            "effect a two-sided t test at alpha detects with 80 % power at these runs' spread (noncentral t).",
            [
                Column("metric", "metric", "text"),
                Column("contrast", "contrast", "text"),
                Column("unit", "unit", "text"),
                Column("n", "n", "text"),
                Column("estimate", "estimate", "stat"),
                Column("ci_low", "CI low", "stat"),
                Column("ci_high", "CI high", "stat"),
                Column("df", "df", "float", decimals=1),
                Column("p_value", "p", "p"),
                Column("p_holm", "p (Holm)", "p"),
                Column("mde", "MDE", "stat"),
                Column("finding", "finding", "text"),
            ],
            [
                [
                    c.metric,
                    c.contrast,
                    _UNITS.get(c.metric, ""),
                    " ".join(f"{code} {n}" for code, n in c.n.items()),
                    c.estimate,
                    c.ci_low,
                    c.ci_high,
                    c.df,
                    c.p_value,
                    c.p_holm,
                    c.mde,
                    c.finding,
                ]
                for c in contrasts.contrasts
            ],
        )
    )
    section.add(
        Paragraph(
            "Secondary: the tests of every pair of conditions below are exploratory; they do not test the "
            "claim and their Holm family is the pairs of a metric."
        )
    )


def style_check_block(section: Section, comparisons, words: str) -> None:
    checks = comparisons.style_check
    first = next((s for s in checks if s.measured != "baseline"), None)
    margin = f"{first.margin_pct:g}" if first else "?"
    section.add(
        Table(
            "evaluation_style_check",
            f"Style check of each condition against its method's not-aligned baseline, on {words}: the "
            "difference of the means (and % of the baseline's) with its (1 − alpha) Welch interval and the "
            "smallest difference the design can detect at 80 % power (MDE). Undetermined: no difference shown, "
            f"but the interval reaches beyond ± {margin} % of the baseline, so the data cannot decide; "
            f"not distinguishable: the interval lies within ± {margin} %.",
            [
                Column("condition", "condition", "text"),
                Column("intended", "intended", "text"),
                Column("baseline", "baseline", "text"),
                Column("measured", "measured", "text"),
                Column("agrees", "agrees", "bool"),
                Column("n", "n", "int"),
                Column("n_baseline", "n baseline", "int"),
                Column("speed_effect", "speed diff., run means", unit="m/s"),
                Column("speed_effect_pct", "speed diff., run means", unit="%"),
                Column("speed_ci_low", "CI low", unit="m/s"),
                Column("speed_ci_high", "CI high", unit="m/s"),
                Column("speed_mde_pct", "MDE", unit="%"),
                Column("throttle_effect_pct", "throttle diff., run means", unit="%"),
                Column("speed_p", "speed p", "p"),
                Column("reason", "reason", "text", latex="p{6cm}"),
            ],
            [
                [
                    s.condition,
                    s.intended,
                    s.baseline,
                    s.measured,
                    s.agrees,
                    s.n,
                    s.n_baseline,
                    s.speed_effect,
                    s.speed_effect_pct,
                    s.speed_ci_low,
                    s.speed_ci_high,
                    s.speed_mde_pct,
                    s.throttle_effect_pct,
                    s.speed_p,
                    s.reason,
                ]
                for s in checks
            ],
        )
    )
