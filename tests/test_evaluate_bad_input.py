"""Bad input: every defective run is reported with its status and reason and counted in the
denominators; bad config or layout is one `error: <path>:<line>: <message>` line and exit 2."""

import json

import pytest
from test_evaluate_support import HAND_CANBUS, hand_run, write

from mad_data.cli import evaluate_cli
from mad_data.evaluate import EvaluateSection, evaluate


def run_of(evaluation, run_id):
    return next(r for r in evaluation.metrics.runs if r.run_id == run_id)


def lines_replaced(text: str, replacements: dict[int, str]) -> str:
    lines = text.splitlines()
    for number, line in replacements.items():
        lines[number - 1] = line
    return "\n".join(lines) + "\n"


def test_missing_empty_and_header_only_logs_fail_but_stay_counted(tmp_path):
    hand_run(tmp_path, "DC/good")
    hand_run(tmp_path, "DC/missing", canbus=None)
    hand_run(tmp_path, "DC/empty", canbus="")
    hand_run(tmp_path, "DC/header", canbus="timestamp,speed,throttle,brake\n")
    hand_run(tmp_path, "DC/one", canbus="timestamp,speed,throttle,brake\n1000.0,10,0.1,0\n")
    ev = evaluate(tmp_path)
    reasons = {r.run_id: (r.status, r.reasons) for r in ev.metrics.runs}
    assert reasons["DC/missing"] == (
        "failed",
        ["DC/missing: no telemetry: expected canbus_log*.csv (framework) or telemetry*.csv|.parquet (generic)"],
    )
    assert reasons["DC/empty"] == ("failed", ["DC/empty/canbus_log_1.csv: empty log (0 bytes)"])
    assert reasons["DC/header"] == ("failed", ["DC/header/canbus_log_1.csv: no valid samples"])
    assert reasons["DC/one"] == ("failed", ["DC/one/canbus_log_1.csv: one valid sample: no time span to score"])
    assert reasons["DC/good"] == ("ok", [])
    failed = run_of(ev, "DC/empty")
    assert failed.mean_speed_mps is None and failed.distance_m is None and failed.collisions_per_m_study is None
    c = ev.metrics.conditions[0]
    assert (c.n_runs, c.n_scored, c.n_ok, c.n_partial, c.n_failed) == (5, 1, 1, 0, 4)
    assert c.mean_speed_mps == pytest.approx(12.5, abs=1e-9)  # the failed runs add no samples
    assert ev.metrics.status_counts == {"ok": 1, "partial": 0, "failed": 4}


def test_non_monotonic_nan_negative_and_unparseable_samples_are_skipped_and_named(tmp_path):
    canbus = lines_replaced(
        HAND_CANBUS, {3: "1001.0,nan,0.5,0.0", 4: "1002.0,-72.0,0.6,0.1", 6: "1002.5,18.0,0.2,0.0", 7: "1005.0,54.0"}
    )
    canbus += "1004.5,1.0,1.5,0.0\n1006.0,36.0,0.1,0.0\n1006.0,36.0,0.1,0.0\n"
    hand_run(tmp_path, canbus=canbus)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial"
    assert r.reasons == [
        "DC/hand/canbus_log_1.csv:3: speed is nan",
        "DC/hand/canbus_log_1.csv:4: negative speed -72 km/h",
        "DC/hand/canbus_log_1.csv:6: timestamp 1002.500000 is not after the previous sample's 1003.000000 (line 5) "
        "(2 such lines: 6, 10)",
        "DC/hand/canbus_log_1.csv:7: expected 4 comma-separated fields (timestamp,speed,throttle,brake), got 2: '1005.0,54.0'",
        "DC/hand/canbus_log_1.csv:8: throttle 1.5 outside 0–1",
    ]
    assert r.samples == 3  # lines 2, 5 and 9
    assert r.wall_duration_s == pytest.approx(6.0, abs=1e-9)


def test_a_timestamp_that_goes_back_is_dropped_with_the_line_it_follows(tmp_path):
    canbus = lines_replaced(HAND_CANBUS, {4: "1000.5,72.0,0.6,0.1"})
    hand_run(tmp_path, canbus=canbus)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial" and r.samples == 5
    assert r.reasons == [
        "DC/hand/canbus_log_1.csv:4: timestamp 1000.500000 is not after the previous sample's 1001.000000 (line 3)"
    ]


