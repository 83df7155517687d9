"""Outputs a cluster reads without the toolkit (hive-partitioned Parquet datasets), and the
executor choice, with no Dask needed: the local path never imports it."""

import subprocess
import sys

import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pytest

from conftest import RAW
from mad_data.engine.executor import DaskExecutor, ExecutorError, LocalExecutor, make_executor
from mad_data.evaluate import load_options, run_evaluation
from mad_data.evaluate.api import STEP_PART_COLUMNS, step_partition, write_steps

RUNS = RAW / "runs"
DRIVERS = [f"D{n:02d}" for n in range(1, 25)]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "results"
    options, config = load_options(None, RUNS)
    return run_evaluation(RUNS, out, options, jobs=2, config_file=config)


def test_telemetry_is_a_hive_dataset_that_pyarrow_opens(built):
    dataset = ds.dataset(built / "telemetry", format="parquet", partitioning="hive")
    names = ["driver_id", "t_s", "speed_mps", "throttle_pct", "brake_pct", "steering_deg", "driver"]
    assert dataset.schema.names == names
    table = dataset.to_table(columns=["driver", "driver_id", "speed_mps"]).to_pandas()
    assert (table["driver"].astype(str) == table["driver_id"]).all()  # the column agrees with the folder
    means = table.groupby("driver_id")["speed_mps"].mean()
    assert sorted(means.index) == DRIVERS
    for driver in DRIVERS:
        alone = pd.read_parquet(built / "telemetry" / f"driver={driver}" / "part-0.parquet")
        assert means[driver] == pytest.approx(alone["speed_mps"].mean(), rel=1e-12)
    one = dataset.to_table(filter=ds.field("driver") == "D03")
    assert one.num_rows == len(pd.read_parquet(built / "telemetry" / "driver=D03" / "part-0.parquet"))


def test_steps_are_a_hive_dataset_one_file_per_scored_run(results):
    out = results.out_dir
    parts = sorted(p.relative_to(out).as_posix() for p in (out / "steps").rglob("*") if p.is_file())
    with_samples = [r for r in results.metrics.runs if r.samples]
    assert parts == sorted(step_partition(r.condition, r.run_id) for r in with_samples)
    assert "steps/condition=MC/run=run-01/part-0.parquet" in parts and len(parts) == 23  # FC/run-03 failed
    assert not (out / "steps.parquet").exists()
    partitioning = ds.partitioning(pa.schema([("condition", pa.string()), ("run", pa.string())]), flavor="hive")
    dataset = ds.dataset(out / "steps", format="parquet", partitioning=partitioning)
    assert dataset.schema.names == [*STEP_PART_COLUMNS, "condition", "run"]
    table = dataset.to_table().to_pandas()
    assert len(table) == sum(r.samples for r in results.metrics.runs)
    assert (table["run_id"] == table["condition"] + "/" + table["run"]).all()
    mc = dataset.to_table(filter=(ds.field("condition") == "MC") & ds.field("moving")).to_pandas()
    assert set(mc["run"]) == {"run-01", "run-02", "run-03"}
    for run in with_samples:  # every file holds that run's rows in line order, the same types
        part = pd.read_parquet(out / step_partition(run.condition, run.run_id))
        assert list(part.columns) == STEP_PART_COLUMNS and len(part) == run.samples
        assert (part["run_id"] == run.run_id).all() and part["line"].is_monotonic_increasing
        assert pa.Schema.from_pandas(part, preserve_index=False).equals(
            pa.Schema.from_pandas(pd.read_parquet(out / parts[0]), preserve_index=False)
        )


