"""A Ctrl-C or SIGTERM during the commit of an output (issue 26, point 2): the commit runs to its end
and the exit says so, or nothing changes; never half of each."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PROCESSED, RAW
from mad_data.engine import commit as commit_module
from mad_data.engine.commit import StagedOutput
from mad_data.engine.runner import sha256_file

PHASES = ["before-renames", "between-renames", "after-renames", "after-removal"]


def tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): sha256_file(p) for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("phase", PHASES)
def test_a_signal_at_any_phase_of_the_commit_finishes_it_then_stops(tmp_path, monkeypatch, phase, number):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old\n")
    monkeypatch.setattr(commit_module, "COMMITTED_UNDER_SIGNAL", [])

    def send(name: str) -> None:
        if name == phase:
            os.kill(os.getpid(), number)

    def stop(signum, frame):
        raise KeyboardInterrupt

    monkeypatch.setattr(commit_module, "_phase", send)
    previous = signal.signal(signal.SIGTERM, stop)  # as the CLI maps it
    try:
        with pytest.raises(KeyboardInterrupt), StagedOutput(out, "test", "testing") as staged:
            (staged.staging / "a.txt").write_text("new\n")
            (staged.staging / "b.txt").write_text("new\n")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert staged.committed
    assert tree(out) == {"a.txt": sha256_file(staged.out / "a.txt"), "b.txt": sha256_file(staged.out / "b.txt")}
    assert (out / "a.txt").read_text() == "new\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging, no .previous, no lock
    assert commit_module.COMMITTED_UNDER_SIGNAL == [out.resolve()]  # noqa: SIM300 (a module list, not a constant)


def test_a_failure_between_the_renames_puts_the_old_output_back(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old\n")

    def fail(name: str) -> None:
        if name == "between-renames":
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(commit_module, "_phase", fail)
    with pytest.raises(OSError), StagedOutput(out, "test", "testing") as staged:
        (staged.staging / "a.txt").write_text("new\n")
    assert (out / "a.txt").read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals a process")
@pytest.mark.parametrize("phase", ["between-renames", "after-renames"])
def test_sigterm_during_a_builds_commit_is_said_and_the_output_complete(tmp_path, phase, built):
    out = tmp_path / "processed"
    shutil.copytree(built, out)
    (out / "drivers.csv").unlink()  # the drivers stage reruns: the build commits
    script = (
        "import os, signal, sys\n"
        "import mad_data.engine.commit as c\n"
        f"c._phase = lambda name: os.kill(os.getpid(), signal.SIGTERM) if name == {phase!r} else None\n"
        "from mad_data.cli import main\n"
        f"sys.argv = ['mad-data', 'build', '--raw', {str(RAW)!r}, '--out', {str(out)!r}, '-j', '1', '--quiet']\n"
        "main()\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 143, done.stderr
    assert done.stderr.strip().splitlines() == [f"terminated after the commit: {out} holds the new output, complete"]
    assert tree(out) == tree(PROCESSED)  # SHA256SUMS, croissant.json and manifest.json included, and they agree
    assert sorted(p.name for p in tmp_path.iterdir()) == ["processed"]