def test_repeated_defects_are_grouped_with_their_lines(tmp_path):
    rows = ["timestamp,speed,throttle,brake"] + [f"{1000 + i}.0,{'nan' if i % 2 else 10},0.1,0" for i in range(16)]
    hand_run(tmp_path, canbus="\n".join(rows) + "\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.reasons == ["DC/hand/canbus_log_1.csv:3: speed is nan (8 such lines: 3, 5, 7, 9, 11, …)"]
    assert r.samples == 8


def test_unparseable_collision_and_times_lines(tmp_path):
    hand_run(
        tmp_path,
        times="run_time_number: 0 time ticks: 1500 waypoints: 7\nrun_time_number: 1 time tics: 9\n",
        collisions="collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: speed_up\n"
        "collision time ticks: 73O1 run_time_number: 1 waypoints: 4O last_action: speed_up\n\n"
        "collision time ticks: 300 run_time_number: 1 waypoints: 1 last_action: stop other_actor_type: walker\n",
    )
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial"
    assert r.reasons == [
        "DC/hand/times_1.txt:2: not a times line (expected `run_time_number: <int> time ticks: <int> waypoints: <int>`): "
        "'run_time_number: 1 time tics: 9'",
        "DC/hand/collision_1.txt:2: not a collision line (expected `collision time ticks: <int> run_time_number: <int> "
        "waypoints: <int> last_action: <text>`): 'collision time ticks: 73O1 run_time_number: 1 waypoints: 4O '",
    ]
    assert (r.collisions_logged, r.collisions, r.destinations) == (2, 2, 1)
    assert r.distance_to_last_collision_m == pytest.approx(15.75, abs=1e-9)


def test_a_collision_with_a_bad_tick_counts_placed_by_its_waypoints(tmp_path):
    """Segment 0 lasted 1500 ticks over 7 waypoints, with a readable collision at (2 waypoints,
    tick 400): the garbled line at 5 waypoints lies between (2, 400) and (7, 1500), so its tick is
    400 + 3/5 × 1100 = 1060, t = 1.06 s on the hand run's clock (fixed step 0.001)."""
    hand_run(
        tmp_path,
        collisions="collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: speed_up\n"
        "collision time ticks: 1O6O run_time_number: 0 waypoints: 5 last_action: speed_down\n"
        "collision time ticks: 300 run_time_number: 1 waypoints: 1 last_action: maintain_speed\n",
    )
    ev = evaluate(tmp_path)
    r = run_of(ev, "DC/hand")
    assert r.status == "partial"
    assert r.reasons == [
        "DC/hand/collision_1.txt:2: tick count '1O6O' is not a count; the collision counts, its time placed by "
        "its waypoints (5 in run_time_number 0)"
    ]
    assert (r.collisions_logged, r.collisions) == (3, 3)
    rows = ev.collisions.set_index("line")
    assert rows.loc[2, "ticks"] == 1060 and rows.loc[2, "t_s"] == pytest.approx(1.06, abs=1e-12)
    assert rows.loc[2, "waypoints"] == 5 and bool(rows.loc[2, "ticks_from_waypoints"])
    assert not rows.loc[1, "ticks_from_waypoints"] and not rows.loc[3, "ticks_from_waypoints"]


def test_gpt_log_defects_do_not_lose_the_run(tmp_path):
    hand_run(
        tmp_path,
        gpt="time_s,time_r,message,response\nnot a time,2024-06-10 09:00:01,m,{}\n"
        '2024-06-10 09:00:05,2024-06-10 09:00:04,m,"{""Action"": ""stop""}"\nonly,three,fields\n',
    )
    hand_run(tmp_path, "DN/nogpt", gpt="")
    ev = evaluate(tmp_path)
    r = run_of(ev, "DC/hand")
    assert r.status == "partial"
    assert r.reasons == [
        "DC/hand/gpt_log_1.csv:2: time_s/time_r are not datetimes: 'not a time', '2024-06-10 09:00:01'",
        "DC/hand/gpt_log_1.csv:3: answer received 1.000 s before it was sent",
        "DC/hand/gpt_log_1.csv:4: expected 4 fields (time_s,time_r,message,response), got 3",
    ]
    assert r.gpt.answers == 2 and r.gpt.latency_n == 0 and r.gpt.actions["stop"] == 1
    assert r.distance_m == pytest.approx(21.25, abs=1e-9)  # the driving is scored all the same
    assert run_of(ev, "DN/nogpt").reasons == ["DN/nogpt/gpt_log_1.csv: empty gpt log"]


def test_on_bad_input_fail_fails_the_run_at_the_first_defect(tmp_path):
    hand_run(tmp_path, canbus=lines_replaced(HAND_CANBUS, {5: "1003.0,oops,0.0,1.0"}))
    r = run_of(evaluate(tmp_path, EvaluateSection(on_bad_input="fail")), "DC/hand")
    assert (r.status, r.reasons) == ("failed", ["DC/hand/canbus_log_1.csv:5: speed is not a number: 'oops'"])


def test_missing_collision_log_fail_and_two_canbus_logs(tmp_path):
    hand_run(tmp_path, collisions=None)
    r = run_of(evaluate(tmp_path, EvaluateSection(missing_collision_log="fail")), "DC/hand")
    assert (r.status, r.reasons) == ("failed", ['DC/hand: no collision*.txt (missing_collision_log = "fail")'])
    write(tmp_path, "DC/hand/canbus_log_2.csv", HAND_CANBUS)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed"
    assert r.reasons == [
        "DC/hand: 2 files match canbus_log*.csv (canbus_log_1.csv, canbus_log_2.csv); a run "
        "folder holds one (map files to runs in runs.toml)"
    ]


def test_no_ticks_means_no_simulator_clock(tmp_path):
    hand_run(tmp_path, times=None, collisions=None, meta=None)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial" and r.duration_s is None and r.distance_m is None and r.per_minute == []
    assert r.mean_speed_mps == pytest.approx(12.5, abs=1e-9)  # the means need no clock
    assert r.reasons == [
        "DC/hand: no simulator ticks (no destination, no collision, no final_ticks in run.toml): "
        "simulator time unknown, so no duration, distance or per-minute means (set final_ticks, "
        'ticks_per_wall_s or time_base = "wall")'
    ]
    assert run_of(evaluate(tmp_path, EvaluateSection(time_base="wall")), "DC/hand").status == "ok"


# -- the command ----------------------------------------------------------------------------------


def test_cli_scores_and_writes_and_says_what_is_not_ok(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs)
    hand_run(runs, "MR/empty", canbus="")
    out = tmp_path / "out"
    assert evaluate_cli(runs, out, None, 1, False) == 0
    captured = capsys.readouterr()
    assert captured.err == "failed: MR/empty: MR/empty/canbus_log_1.csv: empty log (0 bytes)\n"
    assert captured.out == f"{out}: 2 run(s) in 2 condition(s): 1 ok, 0 partial, 1 failed (default options)\n"
    metrics = json.loads((out / "metrics.json").read_text())
    assert [r["status"] for r in metrics["runs"]] == ["ok", "failed"]
    assert metrics["missing_conditions"] == ["DN", "DR", "FC", "FN", "FR", "MC"]
    assert not list(tmp_path.glob(".out.evaluating-*"))


def test_cli_exits_1_when_nothing_could_be_scored_but_writes_the_reasons(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs, canbus="")
    out = tmp_path / "out"
    assert evaluate_cli(runs, out, None, 1, True) == 1
    assert capsys.readouterr().err == (
        f"error: {runs}: no run could be scored; see {out}/metrics.json for each run's reason\n"
    )
    assert json.loads((out / "metrics.json").read_text())["status_counts"] == {"ok": 0, "partial": 0, "failed": 1}


@pytest.mark.parametrize(
    "layout, message",
    [
        (
            {"XX/r1/canbus_log.csv": HAND_CANBUS},
            "{runs}/XX: not a condition folder; expected DC, DN, DR, FC, FN, FR, MC, MR (or <method>-<style>, e.g. "
            "demonstrations-cautious)",
        ),
        (
            {"README.md": "nothing"},
            "{runs}: no runs here: expected <condition>/<run>/ folders (DC, DN, DR, FC, FN, FR, MC, "
            "MR (or <method>-<style>, e.g. demonstrations-cautious)) or a runs.toml",
        ),
        (
            {"DC/r1/canbus_log.csv": HAND_CANBUS, "DC/r1/run.toml": "fixed_step_s = 0.001\nfinal_tick = 5\n"},
            "{runs}/DC/r1/run.toml:2: final_tick: unknown key; expected fixed_step_s, final_ticks",
        ),
        (
            {"DC/r1/canbus_log.csv": HAND_CANBUS, "DC/r1/run.toml": "final_ticks = -3\n"},
            "{runs}/DC/r1/run.toml:1: final_ticks: expected a whole number of ticks ≥ 0, got -3",
        ),
        (
            {
                "runs.toml": '[[run]]\nid = "a"\ncondition = "DC"\ncanbus = "a.csv"\n\n[[run]]\nid = "b"\ncondition = "MN"\n'
            },
            "{runs}/runs.toml:8: condition: 'MN' is not a condition; expected DC, DN, DR, FC, FN, FR, MC, MR (or "
            "<method>-<style>, e.g. demonstrations-cautious)",
        ),
        (
            {"runs.toml": '[[run]]\nid = "a"\ncondition = "DC"\ncanbus = "a.csv"\ncanbsu = "b.csv"\n'},
            "{runs}/runs.toml:5: canbsu: Extra inputs are not permitted",
        ),
        (
            {"runs.toml": '[[run]]\nid = "a"\ncondition = "DC"\ncanbus = "../a.csv"\n'},
            "{runs}/runs.toml:4: canbus: '../a.csv' leaves the raw folder; expected a path inside it (no '..' or link "
            "out of it)",
        ),
        (
            {
                "DC/r1/canbus_log.csv": HAND_CANBUS,
                "mad-data.toml": '[evaluate]\ntime_base = "sim"\nfixed_step = 0.001\n',
            },
            "{runs}/mad-data.toml:3: evaluate.fixed_step: Extra inputs are not permitted",
        ),
        (
            {
                "DC/r1/canbus_log.csv": HAND_CANBUS,
                "mad-data.toml": "[evaluate.fixed_step_s_by_condition]\nMN = 0.001\n",
            },
            "{runs}/mad-data.toml:1: evaluate.fixed_step_s_by_condition: unknown condition 'MN'; expected one of DC, DN, DR, "
            "FC, FN, FR, MC, MR",
        ),
    ],
)
def test_cli_bad_layout_or_config_is_one_line_and_exit_2(tmp_path, capsys, layout, message):
    runs = tmp_path / "runs"
    for rel, text in layout.items():
        write(runs, rel, text)
    out = tmp_path / "out"
    assert evaluate_cli(runs, out, None, 1, True) == 2
    err = capsys.readouterr().err
    assert err == f"error: {message.format(runs=runs)}\n"
    assert "Traceback" not in err and not out.exists()


def test_cli_keeps_the_previous_output_when_input_is_bad_and_refuses_foreign_folders(tmp_path, capsys):
    runs, out = tmp_path / "runs", tmp_path / "out"
    hand_run(runs)
    assert evaluate_cli(runs, out, None, 1, True) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    write(runs, "ZZ/x/canbus_log.csv", HAND_CANBUS)
    assert evaluate_cli(runs, out, None, 1, True) == 2
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    foreign = tmp_path / "home"
    write(foreign, "thesis.tex", "precious")
    (runs / "ZZ/x/canbus_log.csv").unlink()
    (runs / "ZZ/x").rmdir()
    (runs / "ZZ").rmdir()
    assert evaluate_cli(runs, foreign, None, 1, True) == 2
    assert (foreign / "thesis.tex").read_text() == "precious"
    assert evaluate_cli(runs, runs / "results", None, 1, True) == 2
    err = capsys.readouterr().err.splitlines()
    assert (
        err[-2] == f"error: {foreign}: exists and is not an evaluation output (no .mad-data-output.json); evaluate "
        "replaces its --out whole, so it writes only into an empty or a new folder or an earlier output of its "
        "own. Choose another --out or pass --force"
    )
    assert err[-1] == f"error: {runs}/results: is inside the runs folder {runs}; write the results elsewhere"


def test_cli_reads_a_given_config_file(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs)
    config = write(tmp_path, "study.toml", '[study]\nname = "x"\n\n[evaluate]\ncollision_rate = "whole_run"\n')
    assert evaluate_cli(runs, tmp_path / "out", config, 1, False) == 0
    assert capsys.readouterr().out.endswith(f"(from {config})\n")
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["provenance"]["config"]["collision_rate"] == "whole_run"
    assert metrics["provenance"]["config_file"] == "study.toml"
    assert metrics["runs"][0]["collision_rate"] == "whole_run"
    assert metrics["runs"][0]["collisions_per_m_whole_run"] == pytest.approx(2 / 21.25, abs=1e-12)
    assert evaluate_cli(runs, tmp_path / "out2", tmp_path / "nope.toml", 1, True) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'nope.toml'}: no such config file\n"
