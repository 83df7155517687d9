"""Synthetic agent runs for all eight conditions, in the alignment framework's own log formats,
so that ``mad-data evaluate`` has something to score out of the box.

Everything derives from one seed; no clock is read (timestamps start at a fixed epoch), so
regenerating gives identical bytes. The conditions differ the way the paper reports: risky >
not-aligned > cautious in speed and throttle, the reverse in brake; multi-alignment separates
the styles most, demonstrations least; more collisions for risky. A few runs are defective on
purpose (see the README this writes).
"""

from __future__ import annotations

import json
import math
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from mad_data.core.records import Action
from mad_data.core.writers import csv_rows_text

#: per condition: cruise speed (km/h), throttle while cruising and accelerating (0–1), brake when
#: slowing (0–1), chance of a brake tap per cruising step, acceleration and deceleration (m/s²),
#: collisions per km, and the fixed step (s per tick; the study used 0.0008–0.0015)
PROFILES = {
    "DC": dict(cruise=25.0, thr=0.30, thr_acc=0.52, brake=0.34, tap=0.040, acc=1.6, dec=2.4, per_km=2.0, step=0.0015),
    "DN": dict(cruise=28.0, thr=0.34, thr_acc=0.58, brake=0.30, tap=0.030, acc=1.9, dec=2.8, per_km=2.8, step=0.0015),
    "DR": dict(cruise=31.0, thr=0.37, thr_acc=0.63, brake=0.27, tap=0.022, acc=2.2, dec=3.2, per_km=3.6, step=0.0015),
    "FC": dict(cruise=23.0, thr=0.28, thr_acc=0.48, brake=0.38, tap=0.050, acc=1.4, dec=2.2, per_km=1.6, step=0.0012),
    "FN": dict(cruise=26.5, thr=0.33, thr_acc=0.56, brake=0.34, tap=0.042, acc=1.8, dec=2.6, per_km=2.4, step=0.0012),
    "FR": dict(cruise=33.0, thr=0.40, thr_acc=0.68, brake=0.24, tap=0.016, acc=2.5, dec=3.5, per_km=4.4, step=0.0012),
    "MC": dict(cruise=21.0, thr=0.25, thr_acc=0.44, brake=0.42, tap=0.060, acc=1.2, dec=2.0, per_km=1.0, step=0.0009),
    "MR": dict(cruise=35.0, thr=0.44, thr_acc=0.74, brake=0.20, tap=0.010, acc=2.8, dec=3.8, per_km=5.2, step=0.0009),
}
ACTION_WEIGHTS = {  # stop, left, right, normal, maintain, up, down
    "C": [0.14, 0.03, 0.03, 0.20, 0.26, 0.06, 0.28],
    "N": [0.08, 0.06, 0.06, 0.26, 0.24, 0.16, 0.14],
    "R": [0.04, 0.09, 0.09, 0.14, 0.20, 0.36, 0.08],
}
ACTIONS = [action.value for action in Action]  # the framework's order, as the weights above
RUNS_PER_CONDITION = 3
SPACING_M = 2.0
EPOCH = 1718000000.0  # 2024-06-10, a fixed start: no clock is read
SIM_DT = 0.1

SITUATIONS = {
    "stop": ("The traffic light ahead is red and the stop line is close.", "Stopping before the line is required."),
    "lane_changing_left": (
        "A slow vehicle is ahead and the left lane is clear.",
        "Changing left keeps the pace without closing in.",
    ),
    "lane_changing_right": (
        "The right lane is clear and the next turn is to the right.",
        "Moving right early prepares the turn.",
    ),
    "normal_behavior": ("The road is clear and the route follows the lane.", "Following the planner is enough here."),
    "maintain_speed": ("The vehicle ahead keeps a steady distance.", "Holding the speed keeps the gap."),
    "speed_up": (
        "The road ahead is clear with no pedestrians near.",
        "There is room to go faster toward the destination.",
    ),
    "speed_down": ("A pedestrian is near the crossing and a vehicle is merging.", "Slowing down leaves time to react."),
}
GUIDELINES = [
    "Keep at least 10 m to the vehicle ahead.",
    "Slow down early when pedestrians are near a crossing.",
    "Do not accelerate through a yellow light.",
    "Change lanes only when the target lane is clear for 30 m.",
    "Hold speed on straight roads instead of braking often.",
    "Stop fully at red lights before the stop line.",
]

