"""One run's samples and collisions, read from its files and put on its time base.

The simulator clock of a framework run: the canbus log is stamped with wall-clock time while the
simulator advances ``fixed_step_s`` per tick, much slower than real time in the study. The
run's ticks are the completed segments' (``times*.txt``) plus the segment open at the end
(``final_ticks`` from ``run.toml``; without it, the ticks of the open segment's last collision, a
lower bound). Samples are mapped linearly: ``t_sim = (timestamp − first) × sim_per_wall`` with
``sim_per_wall = ticks × fixed_step_s / wall span`` (or ``ticks_per_wall_s × fixed_step_s``). A
collision's simulator time is ``(ticks of the segments before it + its ticks) × fixed_step_s``.

A generic run's time base is its own clock, from the first sample.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate.layout import RunSpec
from mad_data.evaluate.readers import Problems, RunFailure, framework, generic

#: the most ticks or waypoints one run may add up to (they are 64-bit integers in the outputs)
MAX_TOTAL_COUNT = 2**62

#: a run whose speed-integrated and waypoint distances differ by more than this factor gets a note:
#: the waypoint distance misses lane changes and the open segment's end (on the sample, at most
#: 1.35× under the simulator clock), but not a factor of 2 — that is a clock or unit error
DISTANCE_DISAGREEMENT_FACTOR = 2.0


def distance_disagreement(
    run_id: str, speed_m: float | None, waypoints_m: float | None, time_base: str, sim_per_wall: float | None
) -> str | None:
    """A note when the two distance sources disagree by more than
    :data:`DISTANCE_DISAGREEMENT_FACTOR`, naming the run, both distances and the likely cause: on a
    wall-clock time base with a slowed simulator (``sim_per_wall`` < 1) the speed is integrated over
    wall seconds, each only ``sim_per_wall`` simulator seconds long, which inflates the distance by
    about 1 / ``sim_per_wall``."""
    if speed_m is None or waypoints_m is None or speed_m <= 0 or waypoints_m <= 0:
        return None
    ratio = speed_m / waypoints_m
    if 1 / DISTANCE_DISAGREEMENT_FACTOR <= ratio <= DISTANCE_DISAGREEMENT_FACTOR:
        return None
    text = (
        f"{run_id}: distance by speed {speed_m:,.0f} m is {ratio:.2f}× the distance by waypoints {waypoints_m:,.0f} m "
        f"(more than {DISTANCE_DISAGREEMENT_FACTOR:g}× apart)"
    )
    if time_base == "wall" and sim_per_wall is not None and sim_per_wall < 1:
        return text + (
            f': time_base = "wall" integrates speed over wall-clock seconds while the simulator ran at '
            f"sim_per_wall {sim_per_wall:.2f} (simulator seconds per wall second), which inflates the speed "
            f'distance about {1 / sim_per_wall:.1f}×; time_base = "sim" integrates over simulator time'
        )
    return text + ": check canbus_speed_unit, waypoint_spacing_m and the simulator clock"


@dataclass
class Collision:
    file: str
    line: int
    segment: int | None
    ticks: int | None
    waypoints: int | None  # cumulative over the run (framework)
    segment_waypoints: int | None
    t_s: float | None
    detail: str
    counted: bool = True
    ticks_from_waypoints: bool = False  # the line's tick count was unreadable: ticks placed by waypoints


@dataclass
class RunData:
    samples: pd.DataFrame
    t: np.ndarray | None  # time base, from the first sample
    wall: np.ndarray | None
    collisions: list[Collision] | None  # None: unknown
    waypoints_whole: int | None = None
    has_xy: bool = False
    has_odometer: bool = False


def require_file(root: Path, rel: str) -> None:
    if not (root / rel).is_file():
        raise RunFailure(rel, "no such file")


def _require_span(samples: pd.DataFrame, rel: str) -> None:
    if len(samples) == 0:
        raise RunFailure(rel, "no valid samples")
    if len(samples) == 1:
        raise RunFailure(rel, "one valid sample: no time span to score")


# -- framework runs -------------------------------------------------------------------------------


class _Segments:
    """The completed segments' ticks and waypoints, with prefix sums: a collision's count within
    its segment plus the counts of the segments before it is its count within the run."""

    def __init__(self, segments: list[framework.Segment]) -> None:
        self.ticks_by = {s.number: s.ticks for s in segments}
        self.wps_by = {s.number: s.waypoints for s in segments}
        self.open_number = segments[-1].number + 1 if segments else 0
        self._numbers = sorted(self.ticks_by)
        self._ticks_before = [0, *itertools.accumulate(self.ticks_by[n] for n in self._numbers)]
        self._wps_before = [0, *itertools.accumulate(self.wps_by[n] for n in self._numbers)]

    def start_ticks(self, number: int) -> int:
        return self._ticks_before[bisect.bisect_left(self._numbers, number)]

    def start_waypoints(self, number: int) -> int:
        return self._wps_before[bisect.bisect_left(self._numbers, number)]


def _read_logged(root: Path, rel: str, read, problems: Problems, kind: str, consequence: str):
    """``read(path, rel)``, or None after reporting why the file is unreadable and what follows."""
    try:
        require_file(root, rel)
        return read(root / rel, rel)
    except RunFailure as failure:
        problems.add(rel, failure.line, kind, failure.message + consequence)
        return None


def _read_segments(root, spec, options, problems, notes) -> list[framework.Segment]:
    times = spec.files.get("times", ())
    if not times:
        notes.append("no times*.txt: no destination reached")
        return []
    segments = _read_logged(
        root,
        times[0],
        lambda path, rel: framework.read_times(path, rel, problems, options.max_inflated_bytes),
        problems,
        "times-file",
        "; no destination counted",
    )
    return segments if segments is not None else []


def _read_collision_lines(root, spec, options, problems, notes) -> list[framework.CollisionLine] | None:
    """The collision log's lines; None when the log is there but unreadable (collisions unknown)."""
    coll = spec.files.get("collision", ())
    if not coll:
        if options.missing_collision_log == "fail":
            raise RunFailure(spec.source, 'no collision*.txt (missing_collision_log = "fail")')
        notes.append("no collision*.txt: no collision (the framework's logger creates it at the first one)")
        return []
    return _read_logged(
        root,
        coll[0],
        lambda path, rel: framework.read_collisions(path, rel, problems, options.max_inflated_bytes),
        problems,
        "collision-file",
        "; collisions unknown",
    )


