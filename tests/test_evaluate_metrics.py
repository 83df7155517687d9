"""Every metric of the evaluator against hand-computed values (to 1e-9)."""

import math

import pandas as pd
import pytest
from test_evaluate_support import HAND_GPT, generic_run, hand_run, write

from mad_data.evaluate import EvaluateSection, evaluate

TOL = 1e-9


def close(a, b):
    return a == pytest.approx(b, abs=TOL, rel=0)


def run_of(evaluation, run_id):
    return next(r for r in evaluation.metrics.runs if r.run_id == run_id)


@pytest.fixture()
def hand(tmp_path):
    hand_run(tmp_path, gpt=HAND_GPT)
    return tmp_path


def test_framework_run_every_metric_by_hand(hand):
    ev = evaluate(hand, EvaluateSection(minute_s=1.0))
    r = run_of(ev, "DC/hand")
    assert (r.status, r.reasons, r.notes) == ("ok", [], [])
    assert (r.format, r.time_base, r.distance_source, r.integration, r.collision_rate, r.collision_dedup) == (
        "framework",
        "sim",
        "speed",
        "trapezoid",
        "study",
        "logger",
    )
    assert (r.method, r.style, r.fixed_step_s, r.sim_clock, r.ticks, r.destinations) == (
        "demonstrations",
        "cautious",
        0.001,
        "final_ticks",
        2500,
        1,
    )
    assert close(r.sim_per_wall, 0.5)  # 2500 ticks × 0.001 s over 5 s of wall clock
    assert (r.samples, r.moving_samples) == (6, 4)
    assert close(r.wall_duration_s, 5.0) and close(r.duration_s, 2.5)
    assert close(r.moving_time_s, 1.5)  # intervals starting at the moving samples 1, 2, 4
    # trapezoid over dt = 0.5: 2.5 + 7.5 + 5 + 1.25 + 5
    assert close(r.distance_m, 21.25) and close(r.distance_speed_m, 21.25)
    assert close(r.distance_waypoints_m, 16.0)  # (7 + 1) waypoints × 2.0 m
    assert r.distance_odometer_m is None and r.distance_xy_m is None
    # collisions: tick 400 (t 0.4) and 1500 + 300 (t 1.8); the repeat at tick 450 is dropped
    assert (r.collisions_logged, r.collisions) == (3, 2)
    assert close(r.distance_to_last_collision_m, 15.75)  # 15 + 0.6 × (16.25 − 15)
    assert close(r.study_rate_denominator_m, 15.75)
    # the study rate under both distance sources: speed as above; waypoints 2 m × (7 + 1) to the last
    assert close(r.distance_to_last_collision_speed_m, 15.75) and close(
        r.collisions_per_km_study_by_speed, 2000 / 15.75
    )
    assert close(r.distance_to_last_collision_waypoints_m, 16.0)
    assert close(r.collisions_per_km_study_by_waypoints, 2000 / 16.0)
    assert close(r.collisions_per_m_study, 2 / 15.75) and close(r.collisions_per_km_study, 2000 / 15.75)
    assert close(r.collisions_per_m_whole_run, 2 / 21.25) and close(r.collisions_per_km_whole_run, 2000 / 21.25)
    # moving samples: 10, 20, 5, 15 m/s; throttle 50, 60, 20, 0 %; brake 0, 10, 0, 40 %
    assert close(r.mean_speed_mps, 12.5) and close(r.mean_throttle_pct, 32.5) and close(r.mean_brake_pct, 12.5)
    assert close(r.throttle_on_share_pct, 75.0) and close(r.brake_on_share_pct, 50.0)
    bins = [b.model_dump() for b in r.per_minute]  # minute_s = 1; the half-covered bin 2 is dropped
    assert [b["minute"] for b in bins] == [0, 1]
    assert bins[0] == {
        "minute": 0,
        "t_start_s": 0.0,
        "span_s": 1.0,
        "samples": 2,
        "moving_samples": 1,
        "mean_speed_mps": 10.0,
        "mean_throttle_pct": 50.0,
        "mean_brake_pct": 0.0,
        "distance_m": 10.0,
        "collisions": 1,
    }
    assert bins[1]["samples"] == 2 and bins[1]["moving_samples"] == 1 and bins[1]["collisions"] == 1
    assert close(bins[1]["mean_speed_mps"], 20.0) and close(bins[1]["mean_throttle_pct"], 60.0)
    assert close(bins[1]["mean_brake_pct"], 10.0) and close(bins[1]["distance_m"], 6.25)
    # the per-step and collision tables
    steps = ev.steps
    assert list(steps["t_s"]) == pytest.approx([0, 0.5, 1, 1.5, 2, 2.5], abs=TOL)
    assert list(steps["line"]) == [2, 3, 4, 5, 6, 7]
    assert list(steps["distance_m"]) == pytest.approx([0, 2.5, 10, 15, 16.25, 21.25], abs=TOL)
    assert list(steps["moving"]) == [False, True, True, False, True, True]
    assert list(steps["minute"]) == [0, 0, 1, 1, 2, 2]
    coll = ev.collisions
    assert list(coll["counted"]) == [True, False, True]
    assert list(coll["ticks"]) == [400, 450, 1800] and list(coll["waypoints"]) == [2, 2, 8]
    assert list(coll["t_s"]) == pytest.approx([0.4, 0.45, 1.8], abs=TOL)
    assert list(coll["distance_m"]) == pytest.approx([2.0, 2.25, 15.75], abs=TOL)  # 0.8 × 2.5, 0.9 × 2.5