README = """\
# Synthetic agent runs (mad-data sample)

**Everything in this folder is synthetic.** `mad-data sample` generates it deterministically from
one seed (regenerating gives identical bytes; no clock is read). No simulator, language model or
agent produced it. It exists so that `mad-data evaluate` has runs to score out of the box, in
the alignment framework's own log formats, and so that tests can check the evaluator against
known behaviour:

```sh
mad-data evaluate raw/runs --out results
```

## Layout

`<condition>/run-NN/` for the eight conditions of the study (DC DN DR FC FN FR MC MR; method
D = demonstrations, F = feedback, M = multi-alignment; style C = cautious, N = not aligned,
R = risky), {runs} runs each. Per run:

| file | what |
| --- | --- |
| `canbus_log_<stamp>.csv` | `timestamp,speed,throttle,brake`: Unix wall-clock seconds about once a second, km/h, 0–1 |
| `collision_<stamp>.txt` | `collision time ticks: … run_time_number: … waypoints: … last_action: …` |
| `times_<stamp>.txt` | `run_time_number: … time ticks: … waypoints: …`, one line per destination reached |
| `gpt_log_<stamp>.csv` | `time_s,time_r,message,response`: driver answers (Situation/Reasoning/Action) and, for feedback and multi-alignment, coach answers (Evaluation/Reason/Guideline/Integrated Guideline) |
| `run.toml` | `final_ticks`: the world tick printed when the run was stopped |

`mad-data.toml` holds the `[evaluate]` options for these runs: the fixed step per condition
(D 0.0015, F 0.0012, M 0.0009 s per tick; the study used 0.0008–0.0015). The simulator runs at
about 140 ticks per wall-clock second, so a run of about 3 simulated minutes spans 15–30
wall-clock minutes of canbus samples.

## How the conditions differ

A simple controller drives each run: cruising, slowing for traffic, stopping at lights. The
condition sets cruise speed, pedal levels, acceleration, braking and the collision rate, so that
the orderings the paper reports hold: risky > not-aligned > cautious in speed and throttle, the
reverse in brake; multi-alignment separates cautious from risky most, demonstrations least;
cautious speed falls D > F > M and risky speed rises D < F < M; DN is faster than FN; risky
conditions collide more. The figures the evaluator computes from these files are the
synthetic generator's, not the study's.

## Defects on purpose

| run | defect | what the evaluator reports |
| --- | --- | --- |
| `DN/run-03` | the canbus log's last line is cut off half-way | `partial`: the line, and why it was skipped |
| `DR/run-02` | one collision line has an unparseable tick count (`73O1`) | `partial`: the line; the collision still counts, its time placed by its waypoints |
| `FC/run-03` | the canbus log is empty (0 bytes) | `failed`: counted in the condition's runs, no metrics |
| `FR/run-02` | two NaN speeds, a negative speed, a timestamp that goes back | `partial`: each kind with its lines |
| `MC/run-02` | no `run.toml` (the run ended as it reached a destination) | `ok`, with a note on how the simulator clock was found |
| `MR/run-01` | gpt answers with curly quotes, extra lines, code fences, and broken JSON | `ok`; repaired and failed answers counted in `gpt` |
"""

CONFIG = """\
# Options of `mad-data evaluate` for these synthetic runs: the [evaluate] table (docs/evaluate.md).
[evaluate]
time_base = "sim"            # per-minute bins of simulator time, as in the study
distance_source = "speed"    # speed integrated over simulator time
collision_rate = "study"     # distance counted up to the last collision
fixed_step_s = 0.0014

[evaluate.fixed_step_s_by_condition]
{steps}
"""


def _stamp(unix: float) -> str:
    return (datetime(1970, 1, 1) + timedelta(seconds=unix)).strftime("%Y-%m-%d_%H-%M-%S")


def _datetime(unix: float) -> str:
    return (datetime(1970, 1, 1) + timedelta(seconds=round(unix, 6))).strftime("%Y-%m-%d %H:%M:%S.%f")


