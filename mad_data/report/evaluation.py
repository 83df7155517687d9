"""The evaluation section, from the evaluator's ``metrics.json``: driving time and distance, the
collision rates (each under its own name and definition) and the distance evidence behind them
(:mod:`mad_data.report.evaluation_distance`), throttle, brake and speed per condition over the
moving samples, per-minute means, the comparisons at the evaluator's unit of analysis and the
mixed model (:mod:`mad_data.report.evaluation_comparisons`), and the figures, the coach loop's
included."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from mad_data.core.catalog import Results
from mad_data.core.errors import InputError
from mad_data.evaluate import registry
from mad_data.report import estimands as est
from mad_data.report.document import (
    Column,
    Figure,
    Formats,
    Paragraph,
    Section,
    Table,
)
from mad_data.report.evaluation_comparisons import comparison_blocks
from mad_data.report.evaluation_distance import (
    STUDY_RATE,
    WHOLE_RUN_RATE,
    clock_words,
    distance_blocks,
    driving_blocks,
)
from mad_data.report.inputs import Inputs, read_json


def read_metrics(results: Path, inputs: Inputs):
    from mad_data.evaluate.models import records

    path = Results(results).metrics_json
    data = read_json(path)
    try:
        metrics = records().evaluation.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise InputError(
            path, f"not an evaluation output: {first['msg']}", field=".".join(str(p) for p in first["loc"])
        ) from None
    inputs.note("results", results, path)
    return metrics


def metric_columns(metric: registry.Metric) -> list[Column]:
    """A registered metric's columns in the means table: its pooled value, the sd of its run
    values (with ``spread``), and a km/h copy (``shown.kmh``)."""
    label = est.label(metric.shown.channel, metric.pooling.label)
    columns = [Column(metric.name, label, unit=metric.unit)]
    if metric.spread:
        columns.append(Column(f"{metric.shown.channel}_sd", est.SD_RUN_MEANS, unit=metric.unit))
    if metric.shown.kmh:
        columns.append(Column(f"{metric.name.removesuffix('_mps')}_kmh", label, unit="km/h"))
    return columns


def metric_values(condition, metric: registry.Metric) -> list:
    """A condition's cells under :func:`metric_columns`."""
    value = getattr(condition, metric.name)
    values = [value]
    if metric.spread:
        spread = condition.across_runs.get(metric.name)
        values.append(spread.sd if spread else None)
    if metric.shown.kmh:
        values.append(est.kmh(value))
    return values


def field_column(column: registry.Reported) -> Column:
    """A report column a registry field declares (:class:`mad_data.evaluate.registry.Reported`)."""
    return Column(column.key, column.header, column.kind, unit=column.unit, decimals=column.decimals)


_INTERVAL_UNITS = {"speed": "m/s", "throttle": "%", "brake": "%", "collisions_per_km_study": "1/km"}


def _interval_block(section: Section, conditions) -> None:
    """Per condition and metric, the estimate with its measured-coverage interval, or the
    reason there is none (mad_data.intervals, mad_data.rate_intervals)."""
    rows = [(c, metric, i) for c in conditions for metric, i in c.intervals.items()]
    if not rows:
        return
    level = rows[0][2].confidence * 100
    section.add(
        Table(
            "evaluation_condition_intervals",
            f"Per condition, {level:g} % intervals whose coverage is measured at 2–30 runs in "
            "benchmarks/interval_coverage.py: speed, throttle and brake as the mean of the runs' means (a t "
            "interval, df = runs − 1); the study collision rate pooled (Σ collisions / Σ distances) with the "
            "quasi-Poisson score interval (df = runs − 1), and none, with the reason, below 2 runs.",
            [
                Column("condition", "condition", "text"),
                Column("metric", "metric", "text"),
                Column("unit", "unit", "text"),
                Column("n", "runs", "int"),
                Column("estimate", "estimate"),
                Column("ci_low", "CI low"),
                Column("ci_high", "CI high"),
                Column("interval_method", "interval", "text"),
                Column("df", "df"),
                Column("interval_note", "no interval because", "text"),
            ],
            [
                [
                    c.condition,
                    metric,
                    _INTERVAL_UNITS.get(metric, ""),
                    i.n,
                    i.estimate,
                    i.ci_low,
                    i.ci_high,
                    i.interval_method,
                    i.df,
                    i.interval_note,
                ]
                for c, metric, i in rows
            ],
        )
    )