def ticks_by_waypoints(waypoints: int, points: list[tuple[int, int]], fallback_ratio: float | None) -> int | None:
    """The tick within its segment of a collision known only by its waypoint count: linear in
    waypoints between the segment's known ``(waypoints, ticks)`` points (its start, its other
    collisions, its end when completed); beyond the last point, at the last point's ticks per
    waypoint (or ``fallback_ratio``, the completed segments' ticks per waypoint)."""
    known = sorted(set(points) | {(0, 0)})
    wps = np.array([w for w, _ in known], dtype=np.float64)
    ticks = np.array([t for _, t in known], dtype=np.float64)
    if waypoints <= wps[-1]:
        return int(round(float(np.interp(waypoints, wps, ticks))))
    ratio = ticks[-1] / wps[-1] if wps[-1] > 0 else fallback_ratio
    return None if ratio is None else int(round(waypoints * ratio))


def _fill_unreadable_ticks(lines, segments: _Segments) -> tuple[list, set[int]]:
    """Collision lines whose tick count was unreadable, with ticks placed by their waypoints
    (:func:`ticks_by_waypoints`); the line numbers so placed."""
    if all(c.ticks is not None for c in lines):
        return lines, set()
    total_wps = sum(segments.wps_by.values())
    ratio = sum(segments.ticks_by.values()) / total_wps if total_wps else None
    out, placed = [], set()
    for c in lines:
        if c.ticks is None:
            points = [(o.waypoints, o.ticks) for o in lines if o.segment == c.segment and o.ticks is not None]
            if c.segment in segments.ticks_by:
                points.append((segments.wps_by[c.segment], segments.ticks_by[c.segment]))
            c = dataclasses.replace(c, ticks=ticks_by_waypoints(c.waypoints, points, ratio))
            placed.add(c.line)
        out.append(c)
    return out, placed