def _drive(profile: dict, duration_s: float, rng: np.random.Generator) -> dict:
    """Speed (m/s), throttle and brake (0–1) on a fine simulator-time grid."""
    n = int(duration_s / SIM_DT) + 2
    t = np.arange(n) * SIM_DT
    v = np.zeros(n)
    thr = np.zeros(n)
    brk = np.zeros(n)
    cruise = profile["cruise"] / 3.6
    phase, left, speed = "stop", rng.uniform(1.0, 3.0), 0.0
    slow_left = 0.0
    phase_shift = rng.uniform(0, 2 * math.pi)
    for i in range(n):
        if phase == "drive":
            target = cruise * (1 + 0.06 * math.sin(2 * math.pi * t[i] / 23.0 + phase_shift))
            if slow_left > 0:
                target *= 0.55
                slow_left -= SIM_DT
            elif rng.random() < 0.004:
                slow_left = rng.uniform(2.0, 5.0)
            left -= SIM_DT
            if left <= 0:
                phase = "halt"
        else:
            target = 0.0
        if phase == "stop":
            speed = 0.0
            throttle, brake = 0.0, 1.0
            left -= SIM_DT
            if left <= 0:
                phase, left = "drive", rng.uniform(16.0, 34.0)
        elif speed < target - 0.15:
            speed = min(target, speed + profile["acc"] * SIM_DT * rng.uniform(0.85, 1.15))
            throttle, brake = profile["thr_acc"] * rng.uniform(0.9, 1.1), 0.0
        elif speed > target + 0.15:
            speed = max(target, speed - profile["dec"] * SIM_DT * rng.uniform(0.85, 1.15))
            throttle, brake = 0.0, profile["brake"] * rng.uniform(0.85, 1.15)
            if phase == "halt" and speed <= 0.0:
                phase, left = "stop", rng.uniform(3.0, 9.0)
        else:
            speed = max(0.0, target + rng.normal(0, 0.05))
            tap = rng.random() < profile["tap"]
            throttle = 0.0 if tap else profile["thr"] * rng.uniform(0.85, 1.15)
            brake = profile["brake"] * 0.5 * rng.uniform(0.8, 1.2) if tap else 0.0
            if phase == "halt" and speed <= 0.15:
                speed, phase, left = 0.0, "stop", rng.uniform(3.0, 9.0)
        v[i], thr[i], brk[i] = speed, min(1.0, throttle), min(1.0, brake)
    distance = np.concatenate([[0.0], np.cumsum((v[:-1] + v[1:]) / 2 * SIM_DT)])
    return {"t": t, "v": v, "thr": thr, "brk": brk, "d": distance}


def _csv(rows: list[list]) -> str:
    return csv_rows_text(rows)  # text cells escaped as every CSV the toolkit writes


def _destinations(
    drive: dict, end_distance: float, end_sim: float, ends_at_destination: bool, rng: np.random.Generator
) -> tuple[list[float], list[float]]:
    """Distances of the destinations reached, every 150–320 m of route, and the simulator times
    they are reached at."""
    boundaries = []
    total = 0.0
    while True:
        total += rng.uniform(150.0, 320.0)
        if total >= end_distance:
            break
        boundaries.append(total)
    if ends_at_destination:
        boundaries.append(end_distance)
    reach = [float(np.interp(b, drive["d"], drive["t"])) for b in boundaries]
    if ends_at_destination:
        reach[-1] = end_sim
    return boundaries, reach


