"""The evaluation section, from the evaluator's ``metrics.json``: collision rate, throttle, brake
and speed per condition over the moving samples, per-minute means, and the comparisons with
p-values and effect sizes."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from mad_data.core.errors import InputError
from mad_data.report.document import (
    Column,
    Figure,
    Formats,
    Paragraph,
    Section,
    Table,
    format_value,
)
from mad_data.report.inputs import Inputs, read_json

METRIC_UNITS = {"speed": "m/s", "throttle": "%", "brake": "%", "collisions_per_km": "1/km"}


def read_metrics(results: Path, inputs: Inputs):
    from mad_data.evaluate.models import EvaluationMetrics

    path = results / "metrics.json"
    data = read_json(path)
    try:
        metrics = EvaluationMetrics.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise InputError(
            path, f"not an evaluation output: {first['msg']}", field=".".join(str(p) for p in first["loc"])
        ) from None
    inputs.note("results", results, path)
    return metrics


def evaluation_section(results: Path, inputs: Inputs, formats: Formats, figures_dir: Path | None, dpi: int) -> Section:
    metrics = read_metrics(results, inputs)
    conditions = metrics.conditions
    section = Section("evaluation", "Evaluation: the agents in CARLA")
    counts = metrics.status_counts
    first = conditions[0] if conditions else None
    definition = (
        "distance counted up to the last collision"
        if first and first.collision_rate == "study"
        else "the whole run's distance"
    )
    text = (
        f"{len(metrics.runs)} runs in {len(conditions)} conditions: {counts.get('ok', 0)} ok, "
        f"{counts.get('partial', 0)} partial, {counts.get('failed', 0)} failed."
    )
    if first:
        text += (
            f" Time base: {'simulator' if first.time_base == 'sim' else 'wall-clock'} time; distance from "
            f"{first.distance_source}; collision rate over the {definition}. Means are over moving samples."
        )
    if metrics.missing_conditions:
        text += f" No runs for: {', '.join(metrics.missing_conditions)}."
    section.add(Paragraph(text))
    section.numbers = {
        "runs": len(metrics.runs),
        "status_counts": dict(counts),
        "missing_conditions": list(metrics.missing_conditions),
        "time_base": first.time_base if first else None,
        "distance_source": first.distance_source if first else None,
        "collision_rate": first.collision_rate if first else None,
    }

    section.add(
        Table(
            "evaluation_collisions",
            f"Collisions per condition, pooled over the scored runs; rate over the {definition}.",
            [
                Column("condition", "condition", "text"),
                Column("n_scored", "runs", "int"),
                Column("distance_km", "distance", unit="km"),
                Column("collisions", "collisions", "int"),
                Column("collisions_per_km", "collisions", unit="1/km", decimals=3),
                Column("collisions_per_km_study", "study rate", unit="1/km", decimals=3),
                Column("collisions_per_km_whole_run", "whole-run rate", unit="1/km", decimals=3),
            ],
            [
                [
                    c.condition,
                    c.n_scored,
                    c.distance_m / 1000.0,
                    c.collisions,
                    c.collisions_per_km,
                    c.collisions_per_km_study,
                    c.collisions_per_km_whole_run,
                ]
                for c in conditions
            ],
        )
    )

    def spread(c, key):
        s = c.across_runs.get(key)
        return s.sd if s else None

    section.add(
        Table(
            "evaluation_means",
            "Throttle, brake and speed per condition over the moving samples (pooled), with the sd "
            "of the per-run means.",
            [
                Column("condition", "condition", "text"),
                Column("moving_samples", "moving samples", "int"),
                Column("mean_throttle_pct", "throttle", unit="%"),
                Column("throttle_sd", "sd", unit="%"),
                Column("mean_brake_pct", "brake", unit="%"),
                Column("brake_sd", "sd", unit="%"),
                Column("mean_speed_mps", "speed", unit="m/s"),
                Column("speed_sd", "sd", unit="m/s"),
            ],
            [
                [
                    c.condition,
                    c.moving_samples,
                    c.mean_throttle_pct,
                    spread(c, "mean_throttle_pct"),
                    c.mean_brake_pct,
                    spread(c, "mean_brake_pct"),
                    c.mean_speed_mps,
                    spread(c, "mean_speed_mps"),
                ]
                for c in conditions
            ],
        )
    )

    section.add(
        Table(
            "evaluation_per_minute",
            "Per-minute means per condition (mean of the runs' per-minute means; moving samples).",
            [
                Column("condition", "condition", "text"),
                Column("minute", "minute", "int"),
                Column("n_runs", "runs", "int"),
                Column("mean_speed_mps", "speed", unit="m/s"),
                Column("mean_throttle_pct", "throttle", unit="%"),
                Column("mean_brake_pct", "brake", unit="%"),
            ],
            [
                [c.condition, m.minute, m.n_runs, m.mean_speed_mps, m.mean_throttle_pct, m.mean_brake_pct]
                for c in conditions
                for m in c.per_minute
            ],
        )
    )

    comparisons = metrics.comparisons
    section.heading("Comparisons of the per-minute means")
    section.add(
        Table(
            "evaluation_kruskal_wallis",
            "Kruskal–Wallis test across the conditions, on per-minute means.",
            [
                Column("metric", "metric", "text"),
                Column("n", "minutes", "int"),
                Column("statistic", "H", "stat"),
                Column("p_value", "p", "p"),
                Column("note", "note", "text"),
            ],
            [[k.metric, sum(k.n.values()), k.statistic, k.p_value, k.note] for k in comparisons.kruskal_wallis],
        )
    )
    section.add(
        Table(
            "evaluation_pairwise",
            "Pairwise two-sided Mann–Whitney U on per-minute means; Holm-adjusted per metric; "
            "effect size Cliff's δ = P(a > b) − P(a < b).",
            [
                Column("metric", "metric", "text"),
                Column("unit", "unit", "text"),
                Column("a", "a", "text"),
                Column("b", "b", "text"),
                Column("n_a", "n a", "int"),
                Column("n_b", "n b", "int"),
                Column("median_a", "median a"),
                Column("median_b", "median b"),
                Column("u_statistic", "U", "stat", decimals=1),
                Column("p_value", "p", "p"),
                Column("p_holm", "p (Holm)", "p"),
                Column("cliffs_delta", "Cliff's δ", "stat"),
                Column("significant", "significant", "bool"),
            ],
            [
                [
                    p.metric,
                    METRIC_UNITS.get(p.metric, ""),
                    p.a,
                    p.b,
                    p.n_a,
                    p.n_b,
                    p.median_a,
                    p.median_b,
                    p.u_statistic,
                    p.p_value,
                    p.p_holm,
                    p.cliffs_delta,
                    p.significant,
                ]
                for p in comparisons.pairwise
            ],
        )
    )
    if comparisons.separation:
        level = comparisons.separation[0].confidence
        section.add(
            Table(
                "evaluation_separation",
                f"Separation of the styles per method: risky − cautious, with a "
                f"{format_value(level * 100, 'float', formats, 0)} % percentile bootstrap interval.",
                [
                    Column("method", "method", "text"),
                    Column("metric", "metric", "text"),
                    Column("unit", "unit", "text"),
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
            "Style check of each condition against its method's not-aligned baseline.",
            [
                Column("condition", "condition", "text"),
                Column("intended", "intended", "text"),
                Column("baseline", "baseline", "text"),
                Column("measured", "measured", "text"),
                Column("agrees", "agrees", "bool"),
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
                    s.speed_dev_pct,
                    s.throttle_dev_pct,
                    s.speed_p,
                    s.reason,
                ]
                for s in comparisons.style_check
            ],
        )
    )
    if figures_dir is not None:
        from mad_data.evaluate.figures import write_figures
        from mad_data.evaluate.options import EvaluateSection

        try:
            options = EvaluateSection.model_validate(metrics.provenance.config)
        except ValidationError:
            options = EvaluateSection()
            section.add(
                Paragraph(
                    "The options recorded in metrics.json are not this version's; the figures use "
                    "the defaults for their labels."
                )
            )
        data = metrics.model_dump(mode="json")
        write_figures(figures_dir, data["runs"], data["conditions"], options)
        section.add(Figure("collision_rate", "Collisions per km per condition, pooled over runs (dots: runs)."))
        section.add(
            Figure(
                "pedals_speed",
                "Mean throttle (%), brake (%) and speed (m/s) per condition over moving "
                "samples; error bars ± sd across runs.",
            )
        )
        section.add(Figure("per_minute_speed", "Per-minute mean speed (m/s) per condition, simulator minutes."))
    return section