def _place_collisions(
    lines, segments: _Segments, rel: str | None, problems: Problems, placed: set[int]
) -> list[Collision]:
    collisions = []
    for c in lines:
        if c.ticks is None:  # unreadable, and nothing in its segment to place it by: counted, no time
            collisions.append(
                Collision(
                    rel,
                    c.line,
                    c.segment,
                    None,
                    segments.start_waypoints(c.segment) + c.waypoints,
                    c.waypoints,
                    None,
                    c.last_action,
                    ticks_from_waypoints=True,
                )
            )
            continue
        if c.segment > segments.open_number:
            problems.add(
                rel,
                c.line,
                "collision-segment",
                f"collision in run_time_number {c.segment}, but only "
                f"{segments.open_number} destination(s) are in times",
            )
        elif c.segment < segments.open_number and c.ticks > segments.ticks_by.get(c.segment, math.inf):
            problems.add(
                rel,
                c.line,
                "collision-ticks",
                f"collision at tick {c.ticks} of segment {c.segment}, "
                f"which lasted {segments.ticks_by[c.segment]} ticks",
            )
        collisions.append(
            Collision(
                rel,
                c.line,
                c.segment,
                segments.start_ticks(c.segment) + c.ticks,
                segments.start_waypoints(c.segment) + c.waypoints,
                c.waypoints,
                None,
                c.last_action,
                ticks_from_waypoints=c.line in placed,
            )
        )
    return collisions


def _open_segment_ticks(spec, final_ticks, open_events, problems) -> tuple[int, str]:
    """The ticks of the segment open at the end and where they come from (``final_ticks`` or
    ``last_event``)."""
    open_event_ticks = max((c.ticks for c in open_events if c.ticks is not None), default=0)
    if final_ticks is None:
        return open_event_ticks, "last_event"
    if final_ticks < open_event_ticks:
        problems.add(
            spec.meta or spec.source,
            None,
            "final-ticks",
            f"final_ticks {final_ticks} is below the open segment's last collision (tick {open_event_ticks})",
        )
    return max(final_ticks, open_event_ticks), "final_ticks"


def _check_claim(spec, options, step, final_ticks, lines, segments: _Segments, total_ticks) -> None:
    """Refuse a run whose ticks claim more simulator time than ``max_run_duration_s``, naming what
    claims it (``final_ticks``, a collision line, the times file), before anything is allocated."""
    limit = options.max_run_duration_s
    coll, times = spec.files.get("collision", ()), spec.files.get("times", ())

    def refuse(where: str | None, line: int | None, what: str, ticks: int) -> None:
        raise RunFailure(
            where,
            f"{what} claims {ticks} ticks × {step:g} s = {ticks * step:.6g} s of simulator time, "
            f"more than max_run_duration_s = {limit:g} s",
            line,
        )

    if final_ticks is not None and final_ticks * step > limit:
        refuse(spec.meta or spec.source, None, "final_ticks", final_ticks)
    for c in lines:
        if c.ticks is None:
            continue
        ticks = segments.start_ticks(c.segment) + c.ticks
        if ticks * step > limit:
            refuse(coll[0], c.line, "the collision", ticks)
    if times and sum(segments.ticks_by.values()) * step > limit:
        refuse(times[0], None, "the completed segments", sum(segments.ticks_by.values()))
    if total_ticks * step > limit:
        refuse(spec.source, None, "the run", total_ticks)


def _sim_per_wall(options, step, total_ticks, span, source, open_ticks, notes) -> tuple[float | None, str]:
    """Simulator seconds per wall-clock second, and which choice gave it."""
    if options.ticks_per_wall_s is not None:
        return options.ticks_per_wall_s * step, "ticks_per_wall_s"
    if total_ticks <= 0:
        return None, source
    if source == "last_event":
        notes.append(
            f"no final_ticks in run.toml: the segment open at the end counts up to its last collision "
            f"({open_ticks} ticks), a lower bound of the simulator time"
        )
    return total_ticks * step / span, source


def _time_base(spec, options, wall, ratio, problems) -> np.ndarray | None:
    if options.time_base != "sim":
        return wall
    if ratio is None:
        problems.add(
            spec.source,
            None,
            "sim-clock",
            "no simulator ticks (no destination, no collision, no final_ticks in run.toml): simulator "
            "time unknown, so no duration, distance or per-minute means (set final_ticks, "
            'ticks_per_wall_s or time_base = "wall")',
        )
        return None
    return wall * ratio


