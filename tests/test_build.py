"""The build: outputs, manifest, skipping, atomic commit."""

import json
import os
import shutil

import pandas as pd
import pytest

from conftest import PROCESSED, RAW
from mad_data.core.errors import InputError
from mad_data.engine.diff import diff_outputs
from mad_data.engine.runner import run_build, sha256_file
from mad_data.study_plan.plan import plan


def snapshot(folder):
    """(path, inode, mtime, bytes hash) of every file: detects rewrites, not just changes."""
    return {
        p.relative_to(folder).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns, sha256_file(p))
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_fresh_build_equals_the_committed_processed_folder(built):
    assert diff_outputs(PROCESSED, built) == []


def test_build_writes_telemetry_driver_table_and_manifest(built):
    drivers = pd.read_csv(built / "drivers.csv")
    assert list(drivers.driver_id) == [f"D{n:02d}" for n in range(1, 25)]
    assert (drivers.groupby("group").size().to_dict()) == {"ordinary": 16, "professional": 8}
    telemetry = pd.read_parquet(built / "telemetry" / "driver=D03" / "part-0.parquet")
    assert list(telemetry.columns) == ["driver_id", "t_s", "speed_mps", "throttle_pct", "brake_pct", "steering_deg"]
    assert set(telemetry["driver_id"]) == {"D03"}
    assert telemetry["t_s"].diff().dropna().round(9).unique().tolist() == [0.1]
    manifest = json.loads((built / "manifest.json").read_text())
    assert sorted(manifest["stages"]) == ["demonstrations", "drivers"] + [f"ingest/D{n:02d}" for n in range(1, 25)] + [
        "report"
    ]
    stage = manifest["stages"]["ingest/D03"]
    assert stage["inputs"] == {
        "can/D03.log.gz": sha256_file(RAW / "can" / "D03.log.gz"),
        "can/vehicle.dbc": sha256_file(RAW / "can" / "vehicle.dbc"),
    }
    for rel, digest in stage["outputs"].items():
        assert sha256_file(built / rel) == digest
    assert {"mad-data", "python-can", "cantools", "pyarrow"} <= set(manifest["tool_versions"])


def test_sample_reproduces_the_studys_driver_means(built):
    drivers = pd.read_csv(built / "drivers.csv").set_index("driver_id")
    assert drivers.mean_speed_mps.mean() == pytest.approx(6.40, abs=5e-6)
    assert drivers.mean_throttle_pct.mean() == pytest.approx(23.09, abs=5e-6)
    published = {
        "D03": (7.73, 29.09),
        "D11": (7.50, 24.42),
        "D17": (7.41, 24.37),
        "D08": (5.15, 21.00),
        "D20": (5.28, 21.34),
    }
    for driver, (speed, throttle) in published.items():
        assert f"{drivers.loc[driver, 'mean_speed_mps']:.2f}" == f"{speed:.2f}"
        assert drivers.loc[driver, "mean_speed_mps"] == pytest.approx(speed, abs=1e-5)
        assert drivers.loc[driver, "mean_throttle_pct"] == pytest.approx(throttle, abs=1e-5)
    deviation = (drivers.mean_speed_mps / drivers.mean_speed_mps.mean() - 1) * 100
    assert [f"{deviation[d]:+.2f}" for d in ("D03", "D11", "D17", "D08", "D20")] == [
        "+20.78",
        "+17.19",
        "+15.78",
        "-19.53",
        "-17.50",
    ]


