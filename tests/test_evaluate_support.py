"""Builders shared by the evaluator tests: small run folders whose every metric is known by hand.

The hand-computed framework run (``DC/hand``), wall clock 1000…1005 s, one sample a second:

    speed km/h   0   36   72    0   18   54   → m/s 0, 10, 20, 0, 5, 15
    throttle     0  .5   .6     0   .2    0
    brake        0   0   .1     1    0   .4

``times``: one destination, 1500 ticks, 7 waypoints; ``run.toml``: fixed step 0.001 s,
final_ticks 1000. Ticks 2500 × 0.001 = 2.5 s of simulator time over 5 s of wall clock:
sim_per_wall 0.5, t = 0, 0.5, …, 2.5. Collisions: tick 400 of segment 0 (t 0.4), a repeat with
the same run number and waypoints (dropped by the logger rule), tick 300 of segment 1
(1500 + 300 = 1800 ticks, t 1.8).
"""

from __future__ import annotations

from pathlib import Path

HAND_CANBUS = """timestamp,speed,throttle,brake
1000.0,0.0,0.0,0.0
1001.0,36.0,0.5,0.0
1002.0,72.0,0.6,0.1
1003.0,0.0,0.0,1.0
1004.0,18.0,0.2,0.0
1005.0,54.0,0.0,0.4
"""
HAND_TIMES = "run_time_number: 0 time ticks: 1500 waypoints: 7\n"
HAND_COLLISIONS = (
    "collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: speed_up\n"
    "collision time ticks: 450 run_time_number: 0 waypoints: 2 last_action: speed_up\n"
    "collision time ticks: 300 run_time_number: 1 waypoints: 1 last_action: maintain_speed\n"
)
HAND_META = "fixed_step_s = 0.001\nfinal_ticks = 1000\n"
HAND_GPT = (
    "time_s,time_r,message,response\n"
    "2024-06-10 09:00:00.000000,2024-06-10 09:00:02.500000,m1,"
    '"{""Situation"": ""a"", ""Reasoning"": ""b"", ""Action"": ""speed_up""}"\n'
    "2024-06-10 09:00:10.000000,2024-06-10 09:00:11.000000,m2,"
    '"{\u201cSituation\u201d: \u201ca\u201d, \u201cReasoning\u201d: \u201cb\u201d, \u201cAction\u201d: \u201cSpeed Down\u201d}"\n'
    "2024-06-10 09:00:20.000000,2024-06-10 09:00:24.000000,m3,"
    '"{""Evaluation"": ""Good"", ""Reason"": ""r"", ""Guideline"": """", ""Integrated Guideline"": ""1. Keep 10 m.""}"\n'
    '2024-06-10 09:00:30.000000,2024-06-10 09:00:33.000000,"m4\nsecond line",'
    '"Sure, here it is:\n{""Evaluation"": ""Bad"", ""Reason"": ""r"", ""Suggestion"": ""1. Keep 10 m. 2. Slow early.""}"\n'
    '2024-06-10 09:00:40.000000,2024-06-10 09:00:41.500000,m5,"{""Situation"": ""a"", ""Action"": ""speed_up"""\n'
)

#: the generic run (``DC/generic``): t 10, 12, 14 s; 0, 36, 36 km/h; odometer 100, 110, 130 m
GENERIC_TELEMETRY = (
    "t_s,speed_kmh,throttle,brake_pct,odometer_m\n10.0,0,0,0,100\n12.0,36,0.4,0,110\n14.0,36,0.2,20,130\n"
)
GENERIC_EVENTS = "t_s,type,detail\n13.0,collision,car\n13.5,lane_invasion,solid line\n"


def write(root: Path, rel: str, text: str | bytes) -> Path:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def hand_run(
    root: Path,
    rel: str = "DC/hand",
    *,
    canbus: str | None = HAND_CANBUS,
    times: str | None = HAND_TIMES,
    collisions: str | None = HAND_COLLISIONS,
    meta: str | None = HAND_META,
    gpt: str | None = None,
) -> Path:
    folder = root / rel
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in (
        ("canbus_log_1.csv", canbus),
        ("times_1.txt", times),
        ("collision_1.txt", collisions),
        ("run.toml", meta),
        ("gpt_log_1.csv", gpt),
    ):
        if text is not None:
            write(folder, name, text)
    return folder


def generic_run(root: Path, rel: str = "DC/generic") -> Path:
    folder = root / rel
    write(folder, "telemetry.csv", GENERIC_TELEMETRY)
    write(folder, "events.csv", GENERIC_EVENTS)
    return folder
