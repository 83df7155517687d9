"""The evaluation section's comparisons between conditions, at the unit the evaluator used (one
value per run by default), with what the design can reach — the planned contrasts of the paper's
claim first (:mod:`mad_data.report.evaluation_contrasts`), the all-pairs tests as secondary; and
the mixed model on the per-minute means with the intraclass correlation of runs."""

from __future__ import annotations

from mad_data.report.document import Column, Formats, Paragraph, Section, Table, format_value
from mad_data.report.estimands import RUN_MEANS
from mad_data.report.evaluation_contrasts import contrast_blocks, style_check_block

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
    contrast_blocks(section, comparisons, formats)  # the primary family first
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
        section.add(
            Table(
                "evaluation_separation",
                f"Separation of the styles per method: risky − cautious, with a "
                f"{format_value(level * 100, 'float', formats, 0)} % interval whose coverage is measured at 2–30 "
                f"{unit}s a side (benchmarks/interval_coverage.py): Welch t for the means, ratio-t (linearised ratio "
                "variances, Welch df) for the collision rate, and no interval, with the reason, where no method covers; means "
                "are "
                + ("means of the runs' means" if unit == "run" else "means of the per-minute means")
                + ", the rate is pooled (Σ collisions / Σ distance). The rank orders the point estimates "
                "(1: largest |difference|); it is not a test of one method separating more than another.",
                [
                    Column("method", "method", "text"),
                    Column("metric", "metric", "text"),
                    Column("unit", "unit", "text"),
                    Column("estimand", "estimand", "text"),
                    Column("n_cautious", "n C", "int"),
                    Column("n_risky", "n R", "int"),
                    Column("cautious", "cautious"),
                    Column("risky", "risky"),
                    Column("difference", "difference"),
                    Column("ci_low", "CI low"),
                    Column("ci_high", "CI high"),
                    Column("interval_method", "interval", "text"),
                    Column("df", "df"),
                    Column("rank", "rank (estimate)", "int"),
                    Column("interval_note", "no interval because", "text"),
                ],
                [
                    [
                        s.method,
                        s.metric,
                        METRIC_UNITS.get(s.metric, ""),
                        _estimand(s.metric, unit),
                        s.n_cautious,
                        s.n_risky,
                        s.cautious,
                        s.risky,
                        s.difference,
                        s.ci_low,
                        s.ci_high,
                        s.interval_method,
                        s.df,
                        s.rank,
                        s.interval_note,
                    ]
                    for s in comparisons.separation
                ],
            )
        )
    style_check_block(section, comparisons, _unit_words(unit))
    mixed_blocks(section, comparisons, alpha)


def _estimand(metric: str, unit: str) -> str:
    """What the separation's cautious and risky values are (:mod:`mad_data.report.estimands`)."""
    if metric.startswith("collisions_per_km"):
        return "pooled: Σ collisions / Σ distance"
    return RUN_MEANS if unit == "run" else "mean of per-minute means"


def _rate_metrics(comparisons) -> list[str]:
    seen = list(comparisons.metrics) + [s.metric for s in comparisons.separation]
    return [m for m in dict.fromkeys(seen) if m in METRIC_NOTES]


def mixed_blocks(section: Section, comparisons, alpha: float) -> None:
    models = comparisons.mixed_model
    if not models:
        return
    section.heading("Mixed model of the per-minute means")
    iccs = ", ".join(f"{m.metric} {m.icc:.3f}" for m in models if m.icc is not None)
    fitted = [m for m in models if m.effects]
    dfs = sorted({e.df for m in fitted for e in m.effects})
    df_words = ", ".join(f"{d:g}" for d in dfs) or "none"
    contrasts = [e for m in fitted for e in m.effects if e.p_holm is not None]
    below = sum(e.p_holm < alpha for e in contrasts)
    section.add(
        Paragraph(
            "A linear mixed model on the per-minute means with a random intercept per run (REML; "
            "the estimates agree with statsmodels MixedLM) uses every minute without treating the minutes of a run "
            "as independent. Intraclass correlation of runs (share of the variance between runs): "
            f"{iccs or 'none fitted'}. Every fixed effect is constant within a run, so its evidence comes from "
            "the runs: each is tested with t on the between-within degrees of freedom, runs − fixed effects "
            f"({df_words}), the df of the same contrast in an analysis of the run means — not the normal z, which "
            "would count the minutes as independent. The p-values are Holm-adjusted over each metric's contrasts "
            f"(every term but the intercept): {below} of {len(contrasts)} contrasts have Holm p < {alpha:g}."
        )
    )
    for m in models:
        if m.boundary:
            section.add(
                Paragraph(
                    f"{m.metric}: the run variance is estimated at its boundary (0, ICC 0), so the model cannot say "
                    "whether the minutes cluster by run: with few runs a condition an estimate of 0 is common "
                    "whatever the true clustering. The standard errors are those of the minutes pooled, and the "
                    f"inference falls back on the between-run df ({min(e.df for e in m.effects):g})."
                )
            )
    section.add(
        Table(
            "evaluation_mixed_model",
            "Fixed effects of the mixed model (treatment-coded against the reference level), with t intervals "
            "on the between-within df; p: two-sided from t with that df; Holm p over the metric's contrasts (none "
            "for the intercept); n: minutes and runs; ICC = var_run / (var_run + var_residual); boundary: var_run "
            "estimated at 0.",
            [
                Column("metric", "metric", "text"),
                Column("term", "term", "text"),
                Column("estimate", "estimate", "stat"),
                Column("ci_low", "CI low", "stat"),
                Column("ci_high", "CI high", "stat"),
                Column("t", "t", "stat"),
                Column("df", "df", "stat", decimals=0),
                Column("p_value", "p", "p"),
                Column("p_holm", "Holm p", "p"),
                Column("n_minutes", "minutes", "int"),
                Column("n_runs", "runs", "int"),
                Column("icc", "ICC", "stat"),
                Column("boundary", "boundary", "bool"),
                Column("note", "note", "text", latex="p{4cm}"),
            ],
            [
                [
                    m.metric,
                    e.term,
                    e.estimate,
                    e.ci_low,
                    e.ci_high,
                    e.t,
                    e.df,
                    e.p_value,
                    e.p_holm,
                    m.n_minutes,
                    m.n_runs,
                    m.icc,
                    m.boundary,
                    m.note,
                ]
                for m in models
                for e in m.effects
            ]
            + [
                [m.metric, None, None, None, None, None, None, None, None, m.n_minutes, m.n_runs, None, None, m.note]
                for m in models
                if not m.effects
            ],
        )
    )
