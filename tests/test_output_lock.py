"""The output lock: one lock per folder whatever the spelling of its path, nothing left beside the
output when done, and a lock file removed under a waiting writer never lets two writers in."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import RAW
from mad_data.core.errors import BuildLockedError
from mad_data.engine import lock as lock_module
from mad_data.engine.lock import OutputLock
from mad_data.engine.runner import run_build
from mad_data.study_plan.plan import plan


def test_the_lock_file_goes_when_the_lock_is_released(tmp_path):
    lock = tmp_path / ".processed.lock"
    with OutputLock(lock):
        assert lock.is_file()
        with pytest.raises(BuildLockedError, match="another build is writing"):
            OutputLock(lock).__enter__()
    assert list(tmp_path.iterdir()) == []


def test_a_killed_holders_lock_file_is_taken_over_and_removed(tmp_path):
    lock = tmp_path / ".processed.lock"
    lock.write_text("")  # what a killed writer leaves: the file, no lock on it
    with OutputLock(lock):
        pass
    assert not lock.exists()


def test_a_lock_file_replaced_between_open_and_lock_is_taken_again(tmp_path, monkeypatch):
    """The race of removing lock files: we open the file, the holder removes it and a third writer
    creates a new one; the lock we then get is on a file nobody else finds, so we must retry."""
    lock = tmp_path / ".processed.lock"
    real = lock_module.try_lock
    opened = []

    def racing(handle):
        if not opened:
            os.unlink(lock)  # the holder's release
            lock.write_text("")  # a new writer's file at the same path
        opened.append(os.fstat(handle.fileno()).st_ino)
        return real(handle)

    monkeypatch.setattr(lock_module, "try_lock", racing)
    with OutputLock(lock) as held:
        assert len(opened) == 2 and opened[0] != opened[1]
        assert os.fstat(held.handle.fileno()).st_ino == os.stat(lock).st_ino == opened[1]
    assert not lock.exists()


def test_a_build_through_a_symlink_meets_the_lock_of_its_target(tmp_path):
    target = tmp_path / "processed"
    target.mkdir()
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    with (
        OutputLock(tmp_path / ".processed.lock"),
        pytest.raises(BuildLockedError, match="another build is writing"),
    ):
        run_build(RAW, link, plan, jobs=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "processed"]


def test_an_evaluation_through_a_symlink_meets_the_lock_of_its_target(tmp_path):
    from mad_data.evaluate.api import run_evaluation

    target = tmp_path / "results"
    target.mkdir()
    link = tmp_path / "via"
    link.symlink_to(target, target_is_directory=True)
    with (
        OutputLock(tmp_path / ".results.lock", "evaluation"),
        pytest.raises(BuildLockedError, match="another evaluation is writing"),
    ):
        run_evaluation(RAW / "runs", link)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results", "via"]


def test_a_second_sample_run_on_one_folder_is_refused_and_leaves_nothing(tmp_path):
    from mad_data.sample import write_sample

    out = tmp_path / "study"
    out.mkdir()
    link = tmp_path / "alias"
    link.symlink_to(out, target_is_directory=True)
    with (
        OutputLock(tmp_path / ".study.lock", "sample"),  # a first sample run, still writing
        pytest.raises(BuildLockedError, match="another sample is writing"),
    ):
        write_sample(link)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alias", "study"]
    assert list(out.iterdir()) == []


def test_every_module_of_the_package_imports_without_fcntl():
    """Windows has no fcntl: with it made unimportable, every module of mad_data still imports
    (the lock imports its OS module when a lock is taken, build/lock.py). ``mad_data.__main__`` is
    left out: importing it runs the CLI."""
    code = (
        "import sys, pkgutil, importlib, mad_data\n"
        "sys.modules['fcntl'] = None\n"
        "names = [m.name for m in pkgutil.walk_packages(mad_data.__path__, 'mad_data.')]\n"
        "names = [n for n in names if not n.endswith('__main__')]  # runs the CLI\n"
        "for name in names:\n"
        "    importlib.import_module(name)\n"
        "print(len(names), 'fcntl' in sys.modules and sys.modules['fcntl'] is None)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ})
    assert done.returncode == 0, done.stderr
    count, blocked = done.stdout.split()
    assert int(count) > 100 and blocked == "True"


def test_the_lock_is_refused_with_the_folder_named_while_another_process_holds_it(tmp_path):
    """Exclusive across processes (not only within one): a second process is refused at once."""
    lock = tmp_path / ".processed.lock"
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from mad_data.engine.lock import OutputLock\n"
        "try:\n"
        "    OutputLock(Path(sys.argv[1])).__enter__()\n"
        "except Exception as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    with OutputLock(lock):
        done = subprocess.run([sys.executable, "-c", code, str(lock)], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == f"BuildLockedError another build is writing {tmp_path}; lock file {lock}", done.stderr