def test_gpt_log_by_hand(hand):
    g = run_of(evaluate(hand), "DC/hand").gpt
    assert (g.answers, g.driver_answers, g.coach_answers, g.unknown_role) == (5, 2, 2, 0)
    assert (g.parsed_json, g.repaired, g.parse_failed) == (2, 2, 1)
    assert g.actions == {
        "stop": 0,
        "lane_changing_left": 0,
        "lane_changing_right": 0,
        "normal_behavior": 0,
        "maintain_speed": 0,
        "speed_up": 1,
        "speed_down": 1,
        "other": 0,
    }
    assert g.latency_n == 5 and close(g.latency_mean_s, 2.4) and close(g.latency_median_s, 2.5)
    assert close(g.latency_max_s, 4.0)
    assert (g.coach_good, g.coach_bad) == (1, 1)
    assert close(g.coach_good_bad_ratio, 1.0) and close(g.coach_good_pct, 50.0)
    assert (g.guideline_chars_first, g.guideline_chars_last, g.guideline_growth_chars) == (13, 28, 15)
    assert g.guideline_chars == [13, 28]


def test_gpt_answer_rows_keep_their_lines(hand):
    answers = evaluate(hand).answers
    assert list(answers["line"]) == [2, 3, 4, 5, 8]  # the fourth row spans lines 5–7
    assert list(answers["parse"]) == ["json", "repaired", "json", "repaired", "failed"]
    assert list(answers["role"]) == ["driver", "driver", "coach", "coach", "unknown"]
    assert (
        answers["error"].iloc[4] == "not JSON (Expecting ',' delimiter at character 39); no complete object to repair"
    )


def test_hold_integration_keep_partial_minutes_and_waypoint_distance(hand):
    ev = evaluate(
        hand, EvaluateSection(minute_s=1.0, integration="hold", partial_minutes="keep", distance_source="waypoints")
    )
    r = run_of(ev, "DC/hand")
    assert close(r.distance_speed_m, 17.5)  # 0 + 5 + 10 + 0 + 2.5
    assert close(r.distance_m, 16.0) and close(r.distance_to_last_collision_m, 16.0)  # 8 waypoints × 2 m
    assert close(r.collisions_per_m_study, 2 / 16.0)
    assert r.notes == ["waypoint distance counts the segment open at the end up to its last collision"]
    last = r.per_minute[-1]
    assert (last.minute, last.span_s, last.samples, last.moving_samples, last.collisions) == (2, 0.5, 2, 2, 0)
    assert close(last.mean_speed_mps, 10.0) and close(last.mean_throttle_pct, 10.0) and close(last.mean_brake_pct, 20.0)
    assert close(last.distance_m, 17.5 - 15.0)  # hold: 5 m/s over 0.5 s


def test_wall_time_base(hand):
    r = run_of(evaluate(hand, EvaluateSection(time_base="wall")), "DC/hand")
    assert r.time_base == "wall" and close(r.duration_s, 5.0)
    assert close(r.distance_m, 42.5)  # 5 + 15 + 10 + 2.5 + 10 over dt = 1
    # collisions at simulator 0.4 s and 1.8 s are wall 0.8 s and 3.6 s: 30 + 0.6 × 2.5
    assert close(r.distance_to_last_collision_m, 31.5) and close(r.collisions_per_m_study, 2 / 31.5)