def test_run_ids_that_are_not_path_safe_are_uri_encoded_and_read_back(tmp_path):
    assert step_partition("MR", "MR/run-01") == "steps/condition=MR/run=run-01/part-0.parquet"
    assert step_partition("MR", "MR 2024/03") == "steps/condition=MR/run=MR%202024%2F03/part-0.parquet"
    steps = pd.DataFrame(
        {
            "run_id": ["MR 2024/03"] * 2,
            "condition": ["MR"] * 2,
            "line": [2, 3],
            "wall_s": [None, None],
            "t_s": [0.0, 1.0],
            "speed_mps": [1.0, 2.0],
            "throttle_pct": [5.0, 6.0],
            "brake_pct": [0.0, 0.0],
            "moving": [True, True],
            "distance_m": [0.0, 1.5],
            "minute": [0, 0],
        }
    )
    assert write_steps(steps, tmp_path) == ["steps/condition=MR/run=MR%202024%2F03/part-0.parquet"]
    table = ds.dataset(tmp_path / "steps", format="parquet", partitioning="hive").to_table().to_pandas()
    assert list(table["run"]) == ["MR 2024/03"] * 2
    assert str(table["wall_s"].dtype) == "float64"  # all-missing stays a float column


def test_pandas_reads_the_telemetry_folder_with_driver_ids(built):
    whole = pd.read_parquet(built / "telemetry")
    parts = {d: pd.read_parquet(built / "telemetry" / f"driver={d}" / "part-0.parquet") for d in DRIVERS}
    assert len(whole) == sum(len(p) for p in parts.values())
    assert sorted(whole["driver_id"].unique()) == DRIVERS
    assert all((p["driver_id"] == d).all() for d, p in parts.items())


def test_duckdb_reads_both_datasets_as_documented(built, results):
    duckdb = pytest.importorskip("duckdb")
    rows = duckdb.sql(
        f"SELECT driver, avg(speed_mps) FROM read_parquet('{built}/telemetry/*/*.parquet', "
        "hive_partitioning=true) GROUP BY driver ORDER BY driver"
    ).fetchall()
    assert [r[0] for r in rows] == DRIVERS
    d03 = pd.read_parquet(built / "telemetry" / "driver=D03" / "part-0.parquet")["speed_mps"].mean()
    assert dict(rows)["D03"] == pytest.approx(d03, rel=1e-12)
    steps = duckdb.sql(
        f"SELECT condition, count(*) FROM read_parquet('{results.out_dir}/steps/*/*/*.parquet', "
        "hive_partitioning=true) GROUP BY condition ORDER BY condition"
    ).fetchall()
    assert sum(n for _, n in steps) == sum(r.samples for r in results.metrics.runs)
    assert [c for c, _ in steps] == sorted(["DC", "DN", "DR", "FC", "FN", "FR", "MC", "MR"])


def test_executor_choice_is_validated():
    assert isinstance(make_executor("local", 3), LocalExecutor) and make_executor("local", 3).jobs == 3
    assert isinstance(make_executor("dask", 2, "tcp://10.0.0.1:8786"), DaskExecutor)
    with pytest.raises(ExecutorError, match="expected one of local, dask, got 'spark'"):
        make_executor("spark")
    with pytest.raises(ExecutorError, match="--scheduler needs --executor dask"):
        make_executor("local", 2, "tcp://10.0.0.1:8786")


def test_dask_missing_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were not installed
    with pytest.raises(ExecutorError, match=r"pip install '\.\[dask\]'"):
        DaskExecutor(jobs=1).start()


def test_bad_executor_options_on_the_command_line(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True)

    done = run("build", "--raw", RAW, "--out", tmp_path / "out", "--executor", "spark")
    assert (done.returncode, done.stderr) == (2, "error: --executor: expected one of local, dask, got 'spark'\n")
    done = run("evaluate", RUNS, "--out", tmp_path / "res", "--scheduler", "tcp://127.0.0.1:1")
    assert (done.returncode, done.stderr) == (2, "error: --scheduler needs --executor dask\n")
    assert not (tmp_path / "out").exists() and not (tmp_path / "res").exists()


def test_the_local_path_never_imports_dask(tmp_path):
    code = f"""
import sys
from mad_data.cli import app
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan
from mad_data.evaluate.api import run_evaluation
from mad_data.engine.executor import make_executor, run_all
run_build({str(RAW)!r}, {str(tmp_path / "processed")!r}, plan, jobs=2)
assert run_all(abs, [(-1,), (-2,)], executor=make_executor("local", 2)) == [1, 2]
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("dask", "distributed"))
print(loaded)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
