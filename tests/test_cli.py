"""The command line as a user meets it: messages, exit status, no tracebacks."""

import gzip
import subprocess
import sys

from conftest import RAW


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mad_data", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def test_validate_sample_is_clean():
    done = run("validate", RAW, "-j", "2")
    assert done.returncode == 0, done.stderr
    assert "no problems found" in done.stdout


def test_validate_names_file_and_line_of_every_problem(raw_copy):
    log = raw_copy / "can" / "D03.log.gz"
    lines = gzip.decompress(log.read_bytes()).decode().splitlines(keepends=True)
    lines[41] = "this is not a frame\n"
    lines[99] = "(1717411200.5) can0 0B4#XYZ\n"
    log.write_bytes(gzip.compress("".join(lines).encode(), mtime=0))
    roster = raw_copy / "drivers.csv"
    rows = roster.read_text().splitlines()
    rows[5] = rows[5].replace("ordinary", "(none)")  # line 6: D05; a group is the study's own word, not this
    roster.write_text("\n".join(rows) + "\n")
    done = run("validate", raw_copy, "-j", "2")
    assert done.returncode == 2
    errors = done.stderr.strip().splitlines()
    assert (
        f"error: {raw_copy}/drivers.csv:6: group: expected the name of the driver's group, the study's own word "
        "(letters, digits, '-', '_' and inner spaces, at most 40 characters; the sample uses ordinary and "
        "professional) (got '(none)')" in errors
    )
    assert any(e.startswith(f"error: {log}:42: not a candump frame") for e in errors)
    assert any(e.startswith(f"error: {log}:100: not a candump frame") for e in errors)
    assert len(errors) == 3
    assert "Traceback" not in done.stderr


def test_build_on_bad_input_exits_2_with_one_line_and_keeps_output(tmp_path, raw_copy, built):
    import shutil

    out = tmp_path / "processed"
    shutil.copytree(built, out)
    asc = raw_copy / "can" / "D02.asc.gz"
    lines = gzip.decompress(asc.read_bytes()).decode().splitlines(keepends=True)
    lines[1000] = "   55.123456 1  B4              Rx   d 8 00 11\n"  # DLC 8, two bytes
    asc.write_bytes(gzip.compress("".join(lines).encode(), mtime=0))
    before = sorted(p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file())
    done = run("build", "--raw", raw_copy, "--out", out, "--quiet", "-j", "2")
    assert done.returncode == 2
    assert done.stderr == f"error: {asc}:1001: DLC 8 but the data bytes do not follow\n"
    assert sorted(p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()) == before


def test_build_reports_a_broken_config_with_its_line(tmp_path, raw_copy):
    toml = raw_copy / "mad-data.toml"
    toml.write_text(toml.read_text().replace("rate_hz = 10.0", "rate_hz = -5"))
    done = run("build", "--raw", raw_copy, "--out", tmp_path / "out", "--quiet")
    assert done.returncode == 2
    line = 1 + toml.read_text().splitlines().index("rate_hz = -5      # tidy time base")
    assert done.stderr == f"error: {toml}:{line}: resample.rate_hz: Input should be greater than 0\n"
    assert not (tmp_path / "out").exists()


def test_missing_raw_folder_is_a_clear_error(tmp_path):
    done = run("build", "--raw", tmp_path / "nowhere", "--out", tmp_path / "out")
    assert done.returncode == 2
    assert done.stderr.startswith(f"error: {tmp_path}/nowhere/mad-data.toml: no mad-data.toml here")


def test_build_and_second_build_from_the_command_line(tmp_path):
    out = tmp_path / "processed"
    first = run("build", "--raw", RAW, "--out", out, "-j", "2")
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip() == f"{out}: updated; 27 stage(s) ran, 0 skipped"
    second = run("build", "--raw", RAW, "--out", out)
    assert second.stdout.strip() == f"{out}: unchanged; 0 stage(s) ran, 27 skipped"


def test_version():
    done = run("--version")
    assert done.returncode == 0 and done.stdout.startswith("mad-data 0.")


def test_on_bad_frame_skip_counts_the_frame_and_builds(tmp_path, raw_copy):
    import json

    log = raw_copy / "can" / "D03.log.gz"
    lines = gzip.decompress(log.read_bytes()).decode().splitlines(keepends=True)
    lines[41] = "this is not a frame\n"
    log.write_bytes(gzip.compress("".join(lines).encode(), mtime=0))
    out = tmp_path / "processed"
    failed = run("build", "--raw", raw_copy, "--out", out, "-q", "-j", "2")
    assert failed.returncode == 2 and failed.stderr.startswith(f"error: {log}:42: not a candump frame")
    done = run("build", "--raw", raw_copy, "--out", out, "-q", "-j", "2", "--on-bad-frame", "skip")
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "ingest" / "D03.json").read_text())
    assert report["bad_frames"] == 1 and report["frames_read"] == 45718


def test_validate_reads_every_interview_file(raw_copy):
    (raw_copy / "interviews" / "D09.txt").write_bytes(b"\x80\x81 not text")
    done = run("validate", raw_copy, "-q")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"error: {raw_copy}/interviews/D09.txt:1: not UTF-8 text"]