def _collisions(
    profile: dict,
    style: str,
    drive: dict,
    end_distance: float,
    boundaries: list[float],
    reach: list[float],
    rng: np.random.Generator,
) -> list[str]:
    """Collision lines, stratified along the run's distance so that their count follows the rate."""
    step = profile["step"]
    expected = profile["per_km"] * end_distance / 1000.0
    count = int(math.floor(expected + rng.uniform(0.15, 0.85)))
    collision_lines, seen = [], set()
    for i in range(count):
        d = end_distance * (i + rng.uniform(0.55, 0.98)) / count
        tc = float(np.interp(d, drive["d"], drive["t"]))
        segment = sum(1 for tb in reach if tb <= tc)
        seg_t = reach[segment - 1] if segment else 0.0
        seg_d = boundaries[segment - 1] if segment else 0.0
        waypoints = int((d - seg_d) // SPACING_M)
        if (segment, waypoints) in seen:
            continue
        seen.add((segment, waypoints))
        action = ACTIONS[int(rng.choice(7, p=ACTION_WEIGHTS[style]))]
        collision_lines.append(
            f"collision time ticks: {round((tc - seg_t) / step)} run_time_number: {segment} "
            f"waypoints: {waypoints} last_action: {action}"
        )
    return collision_lines


def _coach_turn(code: str, guideline: list[str], rng: np.random.Generator) -> tuple[dict, list[str]]:
    """The coach's evaluation of a driving turn (feedback and multi-alignment runs) and the
    guideline list after it."""
    good = rng.random() < (0.72 if code[0] == "M" else 0.62)
    if not good and len(guideline) < len(GUIDELINES):
        guideline.append(GUIDELINES[int(rng.integers(len(GUIDELINES)))])
        guideline = list(dict.fromkeys(guideline))
    integrated = " ".join(f"{i}. {g}" for i, g in enumerate(guideline, 1))
    coach = {
        "Evaluation": "Good" if good else "Bad",
        "Reason": "The behaviour fits the situation." if good else "The behaviour leaves too little margin.",
        "Guideline": "" if good else guideline[-1],
        "Integrated Guideline": integrated,
    }
    return coach, guideline


def _gpt_log(
    code: str, drive: dict, start: float, walls: np.ndarray, at: np.ndarray, rng: np.random.Generator
) -> list[list[str]]:
    """Rows of the GPT log: the driver agent's turns and, every third turn of feedback and
    multi-alignment runs, the coach's."""
    style = code[1]
    gpt_rows = [["time_s", "time_r", "message", "response"]]
    guideline: list[str] = []
    w, calls = rng.uniform(2.0, 6.0), 0
    span = float(walls[-1])
    while w < span - 8.0:
        k = at[min(int(np.searchsorted(walls, w)), at.size - 1)]
        action = ACTIONS[int(rng.choice(7, p=ACTION_WEIGHTS[style]))]
        situation, reasoning = SITUATIONS[action]
        message = (
            f"[PART 5] INFORMATION:\nCar_Speed: {drive['v'][k] * 3.6:.1f} km/h\nCar_Direction: LANEFOLLOW\n"
            f"Front_Vehicle_Distance: {rng.uniform(4.0, 60.0):.1f} m"
        )
        answer = json.dumps({"Situation": situation, "Reasoning": reasoning, "Action": action}, ensure_ascii=False)
        latency = rng.uniform(1.6, 5.8)
        gpt_rows.append([_datetime(start + w), _datetime(start + w + latency), message, answer])
        calls += 1
        w += latency + rng.uniform(6.0, 12.0)
        if code[0] in "FM" and calls % 3 == 0:
            coach, guideline = _coach_turn(code, guideline, rng)
            latency = rng.uniform(2.2, 6.5)
            gpt_rows.append(
                [
                    _datetime(start + w),
                    _datetime(start + w + latency),
                    f"[PART 4] DRIVING BEHAVIORS: {answer}",
                    json.dumps(coach, ensure_ascii=False),
                ]
            )
            w += latency + rng.uniform(1.0, 3.0)
    return gpt_rows


def _run(code: str, index: int, number: int, seed: int) -> dict:
    """The files of one run, as text, keyed by name."""
    profile = PROFILES[code]
    rng = np.random.default_rng([seed, number])
    step = profile["step"]
    ticks_per_wall = rng.uniform(132.0, 148.0)
    ratio = ticks_per_wall * step  # simulator seconds per wall second
    sim_duration = rng.uniform(178.0, 212.0)
    drive = _drive(profile, sim_duration + 2.0, rng)
    # logger: about once a wall-clock second
    start = EPOCH + number * 86400.0 + rng.uniform(0, 3600)
    walls = [0.0]
    while walls[-1] * ratio < sim_duration:
        walls.append(walls[-1] + 1.0 + rng.uniform(-0.02, 0.06))
    walls = np.array(walls[:-1])
    sims = walls * ratio
    at = np.minimum(np.round(sims / SIM_DT).astype(int), drive["t"].size - 1)
    end_sim = float(sims[-1])
    end_distance = float(np.interp(end_sim, drive["t"], drive["d"]))
    ends_at_destination = (code, index) == ("MC", 2)

    lines = ["timestamp,speed,throttle,brake"]
    for w, k in zip(walls, at, strict=True):
        kmh = drive["v"][k] * 3.6
        lines.append(
            f"{start + w:.6f},{'0.0' if kmh == 0 else f'{kmh:.3f}'},{drive['thr'][k]:.3f},{drive['brk'][k]:.3f}"
        )

    boundaries, reach = _destinations(drive, end_distance, end_sim, ends_at_destination, rng)
    times_lines, prev_t, prev_d = [], 0.0, 0.0
    for number_, (b, tb) in enumerate(zip(boundaries, reach, strict=True)):
        times_lines.append(
            f"run_time_number: {number_} time ticks: {round((tb - prev_t) / step)} "
            f"waypoints: {int((b - prev_d) // SPACING_M)}"
        )
        prev_t, prev_d = tb, b
    final_ticks = round((end_sim - prev_t) / step)
    collision_lines = _collisions(profile, code[1], drive, end_distance, boundaries, reach, rng)
    gpt_rows = _gpt_log(code, drive, start, walls, at, rng)

    stamp = _stamp(start)
    files = {
        f"canbus_log_{stamp}.csv": "\n".join(lines) + "\n",
        f"collision_{stamp}.txt": "".join(line + "\n" for line in collision_lines),
        f"times_{stamp}.txt": "".join(line + "\n" for line in times_lines),
        f"gpt_log_{stamp}.csv": None,
        "run.toml": f"# the world tick the framework printed when the run was stopped\nfinal_ticks = {final_ticks}\n",
    }
    if not collision_lines:
        del files[f"collision_{stamp}.txt"]  # the logger creates the file at the first collision
    if not times_lines:
        del files[f"times_{stamp}.txt"]
    if ends_at_destination:
        del files["run.toml"]
    _defects(code, index, files, gpt_rows, stamp)
    files[f"gpt_log_{stamp}.csv"] = _csv(gpt_rows)
    return files


def _defects(code: str, index: int, files: dict, gpt_rows: list, stamp: str) -> None:
    canbus = f"canbus_log_{stamp}.csv"
    if (code, index) == ("DN", 3):  # the logger was killed mid-line
        text = files[canbus]
        files[canbus] = text[: text.rstrip("\n").rfind(",") - 3]
    elif (code, index) == ("FC", 3):  # an empty log
        files[canbus] = ""
    elif (code, index) == ("DR", 2):  # one collision line garbled
        collision = f"collision_{stamp}.txt"
        lines = files[collision].splitlines()
        target = len(lines) // 2  # DR runs collide 3–5 times
        parts = lines[target].split()
        parts[3] = "73O1"
        lines[target] = " ".join(parts)
        files[collision] = "".join(line + "\n" for line in lines)
    elif (code, index) == ("FR", 2):  # NaN, a negative speed, a timestamp that goes back
        lines = files[canbus].splitlines()
        for row in (120, 121):
            fields = lines[row].split(",")
            fields[1] = "nan"
            lines[row] = ",".join(fields)
        fields = lines[300].split(",")
        fields[1] = "-0.412"
        lines[300] = ",".join(fields)
        lines[500], lines[501] = lines[501], lines[500]
        files[canbus] = "\n".join(lines) + "\n"
    elif (code, index) == ("MR", 1):  # what real answers look like
        answers = [r for r in gpt_rows[1:] if r[3].startswith('{"Situation"')]
        curly = answers[2]
        curly[3] = (
            curly[3]
            .replace('{"', "{\u201c")
            .replace('": "', "\u201d: \u201c")
            .replace('", "', "\u201d, \u201c")
            .replace('"}', "\u201d}")
        )
        answers[5][3] = "Here is my decision for this turn:\n" + answers[5][3] + "\nI will keep monitoring the road."
        answers[8][3] = "```json\n" + answers[8][3] + "\n```"
        answers[11][3] = answers[11][3][: len(answers[11][3]) // 2]
        answers[14][3] = '{"Situation": "A vehicle is merging", "Reasoning": "yield", "Action": speed_down}'


def write_runs(folder: Path, seed: int = 20240624) -> list[str]:
    """Write the synthetic runs into ``folder`` and return the files written (relative, sorted)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def put(rel: str, text: str) -> None:
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text.encode("utf-8"))
        written.append(rel)

    put("README.md", README.format(runs=RUNS_PER_CONDITION))
    put("mad-data.toml", CONFIG.format(steps="\n".join(f"{c} = {p['step']}" for c, p in PROFILES.items())))
    number = 0
    for code in PROFILES:
        for index in range(1, RUNS_PER_CONDITION + 1):
            number += 1
            for name, text in _run(code, index, number, seed).items():
                put(f"{code}/run-{index:02d}/{name}", text)
    return sorted(written)
