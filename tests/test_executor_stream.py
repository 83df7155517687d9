"""``stream_all``: results in argument order from one pool for the whole stream (a pool per batch of
calls cost each new worker its fork and first-call warm-up: issue 25, the evaluator's speed)."""

from __future__ import annotations

import contextlib
import os

import pytest

from mad_data.core.errors import InputError
from mad_data.engine.executor import LocalExecutor, stream_all


def _pid_of(i: int) -> tuple[int, int]:
    return i, os.getpid()


def _fails_at(i: int) -> int:
    if i == 3:
        raise InputError("x.csv", "bad line", line=3)
    return i


def test_one_pool_serves_the_whole_stream_in_argument_order():
    arguments = [(i,) for i in range(40)]
    with contextlib.closing(stream_all(_pid_of, arguments, jobs=2, window=4)) as results:
        got = list(results)
    assert [i for i, _ in got] == list(range(40))
    workers = {pid for _, pid in got}
    assert len(workers) <= 2 and os.getpid() not in workers  # 40 calls, 10 windows: the same two workers


def test_arguments_are_taken_a_window_ahead_not_all_at_once():
    taken: list[int] = []

    def arguments():
        for i in range(20):
            taken.append(i)
            yield (i,)

    with contextlib.closing(stream_all(_pid_of, arguments(), jobs=2, window=3)) as results:
        first = next(results)
        assert first[0] == 0 and len(taken) == 4  # three in flight, the fourth submitted as the first came back
        assert [i for i, _ in results] == list(range(1, 20))


def test_an_input_error_comes_back_unchanged_and_inline_streams_run_here():
    with (
        pytest.raises(InputError, match="bad line"),
        contextlib.closing(stream_all(_fails_at, [(i,) for i in range(8)], jobs=2)) as results,
    ):
        list(results)
    assert [pid for _, pid in stream_all(_pid_of, [(1,), (2,)], executor=LocalExecutor(1))] == [os.getpid()] * 2


class _MapOnly:
    """An executor with ``map`` alone: the stream goes to it a window at a time."""

    jobs = 2

    def __init__(self):
        self.calls: list[int] = []

    def map(self, function, arguments, progress=None):
        self.calls.append(len(arguments))
        return [function(*a) for a in arguments]


def test_an_executor_without_a_stream_gets_windows_through_its_map():
    executor = _MapOnly()
    got = list(stream_all(_fails_at, [(i,) for i in range(10) if i != 3], executor=executor, window=4))
    assert got == [0, 1, 2, 4, 5, 6, 7, 8, 9] and executor.calls == [4, 4, 1]