def test_ticks_per_wall_s_and_per_condition_step(tmp_path):
    hand_run(tmp_path, meta="final_ticks = 1000\n")
    r = run_of(
        evaluate(tmp_path, EvaluateSection(fixed_step_s_by_condition={"DC": 0.002}, ticks_per_wall_s=100)), "DC/hand"
    )
    assert r.fixed_step_s == 0.002 and r.sim_clock == "ticks_per_wall_s"
    assert close(r.sim_per_wall, 0.2) and close(r.duration_s, 1.0)
    # the collision at tick 1800 is at 3.6 s of simulator time, after the last sample (1.0 s)
    assert r.status == "partial"
    assert r.reasons == [
        "DC/hand/collision_1.txt:3: collision at t = 3.600 s, after the last sample (t = 1.000 s): "
        "its distance is the run's last"
    ]


def test_without_final_ticks_the_open_segment_counts_up_to_its_last_collision(tmp_path):
    hand_run(tmp_path, meta="fixed_step_s = 0.001\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.sim_clock == "last_event" and r.ticks == 1800 and close(r.sim_per_wall, 1.8 / 5)
    assert r.status == "ok"
    assert r.notes == [
        "no final_ticks in run.toml: the segment open at the end counts up to its last collision "
        "(300 ticks), a lower bound of the simulator time"
    ]


def test_collision_dedup_and_no_collision_rules(tmp_path):
    hand_run(tmp_path)
    assert run_of(evaluate(tmp_path, EvaluateSection(collision_dedup="none")), "DC/hand").collisions == 3
    windowed = run_of(evaluate(tmp_path, EvaluateSection(collision_dedup="window", collision_window_s=0.05)), "DC/hand")
    assert windowed.collisions == 2  # 0.45 s is within 0.05 s of 0.4 s
    assert (
        run_of(
            evaluate(tmp_path, EvaluateSection(collision_dedup="window", collision_window_s=0.01)), "DC/hand"
        ).collisions
        == 3
    )
    hand_run(tmp_path, "DN/quiet", collisions=None)
    quiet = run_of(evaluate(tmp_path), "DN/quiet")
    assert (
        quiet.collisions == 0 and quiet.collisions_per_m_study == 0.0 and close(quiet.study_rate_denominator_m, 21.25)
    )
    assert quiet.notes == ["no collision*.txt: no collision (the framework's logger creates it at the first one)"]
    nulls = run_of(evaluate(tmp_path, EvaluateSection(rate_when_no_collisions="null")), "DN/quiet")
    assert (
        nulls.collisions_per_m_study is None
        and nulls.study_rate_denominator_m is None
        and nulls.collisions_per_m_whole_run == 0.0
    )
    whole = run_of(evaluate(tmp_path, EvaluateSection(collision_rate="whole_run")), "DC/hand")
    assert whole.collision_rate == "whole_run" and close(whole.collisions_per_km_whole_run, 2000 / 21.25)


def test_stationary_threshold_and_pedal_threshold(hand):
    r = run_of(evaluate(hand, EvaluateSection(stationary_speed_mps=5.0, pedal_pressed_pct=50.0)), "DC/hand")
    assert r.moving_samples == 3  # 10, 20, 15 m/s; 5 m/s is now stationary
    assert close(r.mean_speed_mps, 15.0) and close(r.mean_throttle_pct, 110 / 3)
    assert close(r.throttle_on_share_pct, 100 / 3)  # only 60 % is above 50 %


def test_generic_run_csv_and_parquet_and_the_condition_aggregate(tmp_path):
    hand_run(tmp_path)
    generic_run(tmp_path)
    ev = evaluate(tmp_path)
    g = run_of(ev, "DC/generic")
    assert (g.status, g.format, g.fixed_step_s, g.sim_per_wall) == ("ok", "generic", None, None)
    assert close(g.duration_s, 4.0) and close(g.distance_m, 30.0) and close(g.distance_odometer_m, 30.0)
    assert (g.collisions_logged, g.collisions) == (1, 1)  # the lane invasion is not a collision
    assert close(g.distance_to_last_collision_m, 20.0) and close(g.collisions_per_m_study, 0.05)
    assert close(g.mean_speed_mps, 10.0) and close(g.mean_throttle_pct, 30.0) and close(g.mean_brake_pct, 10.0)
    assert g.notes == ['collision_dedup = "logger" needs run numbers and waypoints; generic events are all counted']
    odo = run_of(evaluate(tmp_path, EvaluateSection(distance_source="odometer")), "DC/generic")
    assert close(odo.distance_m, 30.0) and close(odo.distance_to_last_collision_m, 20.0)  # 110 + 10 − 100

    c = ev.metrics.conditions[0]
    assert (c.condition, c.n_runs, c.n_scored, c.n_ok, c.n_failed) == ("DC", 2, 2, 2, 0)
    assert c.run_ids == ["DC/generic", "DC/hand"]
    assert (c.samples, c.moving_samples, c.collisions) == (9, 6, 3)
    assert close(c.mean_speed_mps, 70 / 6) and close(c.mean_throttle_pct, 190 / 6) and close(c.mean_brake_pct, 70 / 6)
    assert close(c.collisions_per_km_study, 3000 / 35.75) and close(c.study_rate_denominator_m, 35.75)
    assert close(c.collisions_per_km_whole_run, 3000 / 51.25)
    # under both distance sources: speed for both runs (15.75 + 20 m); waypoints only the framework run's
    assert close(c.collisions_per_km_study_by_speed, 3000 / 35.75)
    assert close(c.collisions_per_km_study_by_waypoints, 2000 / 16.0) and close(c.distance_waypoints_m, 16.0)
    assert close(c.distance_speed_m, 51.25) and close(c.wall_duration_s, 5.0)  # generic runs have no wall clock
    assert (
        close(c.distance_m, 51.25) and close(c.duration_s, 6.5) and close(c.moving_time_s, 1.5 + 2.0)
    )  # generic: only 12 → 14 s starts moving
    speed = c.across_runs["mean_speed_mps"]
    assert speed.n == 2 and close(speed.mean, 11.25) and close(speed.sd, math.sqrt(2 * 1.25**2))

    # the same table as Parquet gives the same figures
    (tmp_path / "DC/generic/telemetry.csv").unlink()
    pd.read_csv(
        __import__("io").StringIO(
            "t_s,speed_kmh,throttle,brake_pct,odometer_m\n10.0,0,0,0,100\n12.0,36,0.4,0,110\n14.0,36,0.2,20,130\n"
        )
    ).to_parquet(tmp_path / "DC/generic/telemetry.parquet")
    p = run_of(evaluate(tmp_path), "DC/generic")
    assert p.model_dump(exclude={"source"}) == g.model_dump(exclude={"source"})


def test_generic_xy_path_and_speed_units(tmp_path):
    write(tmp_path, "FR/xy/telemetry.csv", "t_s,speed_mps,throttle_pct,x_m,y_m\n0,1,10,0,0\n1,1,20,3,4\n2,0,0,3,4\n")
    r = run_of(evaluate(tmp_path, EvaluateSection(distance_source="xy")), "FR/xy")
    assert close(r.distance_m, 5.0) and r.mean_brake_pct is None and close(r.mean_throttle_pct, 15.0)
    assert r.notes == ["FR/xy/telemetry.csv: no brake column", "no events table: no collision"]
    assert r.status == "ok" and r.collisions == 0


def test_runs_toml_maps_files_to_conditions_and_spelled_out_folders(tmp_path):
    write(tmp_path, "logs/a.csv", (hand_run(tmp_path / "src") / "canbus_log_1.csv").read_text())
    write(tmp_path, "logs/t.txt", "run_time_number: 0 time ticks: 1500 waypoints: 7\n")
    write(
        tmp_path,
        "runs.toml",
        '[[run]]\nid = "mr-1"\ncondition = "multi-alignment-risky"\ncanbus = "logs/a.csv"\n'
        'times = "logs/t.txt"\nfixed_step_s = 0.001\nfinal_ticks = 1000\n',
    )
    import shutil

    shutil.rmtree(tmp_path / "src")
    r = run_of(evaluate(tmp_path), "mr-1")
    assert (r.condition, r.method, r.style, r.source) == ("MR", "multi-alignment", "risky", "runs.toml#mr-1")
    assert close(r.sim_per_wall, 0.5) and close(r.distance_m, 21.25) and r.collisions == 0
    spelled = tmp_path / "spelled"
    hand_run(spelled, "feedback-not-aligned/r1")
    assert run_of(evaluate(spelled), "FN/r1").condition == "FN"


def test_gzipped_framework_logs_read_the_same(tmp_path):
    import gzip

    plain = run_of(evaluate(hand_run(tmp_path / "a").parent.parent), "DC/hand")
    folder = hand_run(tmp_path / "b")
    for name in ("canbus_log_1.csv", "collision_1.txt", "times_1.txt"):
        data = (folder / name).read_bytes()
        (folder / name).unlink()
        (folder / f"{name}.gz").write_bytes(gzip.compress(data, mtime=0))
    packed = run_of(evaluate(tmp_path / "b"), "DC/hand")
    assert packed.model_dump(exclude={"source"}) == plain.model_dump(exclude={"source"})
    assert packed.distance_m == pytest.approx(21.25, abs=TOL)