def read_framework_run(
    root: Path, spec: RunSpec, options: EvaluateSection, problems: Problems, notes: list[str], out: dict
) -> RunData:
    canbus = spec.files["canbus"][0]
    require_file(root, canbus)
    samples = framework.read_canbus(
        root / canbus,
        canbus,
        options.canbus_speed_unit,
        problems,
        max_speed_mps=options.max_speed_mps,
        max_gap_s=options.max_sample_gap_s,
        limit=options.max_inflated_bytes,
    )
    meta = framework.read_run_meta(root / spec.meta) if spec.meta else {}
    step = spec.fixed_step_s or meta.get("fixed_step_s") or options.step_for(spec.condition)
    final_ticks = spec.final_ticks if spec.final_ticks is not None else meta.get("final_ticks")
    out["fixed_step_s"] = step
    segments = _Segments(_read_segments(root, spec, options, problems, notes))
    out["destinations"] = len(segments.ticks_by)
    lines = _read_collision_lines(root, spec, options, problems, notes)
    placed: set[int] = set()
    if lines is not None:
        lines, placed = _fill_unreadable_ticks(lines, segments)
    _require_span(samples, canbus)

    coll = spec.files.get("collision", ())
    collisions = (
        None if lines is None else _place_collisions(lines, segments, coll[0] if coll else None, problems, placed)
    )
    open_events = [c for c in lines or [] if c.segment >= segments.open_number]
    open_ticks, source = _open_segment_ticks(spec, final_ticks, open_events, problems)
    completed_ticks, completed_wps = sum(segments.ticks_by.values()), sum(segments.wps_by.values())
    total_ticks = completed_ticks + open_ticks
    if completed_ticks > MAX_TOTAL_COUNT or completed_wps > MAX_TOTAL_COUNT:
        times = spec.files.get("times", ())
        raise RunFailure(
            times[0] if times else spec.source,
            f"the segments add up to more than {MAX_TOTAL_COUNT} (2**62) ticks or waypoints: not counts of one run",
        )
    _check_claim(spec, options, step, final_ticks, lines or [], segments, total_ticks)
    out["ticks"] = total_ticks
    waypoints_whole = completed_wps + max((c.waypoints for c in open_events), default=0)

    wall = samples["clock_s"].to_numpy() - samples["clock_s"].iloc[0]
    span = float(wall[-1])
    out["wall_duration_s"] = span
    ratio, source = _sim_per_wall(options, step, total_ticks, span, source, open_ticks, notes)
    out["sim_per_wall"], out["sim_clock"] = ratio, source if ratio is not None else None
    t = _time_base(spec, options, wall, ratio, problems)
    for c in collisions or []:
        if c.ticks is None:
            continue
        sim = c.ticks * step
        c.t_s = sim if options.time_base == "sim" else (sim / ratio if ratio else None)
    return RunData(samples, t, wall, collisions, waypoints_whole)


# -- generic runs ---------------------------------------------------------------------------------


def _read_events(root, spec, options, problems, notes) -> list[Collision] | None:
    events = spec.files.get("events", ())
    if not events:
        if options.missing_collision_log == "fail":
            raise RunFailure(spec.source, 'no events table (missing_collision_log = "fail")')
        notes.append("no events table: no collision")
        return []

    def read(path: Path, rel: str) -> list[Collision]:
        return [
            Collision(rel, e.line, None, None, None, None, e.t_s, e.detail)
            for e in generic.read_events(path, rel, problems, options.max_inflated_bytes)
        ]

    return _read_logged(root, events[0], read, problems, "events-file", "; collisions unknown")


def read_generic_run(
    root: Path, spec: RunSpec, options: EvaluateSection, problems: Problems, notes: list[str], out: dict
) -> RunData:
    rel = spec.files["telemetry"][0]
    require_file(root, rel)
    samples, info = generic.read_telemetry(
        root / rel, rel, problems, max_speed_mps=options.max_speed_mps, limit=options.max_inflated_bytes
    )
    for pedal in ("throttle", "brake"):
        if pedal not in info["pedals"]:
            notes.append(f"{rel}: no {pedal} column")
    collisions = _read_events(root, spec, options, problems, notes)
    _require_span(samples, rel)
    t0 = float(samples["clock_s"].iloc[0])
    for c in collisions or []:
        c.t_s = c.t_s - t0
    return RunData(samples, samples["clock_s"].to_numpy() - t0, None, collisions, None, info["xy"], info["odometer"])
