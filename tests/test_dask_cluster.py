"""The Dask executor gives exactly the local path's outputs, survives a worker that dies
mid-task, and reports a bad log as the same InputError (a LocalCluster of two workers)."""

import dataclasses
import gzip
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("distributed")

from conftest import RAW  # noqa: E402
from mad_data.core.errors import InputError  # noqa: E402
from mad_data.engine.diff import diff_outputs  # noqa: E402
from mad_data.engine.executor import DaskExecutor, run_all  # noqa: E402
from mad_data.engine.runner import run_build  # noqa: E402
from mad_data.evaluate import load_options, run_evaluation  # noqa: E402
from mad_data.study_plan.plan import plan, stage_ingest  # noqa: E402

RUNS = RAW / "runs"


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster (two single-threaded worker processes) for the whole module."""
    with DaskExecutor(jobs=2) as executor:
        executor.start()
        yield executor
    assert executor._client is None  # closed by the context


@pytest.fixture(scope="module")
def local_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "results"
    options, config = load_options(None, RUNS)
    run_evaluation(RUNS, out, options, jobs=1, config_file=config)
    return out


# -- the executor itself -----------------------------------------------------------------------------


def slow_square(x):
    time.sleep(0.05 * (5 - x))  # the first calls finish last
    return x * x


def raise_input_error(x):
    if x == 3:
        raise InputError("raw/can/D04.blf", "frame 12 of the log does not decode", line=7, field="can")
    return x


def test_results_come_back_in_argument_order(cluster):
    ticks = []
    assert run_all(slow_square, [(x,) for x in range(6)], executor=cluster, progress=lambda: ticks.append(1)) == [
        x * x for x in range(6)
    ]
    assert len(ticks) == 6


def test_an_input_error_in_a_worker_surfaces_unchanged(cluster):
    with pytest.raises(InputError) as caught:
        run_all(raise_input_error, [(x,) for x in range(5)], executor=cluster)
    error = caught.value
    assert type(error) is InputError
    assert (error.path, error.line, error.field) == ("raw/can/D04.blf", 7, "can")
    assert str(error) == "raw/can/D04.blf:7: can: frame 12 of the log does not decode"


def fail_first_else_write(x, folder):
    if x == 0:
        time.sleep(0.2)
        raise InputError("raw/can/D01.blf", "bad", line=1)
    time.sleep(1.0)
    Path(folder, str(x)).write_text("late")
    return x


def test_when_run_all_raises_no_call_is_still_running(cluster, tmp_path):
    with pytest.raises(InputError):
        run_all(fail_first_else_write, [(x, str(tmp_path)) for x in range(4)], executor=cluster)
    at_raise = sorted(p.name for p in tmp_path.iterdir())
    time.sleep(1.5)  # a call still running would write its file now
    assert sorted(p.name for p in tmp_path.iterdir()) == at_raise


# -- the build and the evaluation: the same files as the local path ---------------------------------


def test_build_on_dask_equals_the_local_build(cluster, built, tmp_path):
    out = tmp_path / "processed"
    result = run_build(RAW, out, plan, executor=cluster)
    assert len(result.ran) == 27 and result.changed
    assert diff_outputs(built, out) == []
    assert cluster._client is not None  # the module's cluster is still up: run_build did not close it


def test_evaluate_on_dask_equals_the_local_evaluation(cluster, local_results, tmp_path):
    out = tmp_path / "results"
    options, config = load_options(None, RUNS)
    result = run_evaluation(RUNS, out, options, config_file=config, executor=cluster)
    assert result.status_counts == {"ok": 20, "partial": 3, "failed": 1}
    assert diff_outputs(local_results, out) == []
    assert any(name.startswith("steps/condition=MC/run=run-01/") for name in result.files)


# -- a worker that dies mid-task -----------------------------------------------------------------------


def die_once_then_ingest(raw_dir, work_dir, tmp_dir, marker, *params):
    """The first call anywhere kills its worker process half-way through writing (no cleanup, no
    exception: as if the machine went away); every later call ingests normally."""
    marker = Path(marker)
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        Path(tmp_dir, "telemetry").mkdir(parents=True, exist_ok=True)
        Path(tmp_dir, "telemetry", "half-written").write_text("x")
        os._exit(1)
    return stage_ingest(raw_dir, work_dir, tmp_dir, *params)


def test_a_worker_killed_mid_task_is_retried_and_the_build_commits(cluster, built, tmp_path):
    marker = tmp_path / "died"

    def dying_plan(raw, config, overrides=()):
        levels = plan(raw, config, overrides)
        levels[0] = [
            dataclasses.replace(s, function=die_once_then_ingest, params=(str(marker), *s.params))
            if s.name == "ingest/D05"
            else s
            for s in levels[0]
        ]
        return levels

    dying_plan.finalize = plan.finalize

    dying_plan.load_config = plan.load_config  # the plan brings its config's loader
    out = tmp_path / "processed"
    result = run_build(RAW, out, dying_plan, executor=cluster)
    assert marker.exists()  # a worker did die
    assert len(result.ran) == 27 and result.changed
    assert diff_outputs(built, out) == []
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # nothing beside the output
    deadline = time.time() + 30  # the nanny restarts the dead worker
    while len(cluster.client.scheduler_info()["workers"]) < 2 and time.time() < deadline:
        time.sleep(0.2)


# -- a bad log on a worker ------------------------------------------------------------------------------


def break_d03(raw: Path) -> Path:
    log = raw / "can" / "D03.log.gz"
    lines = gzip.decompress(log.read_bytes()).decode().splitlines(keepends=True)
    lines[41] = "this is not a frame\n"
    log.write_bytes(gzip.compress("".join(lines).encode(), mtime=0))
    return log


def test_a_bad_log_on_a_worker_is_the_same_input_error_and_nothing_is_written(cluster, raw_copy, tmp_path):
    log = break_d03(raw_copy)
    errors = []
    for name, executor in (("local", None), ("dask", cluster)):
        out = tmp_path / name / "processed"
        with pytest.raises(InputError) as caught:
            run_build(raw_copy, out, plan, jobs=2, executor=executor)
        errors.append((type(caught.value), caught.value.path, caught.value.line, str(caught.value)))
        assert not out.exists()
        assert [p.name for p in out.parent.iterdir()] == []
    assert errors[0] == errors[1]
    assert errors[1][1:3] == (str(log), 42) and errors[1][3].startswith(f"{log}:42: not a candump frame")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True)


def test_the_command_line_prints_the_same_error_line_with_dask(raw_copy, tmp_path):
    break_d03(raw_copy)
    local = cli("build", "--raw", raw_copy, "--out", tmp_path / "a", "-j", "2")
    dask = cli("build", "--raw", raw_copy, "--out", tmp_path / "b", "-j", "2", "--executor", "dask")
    assert local.returncode == dask.returncode == 2
    assert dask.stderr == local.stderr.replace(str(tmp_path / "a"), str(tmp_path / "b"))
    assert dask.stderr.startswith(f"error: {raw_copy}/can/D03.log.gz:42: not a candump frame")
    assert "Traceback" not in dask.stderr
    assert not (tmp_path / "b").exists()


# -- the outputs, read by Dask itself ----------------------------------------------------------------


def test_dask_dataframe_reads_the_hive_partitioned_outputs(built, local_results):
    import dask.dataframe as dd

    telemetry = dd.read_parquet(built / "telemetry")
    means = telemetry.groupby("driver")["speed_mps"].mean().compute().sort_index()
    expected = {
        d: pd.read_parquet(built / "telemetry" / f"driver={d}" / "part-0.parquet")["speed_mps"].mean()
        for d in (f"D{n:02d}" for n in range(1, 25))
    }
    assert {str(k): v for k, v in means.items()} == pytest.approx(expected)
    steps = dd.read_parquet(local_results / "steps").compute()
    assert sorted(steps.columns) == sorted(
        [
            "run_id",
            "line",
            "wall_s",
            "t_s",
            "speed_mps",
            "throttle_pct",
            "brake_pct",
            "moving",
            "distance_m",
            "minute",
            "condition",
            "run",
        ]
    )
    runs = json.loads((local_results / "metrics.json").read_text())["runs"]
    assert len(steps) == sum(r["samples"] for r in runs)
    mc = steps[steps["condition"].astype(str) == "MC"]
    assert sorted(set(mc["run"].astype(str))) == ["run-01", "run-02", "run-03"]
    assert (mc["run_id"].astype(str) == "MC/" + mc["run"].astype(str)).all()
