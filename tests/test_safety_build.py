"""The build's output folder: no --out removes what is not an earlier build's, killed builds leave no
process and no lock behind, and an unwritable output is one error line."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import PROCESSED, RAW
from mad_data.core.errors import InputError
from mad_data.engine.diff import diff_outputs
from mad_data.engine.runner import run_build, sha256_file
from mad_data.study_plan.plan import plan


def tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): sha256_file(p) for p in sorted(folder.rglob("*")) if p.is_file()}


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mad_data", *args], capture_output=True, text=True, cwd=cwd, timeout=300
    )


@pytest.fixture()
def study(tmp_path) -> Path:
    """S/raw (a copy of the sample) with a user's notes.txt beside it."""
    shutil.copytree(RAW, tmp_path / "S" / "raw")
    (tmp_path / "S" / "notes.txt").write_text("my notes\n")
    return tmp_path / "S"


@pytest.mark.parametrize(
    "out, expected",
    [
        ("raw", "is the raw folder"),
        (".", "holds the raw folder"),
        ("raw/can", "is inside the raw folder"),
        ("raw/../raw/mdsi", "is inside the raw folder"),
        ("raw/..", "holds the raw folder"),
        ("notes.txt", "exists and is a file, not a folder"),
    ],
)
def test_build_refuses_an_out_that_is_the_study_or_a_file(study, out, expected):
    before = tree(study)
    done = cli("build", "--raw", "raw", "--out", out, "--quiet", cwd=study)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {out}: ") and expected in lines[0], done.stderr
    assert "Traceback" not in done.stderr
    assert tree(study) == before  # nothing removed, nothing added (no lock file, no staging)
    assert sorted(p.name for p in study.iterdir()) == ["notes.txt", "raw"]


def test_build_refuses_a_folder_that_holds_no_earlier_build(tmp_path):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "important.txt").write_text("do not lose me\n")
    with pytest.raises(InputError, match=r"holds no earlier build \(no readable manifest.json\)"):
        run_build(RAW, keep, plan, jobs=1)
    assert (keep / "important.txt").read_text() == "do not lose me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep"]


