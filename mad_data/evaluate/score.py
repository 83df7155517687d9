"""One run: read its files, put samples and collisions on the time base, compute its metrics.

:func:`score_run` is the unit of independent work (``mad_data.engine.executor.run_all``); it never
raises for a defect of the run's own files: the run comes back ``failed`` or ``partial`` with
the reasons. A bad ``run.toml`` (researcher-written config) is an :class:`InputError`. Reading a
run onto its time base (the simulator clock of a framework run) is
:mod:`mad_data.evaluate.timebase`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mad_data.core.conditions import method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate import metrics as m
from mad_data.evaluate import registry
from mad_data.evaluate.gptstats import gpt_stats_of
from mad_data.evaluate.layout import RunSpec
from mad_data.evaluate.readers import Problems, RunFailure, gpt, sha256_of
from mad_data.evaluate.timebase import Collision, RunData, distance_disagreement, read_framework_run, read_generic_run

STEP_COLUMNS = [
    "run_id",
    "condition",
    "line",
    "wall_s",
    "t_s",
    "speed_mps",
    "throttle_pct",
    "brake_pct",
    "moving",
    "distance_m",
    "minute",
]
COLLISION_COLUMNS = [
    "run_id",
    "condition",
    "file",
    "line",
    "segment",
    "ticks",
    "waypoints",
    "t_s",
    "distance_m",
    "counted",
    "ticks_from_waypoints",
    "detail",
]
MINUTE_COLUMNS = [
    "run_id",
    "condition",
    "minute",
    "t_start_s",
    "span_s",
    "samples",
    "moving_samples",
    "mean_speed_mps",
    "mean_throttle_pct",
    "mean_brake_pct",
    "distance_m",
    "collisions",
]
TIME_TOLERANCE_S = 1e-6
#: the most per-minute bins one run may have (``max_run_duration_s`` / ``minute_s``)
MAX_MINUTE_BINS = 100_000


@dataclass
class RunResult:
    """One run's record and its rows. The tables are plain columns (``{name: list or array}``;
    ``minutes`` a list of row dicts), made into frames once per batch of runs
    (:mod:`mad_data.evaluate.batches`): a pandas frame per run and table cost more than the run's
    scoring."""

    metrics: dict
    steps: dict | None
    minutes: list[dict]
    collisions: dict
    answers: dict
    inputs: dict[str, str] = field(default_factory=dict)


def _empty_metrics(spec: RunSpec, options: EvaluateSection) -> dict:
    return {
        "run_id": spec.run_id,
        "condition": spec.condition,
        "method": method_of(spec.condition),
        "style": style_of(spec.condition),
        "status": "failed",
        "reasons": [],
        "notes": [],
        "source": spec.source,
        "format": spec.kind,
        "time_base": options.time_base,
        "distance_source": options.distance_source,
        "integration": options.integration,
        "collision_rate": options.collision_rate,
        "collision_dedup": options.collision_dedup,
        "stationary_speed_mps": options.stationary_speed_mps,
        "fixed_step_s": None,
        "sim_per_wall": None,
        "sim_clock": None,
        "ticks": None,
        "destinations": None,
        "samples": 0,
        "moving_samples": 0,
        "wall_duration_s": None,
        "duration_s": None,
        "moving_time_s": None,
        "distance_m": None,
        "distance_speed_m": None,
        "distance_waypoints_m": None,
        "distance_odometer_m": None,
        "distance_xy_m": None,
        "distance_to_last_collision_m": None,
        "collisions_logged": None,
        "collisions": None,
        "collisions_per_m_study": None,
        "collisions_per_km_study": None,
        "study_rate_denominator_m": None,
        "distance_to_last_collision_speed_m": None,
        "distance_to_last_collision_waypoints_m": None,
        "collisions_per_km_study_by_speed": None,
        "collisions_per_km_study_by_waypoints": None,
        "collisions_per_m_whole_run": None,
        "collisions_per_km_whole_run": None,
        **dict.fromkeys(metric.name for metric in registry.registered()),
        "per_minute": [],
        "gpt": None,
    }


def _input_digests(root: Path, spec: RunSpec) -> dict[str, str]:
    """sha256 of each input file of the run; one that cannot be read (permissions) is left out
    here, and its reader fails this run with the reason (the other runs are scored)."""
    inputs = {}
    names = [name for group in spec.files.values() for name in group] + ([spec.meta] if spec.meta else [])
    for name in names:
        if (root / name).is_file():
            try:
                inputs[name] = sha256_of(root / name)
            except OSError:
                continue
    return inputs


def score_run(runs_dir: str, spec: RunSpec, options: EvaluateSection) -> RunResult:
    """Read and score one run (module-level, so the executor can ship it to a process)."""
    root = Path(runs_dir)
    out = _empty_metrics(spec, options)
    problems = Problems(fail=options.on_bad_input == "fail")
    notes: list[str] = []
    inputs = _input_digests(root, spec)
    answers: dict = {}
    try:
        if spec.problem:
            raise RunFailure(None, spec.problem)
        answers = _read_answers(root, spec, options, problems)
        if spec.kind == "framework":
            data = read_framework_run(root, spec, options, problems, notes, out)
        else:
            data = read_generic_run(root, spec, options, problems, notes, out)
        result = _score(spec, options, data, problems, notes, out)
    except RunFailure as failure:
        out["reasons"] = problems.texts() + [failure.text()]
        out["notes"] = notes
        out["gpt"] = gpt_stats_of(answers)
        return RunResult(out, None, [], {}, answers, inputs)
    result.answers = answers
    result.inputs = inputs
    out["gpt"] = gpt_stats_of(answers)
    out["reasons"] = problems.texts()
    out["notes"] = notes
    out["status"] = "partial" if out["reasons"] else "ok"
    return result


def _read_answers(root: Path, spec: RunSpec, options: EvaluateSection, problems: Problems) -> dict:
    read: list[tuple[str, list]] = []
    for rel in spec.files.get("gpt", ()):
        if not (root / rel).is_file():
            problems.add(rel, None, "gpt-missing", "no such file")
            continue
        try:
            read.append(
                (rel, gpt.read_gpt_log(root / rel, rel, options.gpt_repair, problems, options.max_inflated_bytes))
            )
        except RunFailure as failure:
            problems.add(rel, failure.line, "gpt-file", failure.message)
    answers = [a for _, found in read for a in found]
    files = [rel for rel, found in read for _ in found]
    if not answers:
        return {}
    return {  # the columns of ANSWER_COLUMNS, typed in batches.answer_frame
        "run_id": [spec.run_id] * len(answers),
        "condition": [spec.condition] * len(answers),
        "file": files,
        "line": [a.line for a in answers],
        "role": [a.role for a in answers],
        "parse": [a.parse for a in answers],
        "action": [a.action for a in answers],
        "evaluation": [a.evaluation for a in answers],
        "guideline_chars": [a.guideline_chars for a in answers],
        "latency_s": [np.nan if a.latency_s is None else a.latency_s for a in answers],
        "error": [a.error for a in answers],
    }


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


def _score(spec, options, data: RunData, problems, notes, out) -> RunResult:
    samples = data.samples
    speed, throttle, brake = (samples[c].to_numpy(dtype=np.float64) for c in ("speed_mps", "throttle_pct", "brake_pct"))
    is_moving = m.moving(speed, options.stationary_speed_mps)
    t = data.t
    out["samples"], out["moving_samples"] = int(speed.size), int(is_moving.sum())
    out.update(registry.score(registry.RunSamples(speed, throttle, brake, is_moving, t, options.pedal_pressed_pct)))
    if t is not None:
        _check_span(spec, options, samples, t)
    collisions = data.collisions
    if collisions is not None:
        _dedup(collisions, options, spec.kind == "generic", notes)
        out["collisions_logged"] = len(collisions)
        out["collisions"] = sum(c.counted for c in collisions)
    curves = _distance_curves(options, data, speed, is_moving, problems, out)
    counted = [c for c in collisions or [] if c.counted]
    cumulative, to_last = _chosen_distance(spec, options, t, curves, counted, problems, notes, out)
    if collisions is not None and counted and to_last is None and out["distance_m"] is not None:
        problems.add(spec.source, None, "collision-position", "the last collision has no position on the time base")
    out["distance_to_last_collision_m"] = to_last if counted else None
    out.update(m.collision_rates(out["collisions"], to_last, out["distance_m"], options.rate_when_no_collisions))
    _study_rate_by_source(options, t, curves["speed"], counted, out)
    disagreement = distance_disagreement(
        spec.run_id, out["distance_speed_m"], out["distance_waypoints_m"], options.time_base, out.get("sim_per_wall")
    )
    if disagreement:
        notes.append(disagreement)

    times = np.array([c.t_s for c in counted if c.t_s is not None], dtype=np.float64)
    minutes = []
    if t is not None:
        minutes = m.minute_bins(
            t, speed, throttle, brake, is_moving, cumulative, times, options.minute_s, options.partial_minutes
        )
    out["per_minute"] = minutes
    steps = _steps_columns(spec, options, data, speed, throttle, brake, is_moving, cumulative)
    minute_rows = [{"run_id": spec.run_id, "condition": spec.condition, **row} for row in minutes]
    collision_columns = _collision_columns(spec, options, collisions, t, cumulative)
    return RunResult(out, steps, minute_rows, collision_columns, {})


def _study_rate_by_source(options, t, speed_cum, counted: list[Collision], out) -> None:
    """The study rate under each distance source the run has, whatever ``distance_source`` is:
    speed integrated up to the last collision's time, and waypoints × spacing up to its waypoint
    count (framework runs), so a reader sees how much the choice matters."""
    if out["collisions"] is None:
        return
    by_time = [c for c in counted if c.t_s is not None]
    if speed_cum is not None and t is not None and len(by_time) == len(counted):
        last_t = max(c.t_s for c in by_time) if by_time else None
        to_last = float(m.distance_at([last_t], t, speed_cum)[0]) if last_t is not None else None
        out["distance_to_last_collision_speed_m"] = to_last
        rates = m.collision_rates(out["collisions"], to_last, out["distance_speed_m"], options.rate_when_no_collisions)
        out["collisions_per_km_study_by_speed"] = rates["collisions_per_km_study"]
    if out["distance_waypoints_m"] is not None:
        to_last = max(c.waypoints for c in counted) * options.waypoint_spacing_m if counted else None
        out["distance_to_last_collision_waypoints_m"] = to_last
        rates = m.collision_rates(
            out["collisions"], to_last, out["distance_waypoints_m"], options.rate_when_no_collisions
        )
        out["collisions_per_km_study_by_waypoints"] = rates["collisions_per_km_study"]


def _check_span(spec, options, samples, t: np.ndarray) -> None:
    """Refuse samples spanning more than ``max_run_duration_s``, or more per-minute bins than
    MAX_MINUTE_BINS, before the per-minute table is allocated."""
    if float(t[-1]) > options.max_run_duration_s:
        first, last = int(samples["line"].iloc[0]), int(samples["line"].iloc[-1])
        rel = spec.files.get("canbus", spec.files.get("telemetry", (spec.source,)))[0]
        raise RunFailure(
            rel,
            f"the samples span {float(t[-1]):.6g} s on the {options.time_base} time base (lines "
            f"{first}–{last}), more than max_run_duration_s = {options.max_run_duration_s:g} s",
            last,
        )
    if float(t[-1]) / options.minute_s > MAX_MINUTE_BINS:
        raise RunFailure(
            spec.source,
            f"{float(t[-1]):.6g} s in bins of minute_s = {options.minute_s:g} s would be "
            f"more than {MAX_MINUTE_BINS} per-minute bins",
        )


def _distance_curves(options, data: RunData, speed, is_moving, problems, out) -> dict:
    """The cumulative distance along the samples by each source the run has (``speed``,
    ``odometer``, ``xy``; None where it has not), and every distance into ``out``."""
    t, speed_cum = data.t, None
    if t is not None:
        out["duration_s"] = float(t[-1])
        out["moving_time_s"] = m.moving_time(t, is_moving)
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


def _steps_columns(spec, options, data: RunData, speed, throttle, brake, is_moving, cumulative) -> dict | None:
    """The run's per-step columns (STEP_COLUMNS; ``run_id`` and ``condition`` once, not per
    sample), None when it has no sample."""
    n, t = speed.size, data.t
    if n == 0:
        return None
    return {
        "run_id": spec.run_id,
        "condition": spec.condition,
        "line": data.samples["line"].to_numpy(dtype=np.int64),
        "wall_s": data.wall if data.wall is not None else np.full(n, np.nan),
        "t_s": t if t is not None else np.full(n, np.nan),
        "speed_mps": speed,
        "throttle_pct": throttle,
        "brake_pct": brake,
        "moving": is_moving,
        "distance_m": cumulative if cumulative is not None and t is not None else np.full(n, np.nan),
        "minute": (
            np.floor(t / options.minute_s).astype(np.int64) if t is not None else np.full(n, -1, dtype=np.int64)
        ),
    }  # the arrays as they are: no second copy of a long run's samples


def _collision_columns(spec, options, collisions: list[Collision] | None, t, cumulative) -> dict:
    collisions = collisions or []
    distances = []
    for c in collisions:
        distance = None
        if options.distance_source == "waypoints" and c.waypoints is not None:
            distance = c.waypoints * options.waypoint_spacing_m
        elif cumulative is not None and t is not None and c.t_s is not None:
            distance = float(m.distance_at([c.t_s], t, cumulative)[0])
        distances.append(distance)

    if not collisions:
        return {}
    n = len(collisions)
    return {  # plain lists (a run has a handful of collisions), typed in batches.collision_frame
        "run_id": [spec.run_id] * n,
        "condition": [spec.condition] * n,
        "file": [c.file for c in collisions],
        "line": [c.line for c in collisions],
        "segment": [c.segment for c in collisions],
        "ticks": [c.ticks for c in collisions],
        "waypoints": [c.waypoints for c in collisions],
        "t_s": [np.nan if c.t_s is None else c.t_s for c in collisions],
        "distance_m": [np.nan if d is None else d for d in distances],
        "counted": [bool(c.counted) for c in collisions],
        "ticks_from_waypoints": [bool(c.ticks_from_waypoints) for c in collisions],
        "detail": [c.detail for c in collisions],
    }
