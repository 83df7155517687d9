"""The evaluation section's comparisons between conditions, at the unit the evaluator used (one
value per run by default), with what the design can reach; and the mixed model on the per-minute
means with the intraclass correlation of runs."""

from __future__ import annotations

from mad_data.report.document import Column, Formats, Paragraph, Section, Table, format_value

METRIC_UNITS = {
    "speed": "m/s",
    "throttle": "%",
    "brake": "%",
    "collisions_per_km_study": "1/km",
    "collisions_per_km_binned_minutes": "1/km",
}
METRIC_NOTES = {
    "collisions_per_km_study": "collisions_per_km_study: collisions / distance up to the last collision, per km",
    "collisions_per_km_binned_minutes": (
        "collisions_per_km_binned_minutes: collisions in whole per-minute bins / those bins' distance, per km (a "
        "run's last, partial minute and its collisions are left out)"
    ),
}


def _unit_words(unit: str) -> str:
    return "runs" if unit == "run" else "per-minute means (minutes treated as independent)"


def comparison_blocks(section: Section, comparisons, formats: Formats, alpha: float) -> None:
    unit = comparisons.unit
    section.heading("Comparisons between conditions")
    text = f"Unit of analysis: {comparisons.unit_note}."
    if unit == "minute":
        text += (
            " These tests treat the minutes of one run as independent observations; the run is the "
            "experimental unit, so their p-values overstate the evidence (run-level tests are the default)."
        )
    pairs = comparisons.pairwise
    if pairs:
        unreachable = sum(p.reachable is False for p in pairs)
        significant = sum(bool(p.significant) for p in pairs)
        text += (
            f" {significant} of {len(pairs)} pairwise tests are significant after Holm at alpha = {alpha:g}; "
            f"{unreachable} cannot reach it at all with their numbers of {_unit_words(unit).split(' ')[0]}."
        )
    notes = [METRIC_NOTES[m] for m in _rate_metrics(comparisons)]
    if notes:
        text += " Rates: " + "; ".join(notes) + "."
    section.add(Paragraph(text))
    section.add(
        Table(
            "evaluation_kruskal_wallis",
            f"Kruskal–Wallis test across the conditions on {_unit_words(unit)}: p by the method named (up to 100 "
            "values a permutation test of H over the pooled values, ties included: exact-permutation enumerates "
            "every assignment to the groups, permutation (N, seed S) draws N seeded ones, p = (count + 1) / "
            "(N + 1); beyond, asymptotic: chi-square), the chi-square p beside it for reference, and the smallest "
            "p the method can give these values.",
            [
                Column("metric", "metric", "text"),
                Column("unit", "unit of analysis", "text"),
                Column("n", "n", "int"),
                Column("statistic", "H", "stat"),
                Column("test_method", "method", "text"),
                Column("p_value", "p", "p"),
                Column("p_min", "smallest p", "p"),
                Column("p_chi2", "p (chi-square)", "p"),
                Column("note", "note", "text"),
            ],
            [
                [k.metric, k.unit, sum(k.n.values()), k.statistic, k.test_method, k.p_value, k.p_min, k.p_chi2, k.note]
                for k in comparisons.kruskal_wallis
            ],
        )
    )
    section.add(
        Table(
            "evaluation_pairwise",
            f"Pairwise two-sided Mann–Whitney U on {_unit_words(unit)} (n: {unit}s per condition; up to 100 "
            "values: exact without ties, exact-permutation with ties (every split of the pooled values, mid-ranks), "
            "permutation (N, seed S) beyond 200,000 splits; asymptotic beyond 100 values), Holm-adjusted per "
            "metric; the smallest p the test used can reach (exact: 2 / C(n_a + n_b, n_a); with ties the smallest "
            "over every split of the tied values) raw and after Holm; effect size Cliff's δ = P(a > b) − P(a < b).",
            [
                Column("metric", "metric", "text"),
                Column("a", "a", "text"),
                Column("b", "b", "text"),
                Column("n_a", "n a", "int"),
                Column("n_b", "n b", "int"),
                Column("median_a", "median a"),
                Column("median_b", "median b"),
                Column("u_statistic", "U", "stat", decimals=1),
                Column("test_method", "method", "text"),
                Column("p_value", "p", "p"),
                Column("p_min", "smallest p", "p"),
                Column("p_holm", "p (Holm)", "p"),
                Column("p_holm_min", "smallest p (Holm)", "p"),
                Column("cliffs_delta", "Cliff's δ", "stat"),
                Column("significant", "significant", "bool"),
                Column("reachable", "alpha reachable", "bool"),
            ],
            [
                [
                    p.metric,
                    p.a,
                    p.b,
                    p.n_a,
                    p.n_b,
                    p.median_a,
                    p.median_b,
                    p.u_statistic,
                    p.test_method,
                    p.p_value,
                    p.p_min,
                    p.p_holm,
                    p.p_holm_min,
                    p.cliffs_delta,
                    p.significant,
                    p.reachable,
                ]
                for p in pairs
            ],
        )
    )
    if comparisons.separation:
        level = comparisons.separation[0].confidence
        resampled = comparisons.separation[0].resampled
        section.add(
            Table(
                "evaluation_separation",
                f"Separation of the styles per method: risky − cautious, with a "
                f"{format_value(level * 100, 'float', formats, 0)} % percentile bootstrap interval resampling "
                f"{resampled} within each condition"
                + (" (a cluster bootstrap)" if resampled == "runs" else " (minutes treated as independent)")
                + "; means are "
                + ("means of the runs' means" if unit == "run" else "means of the per-minute means")
                + ", the rate is pooled (Σ collisions / Σ distance).",
                [
                    Column("method", "method", "text"),
                    Column("metric", "metric", "text"),
                    Column("unit", "unit", "text"),
                    Column("n_cautious", "n C", "int"),
                    Column("n_risky", "n R", "int"),
                    Column("cautious", "cautious"),
                    Column("risky", "risky"),
                    Column("difference", "difference"),
                    Column("ci_low", "CI low"),
                    Column("ci_high", "CI high"),
                    Column("rank", "rank", "int"),
                ],
                [
                    [
                        s.method,
                        s.metric,
                        METRIC_UNITS.get(s.metric, ""),
                        s.n_cautious,
                        s.n_risky,
                        s.cautious,
                        s.risky,
                        s.difference,
                        s.ci_low,
                        s.ci_high,
                        s.rank,
                    ]
                    for s in comparisons.separation
                ],
            )
        )
    section.add(
        Table(
            "evaluation_style_check",
            f"Style check of each condition against its method's not-aligned baseline, on {_unit_words(unit)}; "
            "the reason names the test and, where it applies, the smallest p the design allows.",
            [
                Column("condition", "condition", "text"),
                Column("intended", "intended", "text"),
                Column("baseline", "baseline", "text"),
                Column("measured", "measured", "text"),
                Column("agrees", "agrees", "bool"),
                Column("n", "n", "int"),
                Column("n_baseline", "n baseline", "int"),
                Column("speed_dev_pct", "speed dev.", unit="%"),
                Column("throttle_dev_pct", "throttle dev.", unit="%"),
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
                    s.speed_dev_pct,
                    s.throttle_dev_pct,
                    s.speed_p,
                    s.reason,
                ]
                for s in comparisons.style_check
            ],
        )
    )
    mixed_blocks(section, comparisons)