def evaluation_section(results: Path, inputs: Inputs, formats: Formats, figures_dir: Path | None, dpi: int) -> Section:
    metrics = read_metrics(results, inputs)
    conditions = metrics.conditions
    section = Section("evaluation", "Evaluation: the agents in CARLA")
    counts = metrics.status_counts
    first = conditions[0] if conditions else None
    text = (
        f"{len(metrics.runs)} runs in {len(conditions)} conditions: {counts.get('ok', 0)} ok, "
        f"{counts.get('partial', 0)} partial, {counts.get('failed', 0)} failed."
    )
    if first:
        text += (
            f" Time base: {'simulator' if first.time_base == 'sim' else 'wall-clock'} time; distance from "
            f"{first.distance_source}. Collision rates, each under its own name: collisions_per_km_study "
            f"({STUDY_RATE}, the paper's definition) and collisions_per_km_whole_run ({WHOLE_RUN_RATE}); "
            f"the collision figure shows collisions_per_km_{first.collision_rate}. Means are over moving samples."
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

    driving_blocks(section, metrics)
    collision_columns = registry.reported("evaluation_collisions")
    section.heading("Collisions")
    section.add(
        Table(
            "evaluation_collisions",
            f"Collisions per condition, pooled over the scored runs (Σ collisions / Σ distances): "
            f"collisions_per_km_study, {STUDY_RATE}; collisions_per_km_whole_run, {WHOLE_RUN_RATE}; "
            "distance by the chosen source; the study rate also per metre, the unit of the paper's figure "
            "(collisions per meter).",
            [
                Column("condition", "condition", "text"),
                Column("n_scored", "runs", "int"),
                *(field_column(column) for _, column in collision_columns),
            ],
            [
                [c.condition, c.n_scored, *(column.cell(getattr(c, f.name)) for f, column in collision_columns)]
                for c in conditions
            ],
        )
    )
    distance_blocks(section, metrics)
    _interval_block(section, conditions)

    shown = registry.shown()

    section.heading("Throttle, brake, speed and the coach loop")
    section.add(
        Table(
            "evaluation_means",
            f"Throttle, brake and speed per condition, each {est.POOLED} of the condition's runs (every moving "
            f"sample weighs the same; the comparisons below use the {est.RUN_MEANS}, where every run weighs the "
            f"same), with the {est.SD_RUN_MEANS}; speed also in km/h, the paper's unit.",
            [
                Column("condition", "condition", "text"),
                Column("moving_samples", "moving samples", "int"),
                *(column for metric in shown for column in metric_columns(metric)),
            ],
            [
                [c.condition, c.moving_samples, *(v for metric in shown for v in metric_values(c, metric))]
                for c in conditions
            ],
        )
    )

    section.add(
        Table(
            "evaluation_per_minute",
            f"Per-minute means per condition, in {clock_words(first.time_base if first else None)} of the time base: "
            f"the {est.MINUTE_RUN_MEANS} (moving samples); speed also in km/h, the paper's unit.",
            [
                Column("condition", "condition", "text"),
                Column("minute", "minute", "int"),
                Column("n_runs", "runs", "int"),
                Column("mean_speed_mps", est.label("speed", est.MINUTE_RUN_MEANS), unit="m/s"),
                Column("mean_speed_kmh", est.label("speed", est.MINUTE_RUN_MEANS), unit="km/h"),
                Column("mean_throttle_pct", est.label("throttle", est.MINUTE_RUN_MEANS), unit="%"),
                Column("mean_brake_pct", est.label("brake", est.MINUTE_RUN_MEANS), unit="%"),
            ],
            [
                [
                    c.condition,
                    m.minute,
                    m.n_runs,
                    m.mean_speed_mps,
                    est.kmh(m.mean_speed_mps),
                    m.mean_throttle_pct,
                    m.mean_brake_pct,
                ]
                for c in conditions
                for m in c.per_minute
            ],
        )
    )

    coach = [c for c in conditions if c.gpt is not None]
    if coach:
        section.add(
            Table(
                "evaluation_coach",
                "The coach loop per condition, from the gpt logs: the driver's and the coach's answers, the "
                "coach's good/bad judgements, and the integrated guideline's length (characters) in the first "
                "and last coach answer (runs' series in the guideline_growth figure).",
                [
                    Column("condition", "condition", "text"),
                    Column("driver_answers", "driver answers", "int"),
                    Column("coach_answers", "coach answers", "int"),
                    Column("coach_good", "good", "int"),
                    Column("coach_bad", "bad", "int"),
                    Column("coach_good_pct", "good share", unit="%"),
                    Column("guideline_chars_first", "guideline first", "int"),
                    Column("guideline_chars_last", "guideline last", "int"),
                    Column("parse_failed", "not JSON", "int"),
                ],
                [
                    [
                        c.condition,
                        c.gpt.driver_answers,
                        c.gpt.coach_answers,
                        c.gpt.coach_good,
                        c.gpt.coach_bad,
                        c.gpt.coach_good_pct,
                        c.gpt.guideline_chars_first,
                        c.gpt.guideline_chars_last,
                        c.gpt.parse_failed,
                    ]
                    for c in coach
                ],
            )
        )
    comparison_blocks(section, metrics.comparisons, formats, metrics.provenance.config.get("alpha", 0.05))
    if figures_dir is not None:
        from mad_data.core.options.evaluate import EvaluateSection
        from mad_data.evaluate.figures import write_figures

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
        rate = f"collisions_per_km_{options.collision_rate}"
        definition = STUDY_RATE if options.collision_rate == "study" else WHOLE_RUN_RATE
        section.add(Figure("collision_rate", f"{rate} per condition ({definition}), pooled over runs (dots: runs)."))
        section.add(
            Figure(
                "pedals_speed",
                f"Mean throttle (%), brake (%) and speed (m/s) per condition, {est.POOLED}; error bars ± the "
                f"{est.SD_RUN_MEANS}.",
            )
        )
        for channel, unit in (("speed", "m/s"), ("throttle", "%"), ("brake", "%")):
            section.add(
                Figure(
                    f"per_minute_{channel}",
                    f"Per-minute mean {channel} ({unit}) per condition over moving samples, "
                    f"{clock_words(options.time_base)}; the {est.MINUTE_RUN_MEANS}.",
                )
            )
        section.add(
            Figure(
                "coach_judgements",
                "The coach's good/bad judgements per condition (feedback and multi-alignment), from the gpt logs.",
            )
        )
        section.add(
            Figure(
                "guideline_growth",
                "Length of the coach's integrated guideline over its answers, one line per run.",
            )
        )
        section.add(Figure("driver_actions", "The driver's action distribution per condition (% of driver answers)."))
    return section
