"""The one pass over a run's collisions and distance curves: the fields of the registry's
``collisions_and_distances`` entry (:data:`mad_data.evaluate.registry.MULTI_METRICS`), with the
problems and notes it finds. It leaves on the :class:`~mad_data.evaluate.registry.RunPass` the
cumulative distance by ``distance_source`` and the counted collisions, which the run's steps,
minutes and collisions tables take (:mod:`mad_data.evaluate.score`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np

from mad_data.evaluate import metrics as m

if TYPE_CHECKING:
    from mad_data.core.options.evaluate import EvaluateSection
    from mad_data.evaluate.runpass import RunPass
    from mad_data.evaluate.timebase import Collision, RunData

TIME_TOLERANCE_S = 1e-6


def collisions_and_distances(run: RunPass) -> dict[str, float | int | None]:
    """Every distance, the collision counts and the collision rates of one run."""
    from mad_data.evaluate.timebase import distance_disagreement  # pandas: not when the registry is imported

    spec, options, data, problems, notes = run.spec, run.options, run.data, run.problems, run.notes
    out: dict[str, float | int | None] = dict.fromkeys(
        (
            "distance_m",
            "distance_speed_m",
            "distance_waypoints_m",
            "distance_odometer_m",
            "distance_xy_m",
            "distance_to_last_collision_m",
            "distance_to_last_collision_speed_m",
            "distance_to_last_collision_waypoints_m",
            "collisions_logged",
            "collisions",
            "collisions_per_km_study_by_speed",
            "collisions_per_km_study_by_waypoints",
        )
    )
    t = data.t
    collisions = data.collisions
    count: int | None = None
    if collisions is not None:
        _dedup(collisions, options, spec.kind == "generic", notes)
        count = sum(c.counted for c in collisions)
        out["collisions_logged"], out["collisions"] = len(collisions), count
    curves = _distance_curves(options, data, run.samples.speed_mps, problems, out)
    counted = [c for c in collisions or [] if c.counted]
    cumulative, to_last = _chosen_distance(spec, options, t, curves, counted, problems, notes, out)
    if collisions is not None and counted and to_last is None and out["distance_m"] is not None:
        problems.add(spec.source, None, "collision-position", "the last collision has no position on the time base")
    out["distance_to_last_collision_m"] = to_last if counted else None
    out.update(m.collision_rates(count, to_last, out["distance_m"], options.rate_when_no_collisions))
    _study_rate_by_source(options, t, curves["speed"], counted, count, out)
    disagreement = distance_disagreement(
        spec.run_id,
        out["distance_speed_m"],
        out["distance_waypoints_m"],
        options.time_base,
        run.record.get("sim_per_wall"),
    )
    if disagreement:
        notes.append(disagreement)
    run.cumulative, run.counted = cumulative, counted
    return out


def _dedup(collisions: list[Collision], options: EvaluateSection, generic_run: bool, notes: list[str]) -> None:
    if options.collision_dedup == "logger":
        if generic_run:
            if collisions:
                notes.append(
                    'collision_dedup = "logger" needs run numbers and waypoints; generic events are all counted'
                )
            return
        previous = None
        for c in collisions:  # the logger compares with the line written before, counted or not
            key = (c.segment, c.segment_waypoints)
            c.counted = key != previous
            previous = key
    elif options.collision_dedup == "window":
        last = None
        for c in sorted(collisions, key=lambda c: (math.inf if c.t_s is None else c.t_s, c.line)):
            if c.t_s is None:
                continue
            if last is not None and c.t_s - last <= options.collision_window_s:
                c.counted = False
            else:
                last = c.t_s


def _study_rate_by_source(options, t, speed_cum, counted: list[Collision], count: int | None, out) -> None:
    """The study rate under each distance source the run has, whatever ``distance_source`` is:
    speed integrated up to the last collision's time, and waypoints × spacing up to its waypoint
    count (framework runs), so a reader sees how much the choice matters."""
    if count is None:
        return
    by_time = [c.t_s for c in counted if c.t_s is not None]
    if speed_cum is not None and t is not None and len(by_time) == len(counted):
        last_t = max(by_time) if by_time else None
        to_last = float(m.distance_at([last_t], t, speed_cum)[0]) if last_t is not None else None
        out["distance_to_last_collision_speed_m"] = to_last
        rates = m.collision_rates(count, to_last, out["distance_speed_m"], options.rate_when_no_collisions)
        out["collisions_per_km_study_by_speed"] = rates["collisions_per_km_study"]
    if out["distance_waypoints_m"] is not None:
        # a framework run's collisions all have their waypoint count (timebase.read_framework_run)
        to_last = max(cast(int, c.waypoints) for c in counted) * options.waypoint_spacing_m if counted else None
        out["distance_to_last_collision_waypoints_m"] = to_last
        rates = m.collision_rates(count, to_last, out["distance_waypoints_m"], options.rate_when_no_collisions)
        out["collisions_per_km_study_by_waypoints"] = rates["collisions_per_km_study"]


def _distance_curves(options, data: RunData, speed, problems, out) -> dict:
    """The cumulative distance along the samples by each source the run has (``speed``,
    ``odometer``, ``xy``; None where it has not), and every distance into ``out``."""
    t, speed_cum = data.t, None
    if t is not None:
        speed_cum = m.cumulative_distance(t, speed, options.integration)
        out["distance_speed_m"] = float(speed_cum[-1])
        for c in data.collisions or []:
            if c.counted and c.t_s is not None and c.t_s > t[-1] + TIME_TOLERANCE_S:
                problems.add(
                    c.file,
                    c.line,
                    "after-end",
                    f"collision at t = {c.t_s:.3f} s, after the last sample "
                    f"(t = {t[-1]:.3f} s): its distance is the run's last",
                )
    odo_cum = xy_cum = None
    samples = data.samples
    if data.has_odometer:
        odo = samples["odometer_m"].to_numpy(dtype=np.float64)
        odo_cum = odo - odo[0]
        out["distance_odometer_m"] = float(odo_cum[-1])
    if data.has_xy:
        xy_cum = m.path_length(samples["x_m"].to_numpy(dtype=np.float64), samples["y_m"].to_numpy(dtype=np.float64))
        out["distance_xy_m"] = float(xy_cum[-1])
    if data.waypoints_whole is not None:
        out["distance_waypoints_m"] = data.waypoints_whole * options.waypoint_spacing_m
    return {"speed": speed_cum, "odometer": odo_cum, "xy": xy_cum}


def _chosen_distance(spec, options, t, curves: dict, counted: list[Collision], problems, notes, out):
    """``(cumulative distance along the samples, distance to the last counted collision)`` by
    ``distance_source``; the run's distance into ``out``."""
    source = options.distance_source
    last = max(counted, key=lambda c: (math.inf if c.t_s is None else c.t_s, c.waypoints or 0)) if counted else None
    to_last = None
    if source == "waypoints":
        if spec.kind != "framework":
            problems.add(
                spec.source, None, "distance-source", 'distance_source = "waypoints" needs the framework\'s logs'
            )
            return curves["speed"], None
        out["distance_m"] = out["distance_waypoints_m"]
        if out["distance_m"] is not None and t is not None:
            notes.append("waypoint distance counts the segment open at the end up to its last collision")
        if last is not None:
            to_last = last.waypoints * options.waypoint_spacing_m
        return curves["speed"], to_last
    cumulative = curves[source]
    if source != "speed" and cumulative is None:
        column = "odometer_m" if source == "odometer" else "x_m/y_m"
        problems.add(
            spec.source, None, "distance-source", f'distance_source = "{source}": the run has no {column} column'
        )
    if cumulative is not None and t is not None:
        out["distance_m"] = float(cumulative[-1])
        if last is not None and last.t_s is not None:
            to_last = float(m.distance_at([last.t_s], t, cumulative)[0])
    return cumulative, to_last