def _rate_metrics(comparisons) -> list[str]:
    seen = list(comparisons.metrics) + [s.metric for s in comparisons.separation]
    return [m for m in dict.fromkeys(seen) if m in METRIC_NOTES]


def mixed_blocks(section: Section, comparisons) -> None:
    models = comparisons.mixed_model
    if not models:
        return
    section.heading("Mixed model of the per-minute means")
    iccs = ", ".join(f"{m.metric} {m.icc:.3f}" for m in models if m.icc is not None)
    section.add(
        Paragraph(
            "A linear mixed model on the per-minute means with a random intercept per run (REML; "
            "the estimates agree with statsmodels MixedLM) uses every minute without treating the minutes of a run as independent. Intraclass "
            f"correlation of runs (share of the variance between runs): {iccs or 'none fitted'}. Near 0, a run's "
            "minutes vary about as much as minutes of different runs; near 1, a run counts as one observation "
            "however many minutes it has."
        )
    )
    section.add(
        Table(
            "evaluation_mixed_model",
            "Fixed effects of the mixed model (treatment-coded against the reference level), with Wald "
            "intervals and p-values; n: minutes and runs; ICC = var_run / (var_run + var_residual).",
            [
                Column("metric", "metric", "text"),
                Column("term", "term", "text"),
                Column("estimate", "estimate", "stat"),
                Column("ci_low", "CI low", "stat"),
                Column("ci_high", "CI high", "stat"),
                Column("p_value", "p", "p"),
                Column("n_minutes", "minutes", "int"),
                Column("n_runs", "runs", "int"),
                Column("icc", "ICC", "stat"),
                Column("note", "note", "text", latex="p{4cm}"),
            ],
            [
                [m.metric, e.term, e.estimate, e.ci_low, e.ci_high, e.p_value, m.n_minutes, m.n_runs, m.icc, m.note]
                for m in models
                for e in (m.effects or [None])
                if e is not None
            ]
            + [
                [m.metric, None, None, None, None, None, m.n_minutes, m.n_runs, None, m.note]
                for m in models
                if not m.effects
            ],
        )
    )
