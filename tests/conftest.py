from __future__ import annotations

import shutil
import signal
from pathlib import Path

import pytest

# A shell script that starts the tests in the background (`.ci/run &`) has SIGINT ignored, and
# every process started from it inherits that, so Ctrl-C never reaches them. The signal tests
# need SIGINT delivered as a terminal delivers it, here and in the commands they start.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

REPO = Path(__file__).resolve().parents[1]
RAW = REPO / "raw"
PROCESSED = REPO / "processed"
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """The compiled-database cache of the whole run in a folder of its own: a test never reads an
    entry another run (or the user) left in ~/.cache, and never leaves one there."""
    import os

    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg-cache"))
    yield
    if old is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """A fresh build of the committed sample study (shared by the tests that only read it, and
    copied by those that start from an earlier build: the committed processed/ is current only
    for the code it was built with, since a stage's fingerprint includes its code)."""
    from mad_data.engine.runner import run_build
    from mad_data.study_plan.plan import plan

    out = tmp_path_factory.mktemp("build") / "processed"
    run_build(RAW, out, plan, jobs=2)
    return out


@pytest.fixture()
def raw_copy(tmp_path) -> Path:
    """A private copy of the sample's raw folder, to break."""
    target = tmp_path / "raw"
    shutil.copytree(RAW, target)
    return target


def cli_runner():
    """typer's ``CliRunner`` with standard error kept apart from standard output (``result.stderr``)
    under every click the bounds allow: click 8.2 always keeps them apart (and removed
    ``mix_stderr``); click 8.1 mixes them unless ``mix_stderr=False``, and then reads its standard
    error without flushing it, losing a ``print(..., file=sys.stderr)``: that stream is made
    write-through."""
    import contextlib
    import inspect
    import sys

    from typer.testing import CliRunner

    if "mix_stderr" not in inspect.signature(CliRunner.__init__).parameters:
        return CliRunner()

    class Runner(CliRunner):
        @contextlib.contextmanager
        def isolation(self, *args, **kwargs):
            with super().isolation(*args, **kwargs) as streams:
                sys.stderr.reconfigure(write_through=True)
                yield streams

    return Runner(mix_stderr=False)


def shared(*parts: str) -> Path:
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real-data fixture {path} is not here (../shared/data is absent)")
    return path


# `HYPOTHESIS_PROFILE=long pytest tests/test_fuzz_can.py` for a longer fuzzing campaign
from hypothesis import settings as _settings  # noqa: E402

_settings.register_profile("long", max_examples=1500, deadline=None)
_settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "default"))


#: tests that take seconds each (whole builds in subprocesses, kills, fuzzing campaigns, the real
#: recordings): `pytest -m "not slow and not dask"` is the quick suite
_SLOW_FILES = {"test_fuzz_can.py", "test_fuzz_inputs.py", "test_real_logs.py"}
_SLOW_NAMES = ("killed", "sigterm", "kill", "fresh_build", "second_build", "disk_full")


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        name = item.path.name
        if name.startswith("test_dask_"):
            item.add_marker(pytest.mark.dask)
        if name in _SLOW_FILES or any(part in item.name for part in _SLOW_NAMES):
            item.add_marker(pytest.mark.slow)