def test_build_refuses_an_earlier_build_that_gained_a_users_file(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    (out / "telemetry" / "my-analysis.ipynb").write_text("{}")
    with pytest.raises(InputError, match=r"holds files the last build did not write \(telemetry/my-analysis.ipynb\)"):
        run_build(RAW, out, plan, jobs=1)
    assert (out / "telemetry" / "my-analysis.ipynb").read_text() == "{}"


def test_an_empty_folder_and_an_earlier_build_are_accepted(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    assert run_build(RAW, out, plan, jobs=1).ran == []  # the committed build is the build's own
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run_build(RAW, empty, plan, jobs=2).ran  # an empty folder is filled
    assert diff_outputs(out, empty) == []


def test_a_symlinked_out_is_followed_and_stays_a_link(tmp_path, built):
    target = tmp_path / "storage" / "processed"
    shutil.copytree(built, target)
    (target / "drivers.csv").unlink()  # the drivers stage must run and the tree be replaced
    link = tmp_path / "processed"
    link.symlink_to(target, target_is_directory=True)
    result = run_build(RAW, link, plan, jobs=1)
    assert result.changed and result.ran == ["drivers"]  # the rest is unchanged
    assert link.is_symlink() and link.resolve() == target.resolve()
    assert (target / "drivers.csv").read_bytes() == (PROCESSED / "drivers.csv").read_bytes()
    assert run_build(RAW, link, plan, jobs=1).ran == []  # and the next build is fine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["processed", "storage"]


def test_a_symlink_to_nothing_is_refused(tmp_path):
    link = tmp_path / "processed"
    link.symlink_to(tmp_path / "missing")
    with pytest.raises(InputError, match="is a symbolic link to .*missing, which is not a folder"):
        run_build(RAW, link, plan, jobs=1)


def test_an_old_tree_that_cannot_be_removed_never_blocks_the_next_build(tmp_path, monkeypatch, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    (out / "drivers.csv").unlink()
    real_rmtree = shutil.rmtree

    def stuck(path, *args, **kwargs):
        if Path(path).name == ".processed.previous":
            raise PermissionError(13, "Permission denied", str(path))
        return real_rmtree(path, *args, **kwargs)

    monkeypatch.setattr(shutil, "rmtree", stuck)
    result = run_build(RAW, out, plan, jobs=1)
    assert result.changed
    assert any("could not remove the old output tree" in w and ".processed.stale-" in w for w in result.warnings)
    stale = list(tmp_path.glob(".processed.stale-*"))
    assert len(stale) == 1 and not (tmp_path / ".processed.previous").exists()
    monkeypatch.setattr(shutil, "rmtree", real_rmtree)
    (out / "cohort.json").unlink()
    result = run_build(RAW, out, plan, jobs=1)  # the next build works and clears the stale tree
    assert result.changed and not list(tmp_path.glob(".processed.stale-*"))
    assert (out / "cohort.json").read_bytes() == (PROCESSED / "cohort.json").read_bytes()


def test_a_user_folder_named_like_staging_is_not_removed(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    mine = tmp_path / ".processed.building-notes"
    mine.mkdir()
    (mine / "keep.txt").write_text("x")
    run_build(RAW, out, plan, jobs=1)
    assert (mine / "keep.txt").read_text() == "x"


def test_disk_full_is_one_error_line_and_leaves_the_output(tmp_path, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    (out / "cohort.json").unlink()
    before = tree(out)
    script = (
        "import errno, sys\n"
        "import mad_data.core.writers as o\n"
        "def full(data, path):\n"
        "    raise OSError(errno.ENOSPC, 'No space left on device', str(path))\n"
        "o.write_json = full\n"
        "import mad_data.study_plan.plan as p\n"
        "p.write_json = full\n"
        "from mad_data.cli import main\n"
        f"sys.argv = ['mad-data', 'build', '--raw', {str(RAW)!r}, '--out', {str(out)!r}, '-j', '1', '--quiet']\n"
        "main()\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0].endswith("No space left on device")
    assert "cohort.json" in lines[0]
    assert tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["processed"]


def test_a_scheduler_that_is_no_address_is_one_error_line():
    pytest.importorskip("distributed")
    done = cli(
        "evaluate",
        str(RAW / "runs"),
        "--out",
        "/nonexistent/x",
        "--executor",
        "dask",
        "--scheduler",
        "not a url",
        "--quiet",
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "error: cannot start Dask on not a url: missing port number in address 'not a url'"
    ]


# -- killed builds -----------------------------------------------------------------------------------


def children(pid: int) -> set[int]:
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            found.update(int(c) for c in (task / "children").read_text().split())
    return found


def alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status  # a zombie no longer runs nor holds files


def holders(path: Path) -> list[int]:
    """Processes with ``path`` open."""
    found = []
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        try:
            for fd in fd_dir.iterdir():
                if os.readlink(fd) == str(path):
                    found.append(int(fd_dir.parent.name))
        except OSError:
            continue
    return found


def start_build(raw: Path, out: Path) -> tuple[subprocess.Popen, set[int]]:
    """A -j 2 build that reruns every stage, caught while its two workers ingest."""
    toml = raw / "mad-data.toml"
    toml.write_text(toml.read_text().replace("rate_hz = 10.0", "rate_hz = 20.0"))
    process = subprocess.Popen(
        [sys.executable, "-m", "mad_data", "build", "--raw", str(raw), "--out", str(out), "-j", "2", "--quiet"],
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    workers: set[int] = set()
    while time.time() < deadline:
        workers = {pid for pid in children(process.pid) if alive(pid)}
        if len(workers) >= 2 and list(out.parent.glob(f".{out.name}.building-*/.tmp")):
            break
        time.sleep(0.05)
    assert len(workers) >= 2, "the build never started its workers"
    return process, workers


def wait_gone(pids: set[int], seconds: float = 10) -> set[int]:
    deadline = time.time() + seconds
    while time.time() < deadline and any(alive(pid) for pid in pids):
        time.sleep(0.05)
    return {pid for pid in pids if alive(pid)}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("trial", range(3))
def test_killed_build_leaves_no_worker_and_no_lock(tmp_path, raw_copy, trial, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before = tree(out)
    process, workers = start_build(raw_copy, out)
    lock = tmp_path / ".processed.lock"
    assert holders(lock) == [process.pid]  # the workers never hold the lock
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert wait_gone(workers) == set()
    assert holders(lock) == []
    assert tree(out) == before
    result = run_build(raw_copy, out, plan, jobs=2)  # not locked, and it cleans up the killed build
    assert len(result.ran) == 27 and not list(tmp_path.glob(".processed.building-*"))
    assert not lock.exists()  # the killed build's lock file is taken over and removed


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_behaves_as_ctrl_c(tmp_path, raw_copy, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    before = tree(out)
    process, workers = start_build(raw_copy, out)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143
    assert stderr.strip().splitlines() == ["terminated"]
    assert wait_gone(workers) == set()
    assert tree(out) == before
    assert holders(tmp_path / ".processed.lock") == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["processed", "raw"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killed_evaluation_leaves_no_worker(tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(RAW / "runs", runs)
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mad_data",
            "evaluate",
            str(runs),
            "--out",
            str(tmp_path / "results"),
            "-j",
            "2",
            "--quiet",
        ]
    )
    deadline = time.time() + 60
    workers: set[int] = set()
    while time.time() < deadline and len(workers) < 2:
        workers = {pid for pid in children(process.pid) if alive(pid)}
        time.sleep(0.02)
    assert len(workers) >= 2
    lock = tmp_path / ".results.lock"
    assert holders(lock) == [process.pid]  # the evaluation holds its lock while it scores; its workers do not
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert wait_gone(workers) == set()
    assert holders(lock) == []
    done = cli("evaluate", str(runs), "--out", str(tmp_path / "results"), "-j", "2", "--quiet")
    assert done.returncode == 0, done.stderr  # the next evaluation is not locked out