def test_second_build_skips_every_stage_and_touches_no_file(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before = snapshot(out)
    result = run_build(RAW, out, plan, jobs=1)
    assert result.ran == [] and len(result.skipped) == 27 and result.changed is False
    assert snapshot(out) == before


def test_changed_log_reruns_only_that_driver(tmp_path, raw_copy, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    # same frames, different bytes: recompress D05's log. Its ingest reruns and writes the same
    # telemetry, so the driver table, whose inputs are unchanged, is not rebuilt.
    import gzip

    path = raw_copy / "can" / "D05.asc.gz"
    text = gzip.decompress(path.read_bytes())
    path.write_bytes(gzip.compress(text, compresslevel=1, mtime=0))
    result = run_build(raw_copy, out, plan, jobs=1)
    assert result.ran == ["ingest/D05"]
    assert len(result.skipped) == 26
    assert diff_outputs(PROCESSED, out) == ["manifest.json: stages, inputs, config or text outputs differ"]


def test_config_change_reruns_only_dependent_stages(tmp_path, raw_copy, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    toml = raw_copy / "mad-data.toml"
    toml.write_text(toml.read_text().replace('stationary = "include"', 'stationary = "exclude"'))
    result = run_build(raw_copy, out, plan, jobs=1)
    assert result.ran == ["drivers", "demonstrations", "report"]  # the table changed, so what reads it reruns
    table = pd.read_csv(out / "drivers.csv")
    assert set(table.stationary) == {"exclude"}
    committed = pd.read_csv(PROCESSED / "drivers.csv")
    assert (table.mean_speed_mps > committed.mean_speed_mps).all()  # stops no longer count
    assert (table.samples_used < committed.samples_used).all()


def test_failed_build_leaves_previous_output_untouched(tmp_path, raw_copy, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before = snapshot(out)
    (raw_copy / "can" / "D04.blf").write_bytes((raw_copy / "can" / "D04.blf").read_bytes()[:5000])
    with pytest.raises(InputError) as caught:
        run_build(raw_copy, out, plan, jobs=2)
    assert caught.value.path.endswith("D04.blf")
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".processed.building")] == []


def test_interrupted_commit_is_put_back(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    os.rename(out, tmp_path / ".processed.previous")  # killed between the two renames
    result = run_build(RAW, out, plan, jobs=1)
    assert result.ran == [] and diff_outputs(PROCESSED, out) == []
    assert not (tmp_path / ".processed.previous").exists()


def test_killed_build_leaves_previous_output_untouched(tmp_path, raw_copy, built):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before = snapshot(out)
    toml = raw_copy / "mad-data.toml"
    toml.write_text(toml.read_text().replace("rate_hz = 10.0", "rate_hz = 20.0"))  # every stage reruns
    process = subprocess.Popen(
        [sys.executable, "-m", "mad_data", "build", "--raw", str(raw_copy), "--out", str(out), "-j", "1", "--quiet"]
    )
    deadline = time.time() + 60
    while not list(tmp_path.glob(".processed.building-*/telemetry")) and time.time() < deadline:
        time.sleep(0.05)  # wait until the build is mid-way: a stage has been committed to staging
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL
    assert snapshot(out) == before
    # the next build cleans up after the killed one and then commits
    result = run_build(raw_copy, out, plan, jobs=2)
    assert len(result.ran) == 27
    assert list(tmp_path.glob(".processed.building-*")) == []
    assert len(pd.read_parquet(out / "telemetry" / "driver=D01" / "part-0.parquet")) > 17000  # 20 Hz now


def test_second_build_while_one_runs_fails_clearly(tmp_path):
    from mad_data.core.errors import BuildLockedError
    from mad_data.engine.lock import OutputLock

    out = tmp_path / "processed"
    with (
        OutputLock(tmp_path / ".processed.lock"),
        pytest.raises(BuildLockedError, match="another build is writing"),
    ):
        run_build(RAW, out, plan, jobs=1)
    assert not out.exists()


def test_per_driver_channel_map_reruns_only_that_driver(tmp_path, raw_copy, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    toml = raw_copy / "mad-data.toml"
    toml.write_text(
        toml.read_text() + '\n[can.drivers.D07.channels.speed_mps]\nsignal = "VEHICLE_SPEED.WHEEL_SPEED_FL"\n'
    )
    result = run_build(raw_copy, out, plan, jobs=1)
    assert result.ran == ["ingest/D07", "drivers", "demonstrations", "report"]
    changed = [p for p in diff_outputs(PROCESSED, out) if p.endswith(".parquet: table content differs")]
    assert changed == [
        "drivers.parquet: table content differs",
        "telemetry/driver=D07/part-0.parquet: table content differs",
    ]
    wheel = pd.read_parquet(out / "telemetry" / "driver=D07" / "part-0.parquet")["speed_mps"]
    body = pd.read_parquet(PROCESSED / "telemetry" / "driver=D07" / "part-0.parquet")["speed_mps"]
    assert (wheel - body).abs().max() <= 3 * 0.01 / 3.6 + 1e-12  # the wheel sensor is within 3 LSB
