"""The executor is a protocol (``engine.executor.Executor``): a third kind, written here, conforms,
runs :func:`run_all` with the contract's guarantees and builds the sample as the local executor does."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import pytest

from conftest import RAW
from mad_data.core.errors import InputError
from mad_data.engine.diff import diff_outputs
from mad_data.engine.executor import DaskExecutor, Executor, LocalExecutor, make_executor, run_all
from mad_data.engine.runner import MANIFEST, run_build
from mad_data.study_plan.plan import plan


class SerialExecutor:
    """Every call in this process, one after the other, counting what it ran."""

    def __init__(self) -> None:
        self.jobs = 1
        self.started = False
        self.open = 0
        self.calls = 0

    def __enter__(self) -> SerialExecutor:
        self.open += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self.open -= 1

    def start(self) -> None:
        self.started = True

    def map(
        self, function: Callable[..., Any], arguments: Sequence[tuple], progress: Callable[[], None] | None = None
    ) -> list[Any]:
        results = []
        for args in arguments:
            results.append(function(*args))
            self.calls += 1
            if progress:
                progress()
        return results


class NoMap:
    jobs = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def start(self) -> None:
        return None


def _square(x: int) -> int:
    return x * x


def _refuse(x: int) -> int:
    if x == 2:
        raise InputError("runs/2.jsonl", "no such run", line=3)
    return x


def test_the_executors_conform_to_the_protocol():
    assert isinstance(LocalExecutor(2), Executor)
    assert isinstance(DaskExecutor(jobs=1), Executor)  # Dask is imported only on start
    assert isinstance(make_executor("local", 1), Executor)
    assert isinstance(SerialExecutor(), Executor)
    assert not isinstance(NoMap(), Executor)


def test_run_all_on_a_third_executor_keeps_order_and_errors():
    executor = SerialExecutor()
    ticks = []
    assert run_all(_square, [(3,), (1,), (2,)], progress=lambda: ticks.append(1), executor=executor) == [9, 1, 4]
    assert executor.calls == 3 and len(ticks) == 3
    with pytest.raises(InputError) as raised:
        run_all(_refuse, [(1,), (2,), (3,)], executor=executor)
    assert str(raised.value) == "runs/2.jsonl:3: no such run"


def test_a_third_executor_builds_the_sample_as_the_local_one(built, tmp_path):
    executor = SerialExecutor()
    out = tmp_path / "processed"
    result = run_build(RAW, out, plan, executor=executor)
    assert executor.calls == len(result.ran) > 0  # every stage ran through it, held open for the build
    assert executor.open == 0
    assert diff_outputs(built, out) == []
    files = sorted(p.relative_to(built).as_posix() for p in built.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    for rel in files:
        if rel != MANIFEST:
            assert (out / rel).read_bytes() == (built / rel).read_bytes(), rel
