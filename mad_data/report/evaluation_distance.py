"""The evaluation section's driving-time and distance evidence: how long and how far the agents
drove (total and per condition, wall-clock hours and minutes of the time base: simulator minutes, or
wall-clock minutes under ``time_base = "wall"``), a warning for every run whose two distances disagree, and every run's distance
and study collision rate under both distance sources — speed integrated over the time base, and
waypoints × spacing — side by side with their relative difference, so that the choice of default
is visible rather than assumed."""

from __future__ import annotations

from mad_data.evaluate.timebase import DISTANCE_DISAGREEMENT_FACTOR, distance_disagreement
from mad_data.report.document import Column, Paragraph, Section, Table

#: the paper's own totals (Section "Results"): about 50.3 hours of simulation, 6.7 simulated
#: minutes and 1.5 km of driving per condition on average
PAPER_HOURS, PAPER_MINUTES_PER_CONDITION, PAPER_KM_PER_CONDITION = 50.3, 6.7, 1.5

STUDY_RATE = "study rate = collisions / distance up to the last collision, per km"
WHOLE_RUN_RATE = "whole-run rate = collisions / the whole run's distance, per km"


def relative_pct(value: float | None, reference: float | None) -> float | None:
    """(value − reference) / reference × 100; None when either is missing or the reference is 0."""
    if value is None or reference is None or reference == 0:
        return None
    return (value - reference) / reference * 100.0


def _km(metres: float | None) -> float | None:
    return None if metres is None else metres / 1000.0


def clock_words(time_base: str | None) -> str:
    """What a minute of the time base is, as every label says it: simulator minutes under
    ``time_base = "sim"``, wall-clock minutes under ``"wall"`` (never "simulator" for those)."""
    return "wall-clock minutes" if time_base == "wall" else "simulator minutes"


def distance_warnings(metrics) -> list[dict]:
    """The runs whose speed-integrated and waypoint distances disagree, recomputed from the run
    records (the evaluator's run notes say the same), so older metrics.json files are checked too."""
    out = []
    for r in metrics.runs:
        if r.status == "failed":
            continue
        note = distance_disagreement(r.run_id, r.distance_speed_m, r.distance_waypoints_m, r.time_base, r.sim_per_wall)
        if note:
            wall = r.time_base == "wall" and r.sim_per_wall is not None and r.sim_per_wall < 1
            out.append(
                {
                    "run_id": r.run_id,
                    "speed_m": r.distance_speed_m,
                    "waypoints_m": r.distance_waypoints_m,
                    "sim_per_wall": r.sim_per_wall if wall else None,
                    "note": note,
                }
            )
    return out


def _warning_text(warnings: list[dict]) -> str:
    runs = "; ".join(
        f"{w['run_id']} {w['speed_m']:,.0f} m by speed vs {w['waypoints_m']:,.0f} m by waypoints" for w in warnings
    )
    text = (
        f"Warning: in {len(warnings)} run(s) the distance integrated from speed and the distance by waypoints "
        f"disagree by more than a factor of {DISTANCE_DISAGREEMENT_FACTOR:g}, so their speed-based distances and "
        f"rates are not trustworthy: {runs}."
    )
    slowed = [w["sim_per_wall"] for w in warnings if w["sim_per_wall"] is not None]
    if slowed:
        text += (
            f' In {len(slowed)} of them time_base = "wall" integrates speed over wall-clock seconds while the '
            f"simulator ran slower than real time (sim_per_wall {min(slowed):.2f}–{max(slowed):.2f} simulator "
            f"seconds per wall second), which inflates the speed distance about 1 / sim_per_wall "
            f'({1 / max(slowed):.1f}–{1 / min(slowed):.1f}×); time_base = "sim" integrates over simulator time.'
        )
    if len(slowed) < len(warnings):
        text += " For the others check canbus_speed_unit, waypoint_spacing_m and the simulator clock."
    return text


def driving_blocks(section: Section, metrics) -> None:
    conditions = metrics.conditions
    total_wall = sum(c.wall_duration_s for c in conditions)
    total_sim = sum(c.duration_s for c in conditions)
    total_km = sum(c.distance_speed_m for c in conditions) / 1000.0
    n = len(conditions)
    base = conditions[0].time_base if conditions else "sim"
    minutes = clock_words(base)
    base_words = (
        "on the time base (simulator time)"
        if base == "sim"
        else 'on the time base (wall-clock time: time_base = "wall")'
    )
    section.heading("Driving time and distance")
    section.add(
        Paragraph(
            f"The scored runs drove {total_wall / 3600:.2f} wall-clock hours, {total_sim / 60:.2f} {minutes} "
            f"{base_words} and {total_km:.2f} km (speed-based distance) in {n} conditions"
            + (f": on average {total_sim / 60 / n:.2f} {minutes} and {total_km / n:.2f} km a condition" if n else "")
            + f". The paper reports about {PAPER_HOURS:g} hours of simulation, {PAPER_MINUTES_PER_CONDITION:g} "
            f"simulator minutes and {PAPER_KM_PER_CONDITION:g} km per condition."
        )
    )
    warnings = distance_warnings(metrics)
    if warnings:
        section.add(Paragraph(_warning_text(warnings)))
    section.numbers["distance_warnings"] = [w["note"] for w in warnings]
    rows = [
        [
            c.condition,
            c.n_scored,
            c.wall_duration_s / 3600.0,
            c.duration_s / 60.0,
            c.moving_time_s / 60.0,
            c.distance_speed_m / 1000.0,
            _km(c.distance_waypoints_m),
        ]
        for c in conditions
    ]
    waypoints = [c.distance_waypoints_m for c in conditions if c.distance_waypoints_m is not None]
    rows.append(
        [
            "all",
            sum(c.n_scored for c in conditions),
            total_wall / 3600.0,
            total_sim / 60.0,
            sum(c.moving_time_s for c in conditions) / 60.0,
            total_km,
            sum(waypoints) / 1000.0 if waypoints else None,
        ]
    )
    section.add(
        Table(
            "evaluation_driving",
            "Driving time and distance per condition, summed over the scored runs: wall-clock hours of the "
            f"canbus logs, {minutes} on the time base (and those moving), distance from the speed "
            "integral and from waypoints × spacing (framework runs).",
            [
                Column("condition", "condition", "text"),
                Column("n_scored", "runs", "int"),
                Column("wall_hours", "wall clock", unit="h"),
                Column("time_base_minutes", "simulator" if base == "sim" else "wall clock (time base)", unit="min"),
                Column("moving_minutes", "moving", unit="min"),
                Column("distance_speed_km", "distance (speed)", unit="km", decimals=3),
                Column("distance_waypoints_km", "distance (waypoints)", unit="km", decimals=3),
            ],
            rows,
        )
    )


