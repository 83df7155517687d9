"""Issue 12 (safety) for ``mad-data evaluate``: hostile inputs are generated here, small, and each
is refused with its file, line and the limit named, or scored with a status and a reason; never a
traceback, never gigabytes. The full-size attacks are in ``benchmarks/hostile_evaluate.py``."""

import gzip
import json
import tracemalloc

import pytest
from test_evaluate_support import HAND_CANBUS, generic_run, hand_run, write

from mad_data.cli import evaluate_cli
from mad_data.core.errors import InputError
from mad_data.evaluate import EvaluateSection, api, batches, evaluate
from mad_data.evaluate.readers import Problems, framework

HEADER = "timestamp,speed,throttle,brake\n"
DEEP = "a = " + "[" * 600 + "]" * 600 + "\n"


def run_of(evaluation, run_id):
    return next(r for r in evaluation.metrics.runs if r.run_id == run_id)


def canbus(n, speed=lambda i: 36.0, stamp=lambda i: 1000.0 + i):
    return HEADER + "".join(f"{stamp(i):.1f},{speed(i)},0.3,0.0\n" for i in range(n))


def one_error_line(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    return lines[0]


# -- 1. bounds: what one run may claim ---------------------------------------------------------


def test_final_ticks_beyond_the_longest_run_fail_the_run_without_bins(tmp_path):
    hand_run(tmp_path, meta="fixed_step_s = 0.001\nfinal_ticks = 4294967295\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed" and r.per_minute == []
    assert r.reasons == [
        "DC/hand/run.toml: final_ticks claims 4294967295 ticks × 0.001 s = 4.29497e+06 s of "
        "simulator time, more than max_run_duration_s = 86400 s"
    ]


@pytest.mark.parametrize("ticks", [10**12, 10**18, 10**26])
def test_huge_final_ticks_fail_quickly(tmp_path, ticks):
    hand_run(tmp_path, meta=f"fixed_step_s = 0.001\nfinal_ticks = {ticks}\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed" and r.per_minute == [] and r.ticks is None
    assert r.reasons[0].startswith(f"DC/hand/run.toml: final_ticks claims {ticks} ticks")
    assert "max_run_duration_s = 86400 s" in r.reasons[0]


def test_a_collision_claiming_more_than_the_limit_names_its_line(tmp_path):
    coll = (
        "collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: a\n"
        "collision time ticks: 200000000 run_time_number: 1 waypoints: 2 last_action: b\n"
    )
    hand_run(tmp_path, collisions=coll, meta="fixed_step_s = 0.001\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed"
    assert r.reasons == [
        "DC/hand/collision_1.txt:2: the collision claims 200001500 ticks × 0.001 s = 200002 s of "
        "simulator time, more than max_run_duration_s = 86400 s"
    ]


def test_a_23_digit_tick_is_a_bad_line_not_an_overflow(tmp_path, capsys):
    coll = (
        "collision time ticks: 400 run_time_number: 0 waypoints: 2 last_action: a\n"
        "collision time ticks: 12345678901234567890123 run_time_number: 0 waypoints: 2 last_action: b\n"
    )
    hand_run(tmp_path / "runs", collisions=coll)
    ev = evaluate(tmp_path / "runs")
    r = run_of(ev, "DC/hand")
    # a bad tick with an intact run number and waypoint count: read, placed by its waypoints, and
    # here a repeat of line 1 (same run number and waypoints), so the logger rule drops it
    assert r.status == "partial" and (r.collisions_logged, r.collisions) == (2, 1)
    assert r.reasons == [
        "DC/hand/collision_1.txt:2: tick count '12345678901234567890123' is not a count; the collision counts, "
        "its time placed by its waypoints (2 in run_time_number 0)"
    ]
    assert evaluate_cli(tmp_path / "runs", tmp_path / "out", None, 1, True) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_a_huge_times_run_number_is_reported_without_listing_every_gap(tmp_path):
    hand_run(tmp_path, times="run_time_number: 9000000000000 time ticks: 15 waypoints: 7\n", collisions=None)
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial"
    assert r.reasons[0] == (
        "DC/hand/times_1.txt: no line for run_time_number 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, … "
        "(9000000000000 in all): those segments count 0 ticks and 0 waypoints"
    )


def test_segments_adding_up_beyond_64_bit_counts_fail_the_run(tmp_path):
    times = "".join(f"run_time_number: {k} time ticks: {2**53} waypoints: 1\n" for k in range(513))
    hand_run(tmp_path, times=times, collisions=None, meta="fixed_step_s = 1e-300\n")
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed"
    assert r.reasons == [
        "DC/hand/times_1.txt: the segments add up to more than 4611686018427387904 (2**62) ticks or "
        "waypoints: not counts of one run"
    ]


def test_samples_spanning_more_than_the_limit_fail_the_run(tmp_path):
    hand_run(tmp_path, canbus=canbus(301), meta=None, times=None, collisions=None)
    options = EvaluateSection(time_base="wall", max_run_duration_s=120)
    r = run_of(evaluate(tmp_path, options), "DC/hand")
    assert r.status == "failed" and r.per_minute == []
    assert r.reasons == [
        "DC/hand/canbus_log_1.csv:302: the samples span 300 s on the wall time base (lines 2–302), "
        "more than max_run_duration_s = 120 s"
    ]


def test_too_many_minute_bins_fail_the_run(tmp_path):
    hand_run(tmp_path)
    r = run_of(evaluate(tmp_path, EvaluateSection(minute_s=1e-6)), "DC/hand")
    assert r.status == "failed" and r.per_minute == []
    assert r.reasons == ["DC/hand: 2.5 s in bins of minute_s = 1e-06 s would be more than 100000 per-minute bins"]


def test_a_gzip_bomb_is_refused_at_the_inflate_limit(tmp_path):
    folder = hand_run(tmp_path, canbus=None)
    (folder / "canbus_log_1.csv.gz").write_bytes(gzip.compress((HAND_CANBUS + "1006.0,1,0,0\n" * 100_000).encode()))
    r = run_of(evaluate(tmp_path, EvaluateSection(max_inflated_bytes=100_000)), "DC/hand")
    assert r.status == "failed"
    assert r.reasons == ["DC/hand/canbus_log_1.csv.gz: inflates to more than 100000 bytes (max_inflated_bytes)"]


def _peak(function):
    tracemalloc.start()
    try:
        result = function()
        return result, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("defect", [False, True])
def test_canbus_logs_are_read_in_memory_proportional_to_the_file(tmp_path, defect):
    rows = 20_000 if defect else 200_000  # the line-by-line reader is slow under tracemalloc
    text = canbus(rows, speed=lambda i: 30 + i % 20, stamp=lambda i: 1_700_000_000 + i * 0.1)
    if defect:  # one bad line: the line-by-line reader, which names it
        text = text.replace("\n1700000100.0,", "\n1700000100.0,x", 1)
        assert "1700000100.0,x" in text
    path = write(tmp_path, "canbus_log_1.csv", text)
    problems = Problems()
    frame, peak = _peak(
        lambda: framework.read_canbus(path, "c.csv", "km/h", problems, max_speed_mps=100, max_gap_s=3600)
    )
    assert len(frame) == rows - defect and bool(problems) == defect
    size = path.stat().st_size
    assert peak < 6 * size, (peak, size)  # was ~16× with a Python object per cell


def test_the_fast_and_the_line_by_line_canbus_readers_agree(tmp_path, monkeypatch):
    text = canbus(500, speed=lambda i: f"{(i * 7.3) % 90:.3f}", stamp=lambda i: 1_700_000_000.123 + i * 0.977)
    path = write(tmp_path, "canbus_log_1.csv", text)
    fast = framework.read_canbus(path, "c.csv", "km/h", Problems(), max_speed_mps=100, max_gap_s=3600)
    monkeypatch.setattr(framework, "_canbus_fast", lambda *a: None)
    slow = framework.read_canbus(path, "c.csv", "km/h", Problems(), max_speed_mps=100, max_gap_s=3600)
    assert fast.equals(slow)


def test_runs_are_scored_in_chunks_and_their_steps_not_kept_in_memory(tmp_path, monkeypatch):
    for i in range(5):
        hand_run(tmp_path / "runs", f"DC/r{i}")
    whole = tmp_path / "whole"
    api.run_evaluation(tmp_path / "runs", whole, EvaluateSection(figures=False))
    kept = []
    real = batches._spill_steps

    def spy(result, folder):
        rel = real(result, folder)
        kept.append(result)
        return rel

    monkeypatch.setattr(api, "CHUNK_RUNS", 2)
    monkeypatch.setattr(batches, "_spill_steps", spy)
    chunked = tmp_path / "chunked"
    api.run_evaluation(tmp_path / "runs", chunked, EvaluateSection(figures=False))
    # each run's table is written where it is scored (here, in this process) and never travels back
    assert len({id(r) for r in kept}) == 5 and all(r.steps is None for r in kept)
    files = sorted(p.relative_to(whole) for p in whole.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(chunked) for p in chunked.rglob("*") if p.is_file())
    assert all((whole / f).read_bytes() == (chunked / f).read_bytes() for f in files)
    ev = evaluate(tmp_path / "runs")
    assert len(ev.steps) == 30 and set(ev.steps["condition"]) == {"DC"}
    step_dir = ev.step_dir
    del ev
    import gc

    gc.collect()
    assert not step_dir.exists()  # the temporary parts go with the result


# -- 2. symlinks out of the runs folder ---------------------------------------------------------


def test_a_symlinked_canbus_file_outside_fails_the_run(tmp_path):
    runs, outside = tmp_path / "runs", tmp_path / "elsewhere"
    folder = hand_run(runs, canbus=None)
    write(outside, "secret.csv", HAND_CANBUS)
    (folder / "canbus_log_1.csv").symlink_to(outside / "secret.csv")
    hand_run(runs, "DC/inside", canbus=None)
    write(runs, "DC/shared.csv", HAND_CANBUS)
    (runs / "DC/inside/canbus_log_1.csv").symlink_to(runs / "DC/shared.csv")  # inside: followed
    ev = evaluate(runs)
    r = run_of(ev, "DC/hand")
    assert r.status == "failed"
    assert r.reasons == [
        f"DC/hand/canbus_log_1.csv: a symbolic link to {outside / 'secret.csv'}, outside the runs "
        "folder; files found by listing a folder must be inside it"
    ]
    assert run_of(ev, "DC/inside").status == "ok"
    assert "DC/hand/canbus_log_1.csv" not in ev.metrics.provenance.inputs


def test_a_symlinked_run_folder_or_run_toml_outside_fails_the_run(tmp_path):
    runs, outside = tmp_path / "runs", tmp_path / "elsewhere"
    hand_run(outside, "x")
    (runs / "DC").mkdir(parents=True)
    (runs / "DC" / "linked").symlink_to(outside / "x")
    folder = hand_run(runs, "DC/meta", meta=None)
    write(outside, "run.toml", "final_ticks = 5\n")
    (folder / "run.toml").symlink_to(outside / "run.toml")
    ev = evaluate(runs)
    assert run_of(ev, "DC/linked").status == "failed"
    assert run_of(ev, "DC/linked").reasons == [
        f"DC/linked: a symbolic link to {outside / 'x'}, outside the runs "
        "folder; files found by listing a folder must be inside it"
    ]
    assert run_of(ev, "DC/meta").reasons == [
        f"DC/meta/run.toml: a symbolic link to {outside / 'run.toml'}, outside "
        "the runs folder; files found by listing a folder must be inside it"
    ]


def test_a_symlinked_condition_folder_outside_is_one_error_line(tmp_path, capsys):
    runs, outside = tmp_path / "runs", tmp_path / "elsewhere"
    hand_run(outside, "cond/r1")
    runs.mkdir()
    (runs / "DC").symlink_to(outside / "cond")
    with pytest.raises(InputError):
        evaluate(runs)
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 2
    assert one_error_line(capsys) == (
        f"error: {runs / 'DC'}: a symbolic link to {outside / 'cond'}, outside the runs "
        "folder; a condition folder must be inside it"
    )
    assert not (tmp_path / "out").exists()


# -- 3. silent wrong results -------------------------------------------------------------------


def test_an_impossible_speed_is_a_bad_sample_with_its_line(tmp_path):
    hand_run(tmp_path, canbus=HAND_CANBUS.replace("1002.0,72.0,", "1002.0,1e308,"))
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "partial" and r.samples == 5
    assert r.reasons == [
        "DC/hand/canbus_log_1.csv:4: speed 1e+308 km/h is above max_speed_mps = 100 m/s, not a plausible speed"
    ]
    r = run_of(evaluate(tmp_path, EvaluateSection(max_speed_mps=1e300)), "DC/hand")  # the bound raised past it
    assert r.status == "partial" and r.reasons[0].startswith("DC/hand/canbus_log_1.csv:4: speed 1e+308 km/h is above")
    with pytest.raises(ValueError, match="finite"):  # an infinite bound is refused: the options are finite
        EvaluateSection(max_speed_mps=float("inf"))


def test_an_impossible_generic_speed_is_a_bad_sample(tmp_path):
    folder = generic_run(tmp_path)
    text = (folder / "telemetry.csv").read_text().replace("12.0,36,", "12.0,1e308,")
    (folder / "telemetry.csv").write_text(text)
    r = run_of(evaluate(tmp_path), "DC/generic")
    assert r.status == "partial"
    assert r.reasons == [
        "DC/generic/telemetry.csv:3: speed 1e+308 (speed_kmh) is above max_speed_mps = 100 m/s, not a plausible speed"
    ]


def test_a_timestamp_jump_of_100_years_fails_the_run_with_its_line(tmp_path):
    jump = 100 * 365.25 * 86400
    hand_run(tmp_path, canbus=canbus(600, stamp=lambda i: 1000 + i + (jump if i >= 300 else 0)))
    r = run_of(evaluate(tmp_path), "DC/hand")
    assert r.status == "failed" and r.distance_m is None
    assert r.reasons == [
        "DC/hand/canbus_log_1.csv:302: timestamp 3155761300.000000 is 3.15576e+09 s after the "
        "previous sample's (line 301), more than max_sample_gap_s = 3600 s: the wall clock jumps, "
        "so the samples have no consistent time base"
    ]
    assert (
        run_of(evaluate(tmp_path, EvaluateSection(max_sample_gap_s=1e10, max_run_duration_s=1e12)), "DC/hand").status
        == "ok"
    )


# -- 4. tracebacks -----------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["run.toml", "runs.toml", "mad-data.toml"])
def test_toml_nested_too_deep_is_one_error_line(tmp_path, capsys, where):
    runs = tmp_path / "runs"
    if where == "run.toml":
        hand_run(runs, meta=DEEP)
        path = runs / "DC/hand/run.toml"
    else:
        hand_run(runs)
        path = write(runs, where, DEEP)
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 2
    assert one_error_line(capsys) == (
        f"error: {path}: not valid TOML: nested too deeply (tables or arrays inside each other hundreds of levels deep)"
    )
    assert not (tmp_path / "out").exists()


def test_a_csv_field_over_the_limit_fails_the_canbus_run_with_its_line(tmp_path, capsys):
    runs = tmp_path / "runs"
    hand_run(runs, canbus=HAND_CANBUS + '1006.0,"' + "9" * 140_000 + '",0,0\n')
    hand_run(runs, "DC/header", canbus='"' + "t" * 140_000 + '",speed,throttle,brake\n1,2,0,0\n')
    ev = evaluate(runs)
    assert run_of(ev, "DC/hand").reasons == [
        "DC/hand/canbus_log_1.csv:8: not readable as CSV (field larger than "
        "field limit (131072)); a field over 131072 characters is refused"
    ]
    assert run_of(ev, "DC/header").reasons == [
        "DC/header/canbus_log_1.csv:1: not readable as CSV (field larger "
        "than field limit (131072)); a field over 131072 characters is refused"
    ]
    assert evaluate_cli(runs, tmp_path / "out", None, 1, True) == 1  # nothing scored: exit 1, one line
    assert one_error_line(capsys).startswith(f"error: {runs}: no run could be scored")


def test_a_csv_field_over_the_limit_in_generic_and_gpt_logs(tmp_path):
    folder = generic_run(tmp_path)
    (folder / "telemetry.csv").write_text(
        (folder / "telemetry.csv").read_text() + '16.0,"' + "1" * 140_000 + '",0,0,0\n'
    )
    hand_run(tmp_path, gpt='time_s,time_r,message,response\n1,2,m,"' + "x" * 140_000 + '"\n')
    ev = evaluate(tmp_path)
    assert run_of(ev, "DC/generic").reasons == [
        "DC/generic/telemetry.csv:5: not readable as CSV (field larger than "
        "field limit (131072)); a field over 131072 characters is refused"
    ]
    r = run_of(ev, "DC/hand")
    assert r.status == "partial" and r.reasons[0].startswith("DC/hand/gpt_log_1.csv:2: CSV breaks off here")


def test_limits_stay_out_of_provenance_at_their_defaults_and_are_named_when_set(tmp_path):
    hand_run(tmp_path / "runs")
    limits = ("max_run_duration_s", "max_speed_mps", "max_sample_gap_s", "max_inflated_bytes")
    api.run_evaluation(tmp_path / "runs", tmp_path / "out", EvaluateSection(figures=False))
    config = json.loads((tmp_path / "out" / "metrics.json").read_text())["provenance"]["config"]
    assert not set(limits) & set(config)  # a limit only refuses input: the digest of valid runs stays
    options = EvaluateSection(figures=False, max_speed_mps=50.0)
    api.run_evaluation(tmp_path / "runs", tmp_path / "out", options)
    config = json.loads((tmp_path / "out" / "metrics.json").read_text())["provenance"]["config"]
    assert config["max_speed_mps"] == 50.0 and options.max_run_duration_s == 86400.0
