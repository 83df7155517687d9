"""One run: read its files, put samples and collisions on the time base, compute its metrics.

:func:`score_run` is the unit of independent work (``mad_data.engine.executor.run_all``); it never
raises for a defect of the run's own files: the run comes back ``failed`` or ``partial`` with
the reasons. A bad ``run.toml`` (researcher-written config) is an :class:`InputError`. Reading a
run onto its time base (the simulator clock of a framework run) is
:mod:`mad_data.evaluate.timebase`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mad_data.core.conditions import method_of, style_of
from mad_data.core.options.evaluate import EvaluateSection
from mad_data.evaluate import metrics as m
from mad_data.evaluate import registry
from mad_data.evaluate.gptstats import gpt_stats_of
from mad_data.evaluate.layout import RunSpec
from mad_data.evaluate.readers import Problems, RunFailure, gpt, hashing_reads, sha256_of
from mad_data.evaluate.timebase import Collision, RunData, read_framework_run, read_generic_run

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
        **dict.fromkeys(f.name for f in registry.fields()),
        **dict.fromkeys(metric.name for metric in registry.registered()),
        "per_minute": [],
        "gpt": None,
    }


def _input_digests(root: Path, spec: RunSpec, read: dict[str, str]) -> dict[str, str]:
    """sha256 of each input file of the run; one that cannot be read (permissions) is left out
    here, and its reader fails this run with the reason (the other runs are scored). ``read``:
    the digests of the files the readers read whole (:func:`hashing_reads`), taken from the
    bytes they parsed; the others are read here."""
    inputs = {}
    names = [name for group in spec.files.values() for name in group] + ([spec.meta] if spec.meta else [])
    for name in names:
        digest = read.get(os.fspath(root / name))
        if digest is not None:  # read_bytes read it: a regular file
            inputs[name] = digest
        elif (root / name).is_file():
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
    answers: dict = {}
    failed: RunFailure | None = None
    with hashing_reads() as read:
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
            failed = failure
    inputs = _input_digests(root, spec, read)
    if failed is not None:
        out["reasons"] = problems.texts() + [failed.text()]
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


def _score(spec, options, data: RunData, problems, notes, out) -> RunResult:
    samples = data.samples
    speed, throttle, brake = (samples[c].to_numpy(dtype=np.float64) for c in ("speed_mps", "throttle_pct", "brake_pct"))
    is_moving = m.moving(speed, options.stationary_speed_mps)
    t = data.t
    out["samples"], out["moving_samples"] = int(speed.size), int(is_moving.sum())
    run_samples = registry.RunSamples(speed, throttle, brake, is_moving, t, options.pedal_pressed_pct)
    out.update(registry.score(run_samples))
    if t is not None:
        _check_span(spec, options, samples, t)
        out["duration_s"] = float(t[-1])
        out["moving_time_s"] = m.moving_time(t, is_moving)
    run = registry.RunPass(spec, options, data, run_samples, problems, notes, out)
    out.update(registry.score_pass(run))  # distances, collisions and their rates
    cumulative, counted, collisions = run.cumulative, run.counted, data.collisions

    times = np.array([c.t_s for c in counted if c.t_s is not None], dtype=np.float64)
    minutes = []
    if t is not None:
        minutes = m.minute_bins(
            t, speed, throttle, brake, is_moving, cumulative, times, options.minute_s, options.partial_minutes
        )
    out["per_minute"] = minutes
    steps = (
        _steps_columns(spec, options, data, speed, throttle, brake, is_moving, cumulative) if options.steps else None
    )
    minute_rows = [{"run_id": spec.run_id, "condition": spec.condition, **row} for row in minutes]
    collision_columns = _collision_columns(spec, options, collisions, t, cumulative)
    return RunResult(out, steps, minute_rows, collision_columns, {})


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