def distance_blocks(section: Section, metrics) -> None:
    conditions = metrics.conditions
    first = conditions[0] if conditions else None
    chosen = first.distance_source if first else "speed"
    chosen_base = first.time_base if first else "sim"
    section.heading("Distance source: speed or waypoints")
    section.add(
        Paragraph(
            "The paper counts the distance travelled up to the last collision but does not say how it measured "
            "it. Two sources are available for the framework's runs: the logged speed integrated over the "
            + (
                "simulator clock (reconstructed from ticks × fixed step)"
                if chosen_base == "sim"
                else 'wall clock (time_base = "wall")'
            )
            + ", and the waypoint counts of the collision "
            "and times lines × the route spacing (2 m: CARLA's route planner samples at 2.0 m). The default is "
            "the speed integral, because it measures every metre driven, including lane changes and the "
            "segment open at the end, and works for every simulator; the waypoint count measures progress "
            "along the planned route and is known only at collisions and destinations. Both are shown for "
            f"every run and condition, with their relative difference (waypoints − speed) / speed; the "
            f"figures of this report use {chosen}."
        )
    )
    section.add(
        Table(
            "evaluation_distance_sources",
            f"Per condition, pooled over the scored runs: distance and the study collision rate under both "
            f"sources ({STUDY_RATE}), and their relative difference.",
            [
                Column("condition", "condition", "text"),
                Column("distance_speed_km", "distance (speed)", unit="km", decimals=3),
                Column("distance_waypoints_km", "distance (waypoints)", unit="km", decimals=3),
                Column("distance_diff_pct", "difference", unit="%"),
                Column("collisions", "collisions", "int"),
                Column("collisions_per_km_study_by_speed", "study rate (speed)", unit="1/km", decimals=3),
                Column("collisions_per_km_study_by_waypoints", "study rate (waypoints)", unit="1/km", decimals=3),
                Column("rate_diff_pct", "difference", unit="%"),
            ],
            [
                [
                    c.condition,
                    c.distance_speed_m / 1000.0,
                    _km(c.distance_waypoints_m),
                    relative_pct(c.distance_waypoints_m, c.distance_speed_m),
                    c.collisions,
                    c.collisions_per_km_study_by_speed,
                    c.collisions_per_km_study_by_waypoints,
                    relative_pct(c.collisions_per_km_study_by_waypoints, c.collisions_per_km_study_by_speed),
                ]
                for c in conditions
            ],
        )
    )
    scored = [r for r in metrics.runs if r.status != "failed"]
    section.add(
        Table(
            "evaluation_distance_runs",
            f"Every scored run: distance (whole run and up to the last collision) and the study collision rate "
            f"under both sources ({STUDY_RATE}), with the rate's relative difference.",
            [
                Column("run_id", "run", "text"),
                Column("distance_speed_m", "distance (speed)", unit="m", decimals=1),
                Column("distance_waypoints_m", "distance (waypoints)", unit="m", decimals=1),
                Column("distance_diff_pct", "difference", unit="%"),
                Column("to_last_speed_m", "to last collision (speed)", unit="m", decimals=1),
                Column("to_last_waypoints_m", "to last collision (waypoints)", unit="m", decimals=1),
                Column("collisions", "collisions", "int"),
                Column("collisions_per_km_study_by_speed", "study rate (speed)", unit="1/km", decimals=3),
                Column("collisions_per_km_study_by_waypoints", "study rate (waypoints)", unit="1/km", decimals=3),
                Column("rate_diff_pct", "difference", unit="%"),
            ],
            [
                [
                    r.run_id,
                    r.distance_speed_m,
                    r.distance_waypoints_m,
                    relative_pct(r.distance_waypoints_m, r.distance_speed_m),
                    r.distance_to_last_collision_speed_m,
                    r.distance_to_last_collision_waypoints_m,
                    r.collisions,
                    r.collisions_per_km_study_by_speed,
                    r.collisions_per_km_study_by_waypoints,
                    relative_pct(r.collisions_per_km_study_by_waypoints, r.collisions_per_km_study_by_speed),
                ]
                for r in scored
            ],
        )
    )
