"""One run: read its files, put samples and collisions on the time base, compute its metrics.

:func:`score_run` is the unit of independent work (``mad_data.build.executor.run_all``); it never
raises for a defect of the run's own files: the run comes back ``failed`` or ``partial`` with
the reasons. A bad ``run.toml`` (researcher-written config) is an :class:`InputError`.

The simulator clock of a framework run: the canbus log is stamped with wall-clock time while the
simulator advances ``fixed_step_s`` per tick, much slower than real time in the study. The
run's ticks are the completed segments' (``times*.txt``) plus the segment open at the end
(``final_ticks`` from ``run.toml``; without it, the ticks of the open segment's last collision, a
lower bound). Samples are mapped linearly: ``t_sim = (timestamp − first) × sim_per_wall`` with
``sim_per_wall = ticks × fixed_step_s / wall span`` (or ``ticks_per_wall_s × fixed_step_s``). A
collision's simulator time is ``(ticks of the segments before it + its ticks) × fixed_step_s``.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.evaluate import metrics as m
from mad_data.evaluate.conditions import method_of, style_of
from mad_data.evaluate.gptstats import ANSWER_COLUMNS, gpt_stats
from mad_data.evaluate.layout import RunSpec
from mad_data.evaluate.options import EvaluateSection
from mad_data.evaluate.readers import Problems, RunFailure, sha256_of
from mad_data.evaluate.readers import framework, generic, gpt

STEP_COLUMNS = ["run_id", "condition", "line", "wall_s", "t_s", "speed_mps", "throttle_pct", "brake_pct",
                "moving", "distance_m", "minute"]
COLLISION_COLUMNS = ["run_id", "condition", "file", "line", "segment", "ticks", "waypoints", "t_s", "distance_m",
                     "counted", "detail"]
MINUTE_COLUMNS = ["run_id", "condition", "minute", "t_start_s", "span_s", "samples", "moving_samples",
                  "mean_speed_mps", "mean_throttle_pct", "mean_brake_pct", "distance_m", "collisions"]
TIME_TOLERANCE_S = 1e-6
#: the most per-minute bins one run may have (``max_run_duration_s`` / ``minute_s``)
MAX_MINUTE_BINS = 100_000
#: the most ticks or waypoints one run may add up to (they are 64-bit integers in the outputs)
MAX_TOTAL_COUNT = 2 ** 62


@dataclass
class RunResult:
    metrics: dict
    steps: pd.DataFrame
    minutes: pd.DataFrame
    collisions: pd.DataFrame
    answers: pd.DataFrame
    inputs: dict[str, str] = field(default_factory=dict)


@dataclass
class _Collision:
    file: str
    line: int
    segment: int | None
    ticks: int | None
    waypoints: int | None  # cumulative over the run (framework)
    segment_waypoints: int | None
    t_s: float | None
    detail: str
    counted: bool = True


def _empty_metrics(spec: RunSpec, options: EvaluateSection) -> dict:
    return {
        "run_id": spec.run_id, "condition": spec.condition, "method": method_of(spec.condition),
        "style": style_of(spec.condition), "status": "failed", "reasons": [], "notes": [], "source": spec.source,
        "format": spec.kind, "time_base": options.time_base, "distance_source": options.distance_source,
        "integration": options.integration, "collision_rate": options.collision_rate,
        "collision_dedup": options.collision_dedup, "stationary_speed_mps": options.stationary_speed_mps,
        "fixed_step_s": None, "sim_per_wall": None, "sim_clock": None, "ticks": None, "destinations": None,
        "samples": 0, "moving_samples": 0, "wall_duration_s": None, "duration_s": None, "moving_time_s": None,
        "distance_m": None, "distance_speed_m": None, "distance_waypoints_m": None, "distance_odometer_m": None,
        "distance_xy_m": None, "distance_to_last_collision_m": None, "collisions_logged": None, "collisions": None,
        "collisions_per_m": None, "collisions_per_km": None, "rate_denominator_m": None,
        "collisions_per_m_study": None, "collisions_per_km_study": None, "collisions_per_m_whole_run": None,
        "collisions_per_km_whole_run": None, "mean_speed_mps": None, "mean_throttle_pct": None,
        "mean_brake_pct": None, "throttle_on_share_pct": None, "brake_on_share_pct": None, "per_minute": [],
        "gpt": None,
    }


def _frame(rows: list[dict], columns: list[str]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=columns)


def score_run(runs_dir: str, spec: RunSpec, options: EvaluateSection) -> RunResult:
    """Read and score one run (module-level, so the executor can ship it to a process)."""
    root = Path(runs_dir)
    out = _empty_metrics(spec, options)
    problems = Problems(fail=options.on_bad_input == "fail")
    notes: list[str] = []
    inputs = {}
    for names in spec.files.values():
        for name in names:
            if (root / name).is_file():
                inputs[name] = sha256_of(root / name)
    if spec.meta:
        inputs[spec.meta] = sha256_of(root / spec.meta)
    answers = _frame([], ANSWER_COLUMNS)
    empty = RunResult(out, _frame([], STEP_COLUMNS), _frame([], MINUTE_COLUMNS), _frame([], COLLISION_COLUMNS),
                      answers, inputs)
    try:
        if spec.problem:
            raise RunFailure(None, spec.problem)
        answers = _read_answers(root, spec, options, problems)
        if spec.kind == "framework":
            data = _read_framework(root, spec, options, problems, notes, out)
        else:
            data = _read_generic(root, spec, options, problems, notes, out)
        result = _score(spec, options, data, problems, notes, out)
    except RunFailure as failure:
        out["reasons"] = problems.texts() + [failure.text()]
        out["notes"] = notes
        out["gpt"] = gpt_stats(answers)
        empty.answers = answers
        return empty
    result.answers = answers
    result.inputs = inputs
    out["gpt"] = gpt_stats(answers)
    out["reasons"] = problems.texts()
    out["notes"] = notes
    out["status"] = "partial" if out["reasons"] else "ok"
    return result


def _missing(root: Path, rel: str) -> None:
    if not (root / rel).is_file():
        raise RunFailure(rel, "no such file")


def _read_answers(root: Path, spec: RunSpec, options: EvaluateSection, problems: Problems) -> pd.DataFrame:
    rows = []
    for rel in spec.files.get("gpt", ()):
        if not (root / rel).is_file():
            problems.add(rel, None, "gpt-missing", "no such file")
            continue
        try:
            answers = gpt.read_gpt_log(root / rel, rel, options.gpt_repair, problems, options.max_inflated_bytes)
        except RunFailure as failure:
            problems.add(rel, failure.line, "gpt-file", failure.message)
            continue
        for a in answers:
            rows.append({"run_id": spec.run_id, "condition": spec.condition, "file": rel, "line": a.line,
                         "role": a.role, "parse": a.parse, "action": a.action, "evaluation": a.evaluation,
                         "guideline_chars": a.guideline_chars, "latency_s": a.latency_s, "error": a.error})
    frame = _frame(rows, ANSWER_COLUMNS)
    return frame.astype({"line": "int64", "guideline_chars": "Int64", "latency_s": "float64"})


@dataclass
class _Data:
    samples: pd.DataFrame
    t: np.ndarray | None  # time base, from the first sample
    wall: np.ndarray | None
    collisions: list[_Collision] | None  # None: unknown
    waypoints_whole: int | None = None
    has_xy: bool = False
    has_odometer: bool = False


def _read_framework(root, spec, options, problems, notes, out) -> _Data:
    canbus = spec.files["canbus"][0]
    _missing(root, canbus)
    samples = framework.read_canbus(root / canbus, canbus, options.canbus_speed_unit, problems,
                                    max_speed_mps=options.max_speed_mps, max_gap_s=options.max_sample_gap_s,
                                    limit=options.max_inflated_bytes)
    meta = {}
    if spec.meta:
        meta = framework.read_run_meta(root / spec.meta)
    step = spec.fixed_step_s or meta.get("fixed_step_s") or options.step_for(spec.condition)
    final_ticks = spec.final_ticks if spec.final_ticks is not None else meta.get("final_ticks")
    out["fixed_step_s"] = step

    segments: list[framework.Segment] = []
    times = spec.files.get("times", ())
    if times:
        try:
            _missing(root, times[0])
            segments = framework.read_times(root / times[0], times[0], problems, options.max_inflated_bytes)
        except RunFailure as failure:
            problems.add(times[0], failure.line, "times-file", failure.message + "; no destination counted")
    else:
        notes.append("no times*.txt: no destination reached")
    out["destinations"] = len(segments)

    lines: list[framework.CollisionLine] | None = []
    coll = spec.files.get("collision", ())
    if coll:
        try:
            _missing(root, coll[0])
            lines = framework.read_collisions(root / coll[0], coll[0], problems, options.max_inflated_bytes)
        except RunFailure as failure:
            problems.add(coll[0], failure.line, "collision-file", failure.message + "; collisions unknown")
            lines = None
    elif options.missing_collision_log == "fail":
        raise RunFailure(spec.source, "no collision*.txt (missing_collision_log = \"fail\")")
    else:
        notes.append("no collision*.txt: no collision (the framework's logger creates it at the first one)")

    if len(samples) == 0:
        raise RunFailure(canbus, "no valid samples")
    if len(samples) == 1:
        raise RunFailure(canbus, "one valid sample: no time span to score")

    ticks_by = {s.number: s.ticks for s in segments}
    wps_by = {s.number: s.waypoints for s in segments}
    open_number = segments[-1].number + 1 if segments else 0
    numbers = sorted(ticks_by)  # prefix sums: the ticks and waypoints of the segments before k
    ticks_before = [0, *itertools.accumulate(ticks_by[n] for n in numbers)]
    wps_before = [0, *itertools.accumulate(wps_by[n] for n in numbers)]
    start_ticks = lambda k: ticks_before[bisect.bisect_left(numbers, k)]  # noqa: E731
    start_wps = lambda k: wps_before[bisect.bisect_left(numbers, k)]  # noqa: E731
    collisions = None
    if lines is not None:
        collisions = []
        for c in lines:
            if c.segment > open_number:
                problems.add(coll[0], c.line, "collision-segment",
                             f"collision in run_time_number {c.segment}, but only {open_number} destination(s) are in times")
            elif c.segment < open_number and c.ticks > ticks_by.get(c.segment, math.inf):
                problems.add(coll[0], c.line, "collision-ticks",
                             f"collision at tick {c.ticks} of segment {c.segment}, which lasted {ticks_by[c.segment]} ticks")
            collisions.append(_Collision(coll[0], c.line, c.segment, start_ticks(c.segment) + c.ticks,
                                         start_wps(c.segment) + c.waypoints, c.waypoints, None, c.last_action))
    open_events = [c for c in lines or [] if c.segment >= open_number]
    open_event_ticks = max((c.ticks for c in open_events), default=0)
    if final_ticks is not None:
        if final_ticks < open_event_ticks:
            problems.add(spec.meta or spec.source, None, "final-ticks",
                         f"final_ticks {final_ticks} is below the open segment's last collision (tick {open_event_ticks})")
        open_ticks, source = max(final_ticks, open_event_ticks), "final_ticks"
    else:
        open_ticks, source = open_event_ticks, "last_event"
    total_ticks = sum(ticks_by.values()) + open_ticks
    if sum(ticks_by.values()) > MAX_TOTAL_COUNT or sum(wps_by.values()) > MAX_TOTAL_COUNT:
        raise RunFailure(times[0] if times else spec.source, f"the segments add up to more than {MAX_TOTAL_COUNT} "
                                                             "(2**62) ticks or waypoints: not counts of one run")
    _check_claim(spec, options, step, final_ticks, lines or [], coll, times, ticks_by, start_ticks, total_ticks)
    out["ticks"] = total_ticks
    waypoints_whole = sum(wps_by.values()) + max((c.waypoints for c in open_events), default=0)

    wall = samples["clock_s"].to_numpy() - samples["clock_s"].iloc[0]
    span = float(wall[-1])
    out["wall_duration_s"] = span
    ratio = None
    if options.ticks_per_wall_s is not None:
        ratio, source = options.ticks_per_wall_s * step, "ticks_per_wall_s"
    elif total_ticks > 0:
        ratio = total_ticks * step / span
        if source == "last_event":
            notes.append(f"no final_ticks in run.toml: the segment open at the end counts up to its last collision "
                         f"({open_ticks} ticks), a lower bound of the simulator time")
    out["sim_per_wall"], out["sim_clock"] = ratio, source if ratio is not None else None
    if options.time_base == "sim":
        if ratio is None:
            problems.add(spec.source, None, "sim-clock",
                         "no simulator ticks (no destination, no collision, no final_ticks in run.toml): simulator "
                         "time unknown, so no duration, distance or per-minute means (set final_ticks, "
                         "ticks_per_wall_s or time_base = \"wall\")")
            t = None
        else:
            t = wall * ratio
    else:
        t = wall
    if collisions is not None:
        for c in collisions:
            sim = c.ticks * step
            c.t_s = sim if options.time_base == "sim" else (sim / ratio if ratio else None)
    return _Data(samples, t, wall, collisions, waypoints_whole)


def _check_claim(spec, options, step, final_ticks, lines, coll, times, ticks_by, start_ticks, total_ticks) -> None:
    """Refuse a run whose ticks claim more simulator time than ``max_run_duration_s``, naming what
    claims it (``final_ticks``, a collision line, the times file), before anything is allocated."""
    limit = options.max_run_duration_s

    def refuse(where: str | None, line: int | None, what: str, ticks: int) -> None:
        raise RunFailure(where, f"{what} claims {ticks} ticks × {step:g} s = {ticks * step:.6g} s of simulator time, "
                                f"more than max_run_duration_s = {limit:g} s", line)

    if final_ticks is not None and final_ticks * step > limit:
        refuse(spec.meta or spec.source, None, "final_ticks", final_ticks)
    for c in lines:
        ticks = start_ticks(c.segment) + c.ticks
        if ticks * step > limit:
            refuse(coll[0], c.line, "the collision", ticks)
    if times and sum(ticks_by.values()) * step > limit:
        refuse(times[0], None, "the completed segments", sum(ticks_by.values()))
    if total_ticks * step > limit:
        refuse(spec.source, None, "the run", total_ticks)


def _read_generic(root, spec, options, problems, notes, out) -> _Data:
    rel = spec.files["telemetry"][0]
    _missing(root, rel)
    samples, info = generic.read_telemetry(root / rel, rel, problems, max_speed_mps=options.max_speed_mps,
                                           limit=options.max_inflated_bytes)
    for pedal in ("throttle", "brake"):
        if pedal not in info["pedals"]:
            notes.append(f"{rel}: no {pedal} column")
    collisions: list[_Collision] | None = []
    events = spec.files.get("events", ())
    if events:
        try:
            _missing(root, events[0])
            for e in generic.read_events(root / events[0], events[0], problems, options.max_inflated_bytes):
                collisions.append(_Collision(events[0], e.line, None, None, None, None, e.t_s, e.detail))
        except RunFailure as failure:
            problems.add(events[0], failure.line, "events-file", failure.message + "; collisions unknown")
            collisions = None
    elif options.missing_collision_log == "fail":
        raise RunFailure(spec.source, "no events table (missing_collision_log = \"fail\")")
    else:
        notes.append("no events table: no collision")
    if len(samples) == 0:
        raise RunFailure(rel, "no valid samples")
    if len(samples) == 1:
        raise RunFailure(rel, "one valid sample: no time span to score")
    t0 = float(samples["clock_s"].iloc[0])
    for c in collisions or []:
        c.t_s = c.t_s - t0
    return _Data(samples, samples["clock_s"].to_numpy() - t0, None, collisions, None, info["xy"], info["odometer"])


def _dedup(collisions: list[_Collision], options: EvaluateSection, generic_run: bool, notes: list[str]) -> None:
    if options.collision_dedup == "logger":
        if generic_run:
            if collisions:
                notes.append("collision_dedup = \"logger\" needs run numbers and waypoints; generic events are all counted")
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


def _score(spec, options, data: _Data, problems, notes, out) -> RunResult:
    samples = data.samples
    speed = samples["speed_mps"].to_numpy(dtype=np.float64)
    throttle = samples["throttle_pct"].to_numpy(dtype=np.float64)
    brake = samples["brake_pct"].to_numpy(dtype=np.float64)
    is_moving = m.moving(speed, options.stationary_speed_mps)
    out["samples"], out["moving_samples"] = int(speed.size), int(is_moving.sum())
    out["mean_speed_mps"] = m.mean_or_none(speed[is_moving])
    out["mean_throttle_pct"] = m.mean_or_none(throttle[is_moving])
    out["mean_brake_pct"] = m.mean_or_none(brake[is_moving])
    out["throttle_on_share_pct"] = m.share_pct(throttle[is_moving], options.pedal_pressed_pct)
    out["brake_on_share_pct"] = m.share_pct(brake[is_moving], options.pedal_pressed_pct)

    t = data.t
    if t is not None and float(t[-1]) > options.max_run_duration_s:
        first, last = int(samples["line"].iloc[0]), int(samples["line"].iloc[-1])
        rel = spec.files.get("canbus", spec.files.get("telemetry", (spec.source,)))[0]
        raise RunFailure(rel, f"the samples span {float(t[-1]):.6g} s on the {options.time_base} time base (lines "
                              f"{first}–{last}), more than max_run_duration_s = {options.max_run_duration_s:g} s", last)
    if t is not None and float(t[-1]) / options.minute_s > MAX_MINUTE_BINS:
        raise RunFailure(spec.source, f"{float(t[-1]):.6g} s in bins of minute_s = {options.minute_s:g} s would be "
                                      f"more than {MAX_MINUTE_BINS} per-minute bins")
    collisions = data.collisions
    if collisions is not None:
        _dedup(collisions, options, spec.kind == "generic", notes)
        out["collisions_logged"] = len(collisions)
        out["collisions"] = sum(c.counted for c in collisions)

    speed_cum = cumulative = None
    if t is not None:
        out["duration_s"] = float(t[-1])
        out["moving_time_s"] = m.moving_time(t, is_moving)
        speed_cum = m.cumulative_distance(t, speed, options.integration)
        out["distance_speed_m"] = float(speed_cum[-1])
        for c in collisions or []:
            if c.counted and c.t_s is not None and c.t_s > t[-1] + TIME_TOLERANCE_S:
                problems.add(c.file, c.line, "after-end", f"collision at t = {c.t_s:.3f} s, after the last sample "
                                                          f"(t = {t[-1]:.3f} s): its distance is the run's last")
    odo_cum = xy_cum = None
    if data.has_odometer:
        odo = samples["odometer_m"].to_numpy(dtype=np.float64)
        odo_cum = odo - odo[0]
        out["distance_odometer_m"] = float(odo_cum[-1])
    if data.has_xy:
        xy_cum = m.path_length(samples["x_m"].to_numpy(dtype=np.float64), samples["y_m"].to_numpy(dtype=np.float64))
        out["distance_xy_m"] = float(xy_cum[-1])
    if data.waypoints_whole is not None:
        out["distance_waypoints_m"] = data.waypoints_whole * options.waypoint_spacing_m

    source = options.distance_source
    counted = [c for c in collisions or [] if c.counted]
    last = max(counted, key=lambda c: (math.inf if c.t_s is None else c.t_s, c.waypoints or 0)) if counted else None
    to_last = None
    if source == "waypoints":
        if spec.kind != "framework":
            problems.add(spec.source, None, "distance-source", "distance_source = \"waypoints\" needs the framework's logs")
        else:
            out["distance_m"] = out["distance_waypoints_m"]
            if out["distance_m"] is not None and t is not None:
                notes.append("waypoint distance counts the segment open at the end up to its last collision")
            if last is not None:
                to_last = last.waypoints * options.waypoint_spacing_m
        cumulative = speed_cum
    else:
        cumulative = {"speed": speed_cum, "odometer": odo_cum, "xy": xy_cum}[source]
        if source != "speed" and cumulative is None:
            column = "odometer_m" if source == "odometer" else "x_m/y_m"
            problems.add(spec.source, None, "distance-source",
                         f"distance_source = \"{source}\": the run has no {column} column")
        if cumulative is not None and t is not None:
            out["distance_m"] = float(cumulative[-1])
            if last is not None and last.t_s is not None:
                to_last = float(m.distance_at([last.t_s], t, cumulative)[0])
    if collisions is not None and counted and to_last is None and out["distance_m"] is not None:
        problems.add(spec.source, None, "collision-position", "the last collision has no position on the time base")
    out["distance_to_last_collision_m"] = to_last if counted else None
    rates = m.collision_rates(out["collisions"], to_last, out["distance_m"], options.collision_rate,
                              options.rate_when_no_collisions)
    for key in ("collisions_per_m", "collisions_per_km", "rate_denominator_m", "collisions_per_m_study",
                "collisions_per_km_study", "collisions_per_m_whole_run", "collisions_per_km_whole_run"):
        out[key] = rates[key]

    times = np.array([c.t_s for c in counted if c.t_s is not None], dtype=np.float64)
    minutes = []
    if t is not None:
        minutes = m.minute_bins(t, speed, throttle, brake, is_moving, cumulative if cumulative is not None else None,
                                times, options.minute_s, options.partial_minutes)
    out["per_minute"] = minutes

    n = speed.size
    wall = data.wall if data.wall is not None else np.full(n, np.nan)
    steps = pd.DataFrame({
        "run_id": [spec.run_id] * n, "condition": [spec.condition] * n,
        "line": samples["line"].to_numpy(dtype=np.int64), "wall_s": wall,
        "t_s": t if t is not None else np.full(n, np.nan), "speed_mps": speed, "throttle_pct": throttle,
        "brake_pct": brake, "moving": is_moving,
        "distance_m": cumulative if cumulative is not None and t is not None else np.full(n, np.nan),
        "minute": (np.floor(t / options.minute_s).astype(np.int64) if t is not None else np.full(n, -1, dtype=np.int64)),
    }, columns=STEP_COLUMNS, copy=False)  # the arrays as they are: no second copy of a long run's samples
    minute_frame = _frame([{"run_id": spec.run_id, "condition": spec.condition, **row} for row in minutes], MINUTE_COLUMNS)
    collision_rows = []
    for c in collisions or []:
        distance = None
        if source == "waypoints" and c.waypoints is not None:
            distance = c.waypoints * options.waypoint_spacing_m
        elif cumulative is not None and t is not None and c.t_s is not None:
            distance = float(m.distance_at([c.t_s], t, cumulative)[0])
        collision_rows.append({"run_id": spec.run_id, "condition": spec.condition, "file": c.file, "line": c.line,
                               "segment": c.segment, "ticks": c.ticks, "waypoints": c.waypoints, "t_s": c.t_s,
                               "distance_m": distance, "counted": c.counted, "detail": c.detail})
    collision_frame = _frame(collision_rows, COLLISION_COLUMNS).astype(
        {"line": "int64", "segment": "Int64", "ticks": "Int64", "waypoints": "Int64", "t_s": "float64",
         "distance_m": "float64", "counted": "bool"})
    return RunResult(out, steps, minute_frame, collision_frame, pd.DataFrame())
