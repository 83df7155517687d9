"""The one way independent work is run: per log, per driver, per run.

Stage code hands a module-level function and its argument tuples to :func:`run_all`; which
executor runs them is the caller's choice, and the stage code never knows. An executor is
anything that conforms to the :class:`Executor` protocol; two ship here:

- :class:`LocalExecutor` (the default): ``jobs`` local processes, or the calling process itself
  for one job or one call;
- :class:`DaskExecutor`: a Dask cluster, at a scheduler address or a ``LocalCluster`` of ``jobs``
  single-threaded worker processes that the executor starts and closes. Dask is an optional
  extra (``pip install '.[dask]'``) and is imported only when this executor starts.

Results come back in the order of the arguments, whatever order the work finished in, so
outputs do not depend on scheduling. An :class:`~mad_data.core.errors.InputError` raised by a call is
re-raised here unchanged (same type, path, line, field), whichever process raised it. When
:func:`run_all` returns or raises, none of the calls it started is still running (so a caller can
remove the folder the calls write into).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from mad_data.core.errors import InputError

if TYPE_CHECKING:  # Dask is an optional extra, imported only when a DaskExecutor starts
    from distributed import Client, LocalCluster

#: one call's positional arguments
Arguments = tuple[Any, ...]

EXECUTORS = ("local", "dask")


def default_jobs() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


class ExecutorError(Exception):
    """The executor cannot run anything: Dask is not installed, or no scheduler answers."""


@runtime_checkable
class Executor(Protocol):
    """What the runner, the evaluator and the CLI ask of an executor; a third kind (a batch
    queue, a thread pool, ...) implements these and is handed to ``run_build(executor=...)``,
    ``evaluate(executor=...)`` or :func:`run_all`.

    - ``jobs``: how many calls it runs at once (the evaluator sizes its batches by it);
    - ``start()``: connect or start workers now, raising :class:`ExecutorError` when it cannot
      (the CLI calls it before any work, so a bad cluster is one error line); may be a no-op;
    - ``with executor:``: the runner holds it open for a whole build (resources may live that
      long); nesting must be allowed;
    - ``map(function, arguments, progress)``: ``[function(*a) for a in arguments]`` in the
      order of ``arguments``; ``progress()`` once per finished call; the first exception of a
      call re-raised (an :class:`~mad_data.core.errors.InputError` unchanged: same type, path,
      line, field); and when it returns or raises, none of its calls is still running.
      ``function`` is module-level and the arguments picklable, so calls may run in other
      processes or machines that see the same files at the same paths."""

    jobs: int

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...

    def start(self) -> None: ...

    def map(
        self, function: Callable[..., Any], arguments: Sequence[Arguments], progress: Callable[[], None] | None = None
    ) -> list[Any]: ...


def _die_with_parent(parent: int) -> None:
    """Initializer of every local worker process: hold none of the parent's output locks, leave
    Ctrl-C to the parent (which stops the workers itself), and die when the parent dies, so a
    killed build leaves no process behind (Linux: the parent-death signal; elsewhere the
    workers end when their task queue closes)."""
    import signal

    from mad_data.engine.lock import close_inherited_locks

    close_inherited_locks()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes and reap them (on an interrupt: their work is discarded)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.kill()
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(5)
    pool.shutdown(wait=False, cancel_futures=True)


@contextlib.contextmanager
def _pool_closed(pool: ProcessPoolExecutor, futures: Iterable[Future[Any]]) -> Iterator[None]:
    """Shut ``pool`` down as the block ends. After a call's error, or when the caller stops a
    stream, the calls of ``futures`` not started are cancelled and the running ones finish (they
    may be writing); interrupted (Ctrl-C, SIGTERM), the workers are stopped at once."""
    try:
        yield
    except (Exception, GeneratorExit):
        for future in futures:
            future.cancel()
        pool.shutdown(wait=True)
        raise
    except BaseException:
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True)


class LocalExecutor:
    """``jobs`` local processes (``concurrent.futures``); one job runs in the calling process."""

    name = "local"

    def __init__(self, jobs: int = 1):
        self.jobs = max(1, int(jobs))

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def start(self) -> None:
        return None

    def describe(self) -> str:
        return f"local, {self.jobs} process(es)"

    def map(
        self, function: Callable[..., Any], arguments: Sequence[Arguments], progress: Callable[[], None] | None = None
    ) -> list[Any]:
        results: list[Any] = []
        if self.jobs <= 1 or len(arguments) <= 1:
            for args in arguments:
                results.append(function(*args))
                if progress:
                    progress()
            return results
        results = [None] * len(arguments)
        pool = ProcessPoolExecutor(
            max_workers=min(self.jobs, len(arguments)), initializer=_die_with_parent, initargs=(os.getpid(),)
        )
        futures: dict[Future[Any], int] = {}
        with _pool_closed(pool, futures):
            futures.update((pool.submit(function, *args), index) for index, args in enumerate(arguments))
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                if progress:
                    progress()
        return results

    def stream(
        self,
        function: Callable[..., Any],
        arguments: Iterable[Arguments],
        progress: Callable[[], None] | None = None,
        window: int | None = None,
    ) -> Iterator[Any]:
        """``function(*a)`` for each of ``arguments``, yielded in their order as they finish, on
        one pool for the whole stream (a pool per batch of calls costs each new worker its fork
        and its first call's imports and caches: ~0.3 s a worker). At most ``window`` calls
        (default: four per worker) are submitted and not yet taken, so the workers stay busy
        while the caller handles a result, and memory holds a window of results. Closing the
        generator (or an error) cancels what has not started and waits for what runs."""
        if self.jobs <= 1:
            for args in arguments:
                result = function(*args)
                if progress:
                    progress()
                yield result
            return
        window = max(1, window or 4 * self.jobs)
        pool = ProcessPoolExecutor(max_workers=self.jobs, initializer=_die_with_parent, initargs=(os.getpid(),))
        pending: deque[Future[Any]] = deque()
        items = iter(arguments)
        with _pool_closed(pool, pending):
            for args in items:
                pending.append(pool.submit(function, *args))
                if len(pending) >= window:
                    break
            while pending:
                result = pending.popleft().result()
                if progress:
                    progress()
                for args in items:  # the next call goes in before this result is handed over
                    pending.append(pool.submit(function, *args))
                    break
                yield result


class _Raised:
    """An InputError carried back as a value, so that Dask does not retry a bad input."""

    def __init__(self, error: InputError):
        self.error = error


def _executing_keys(dask_worker: Any = None) -> list[str]:
    """The keys a Dask worker is executing right now (run on every worker by ``client.run``)."""
    return [str(task.key) for task in dask_worker.state.executing]


def _call(function: Callable[..., Any], args: Arguments) -> Any:
    try:
        return function(*args)
    except InputError as error:  # deterministic: retrying would only read the bad file again
        return _Raised(error)


class DaskExecutor:
    """Work on a Dask cluster: ``scheduler`` (an address such as ``tcp://host:8786``), or, when it
    is None, a ``LocalCluster`` of ``jobs`` worker processes with one thread each.

    A task whose worker dies is rescheduled by Dask (up to the scheduler's
    ``distributed.scheduler.allowed-failures``, 3 by default); a task that raises anything but an
    InputError is retried ``retries`` times. Workers must see the same files at the same paths
    as the caller (a shared filesystem for a remote cluster).

    Used as a context manager the cluster lives for the whole ``with`` block (every level of a
    build); otherwise each :meth:`map` connects and closes again. Nesting is allowed."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, jobs: int | None = None, retries: int = 2):
        self.scheduler = scheduler
        self.jobs = max(1, int(jobs)) if jobs else default_jobs()
        self.retries = retries
        self._client: Client | None = None
        self._cluster: LocalCluster | None = None
        self._depth = 0

    def describe(self) -> str:
        return (
            f"dask, scheduler {self.scheduler}" if self.scheduler else f"dask, local cluster of {self.jobs} worker(s)"
        )

    def __enter__(self) -> DaskExecutor:
        self._depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth <= 0:
            self._depth = 0
            self.close()

    @property
    def client(self) -> Client:
        """The ``distributed.Client`` (started on first use)."""
        self.start()
        if self._client is None:  # start() raises first when it cannot connect
            raise ExecutorError("the Dask client did not start")
        return self._client

    def start(self) -> None:
        if self._client is not None:
            return
        try:
            import logging

            from distributed import Client, LocalCluster
        except ImportError:
            raise ExecutorError("--executor dask needs Dask: pip install '.[dask]'") from None
        try:
            if self.scheduler:
                self._client = Client(self.scheduler, timeout="20s")
            else:
                import dask

                # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which makes glibc
                # unmap every large numpy temporary at once: ingestion then spends ~40 % more CPU
                # (benchmarks/fleet.py). The executor's own workers keep glibc's default.
                environ = {
                    key: value
                    for key, value in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                    if key != "MALLOC_TRIM_THRESHOLD_"
                }
                with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
                    self._cluster = LocalCluster(
                        n_workers=self.jobs,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address="127.0.0.1:0",
                        silence_logs=logging.CRITICAL,
                    )
                self._client = Client(self._cluster)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # ValueError: an address that is no URL
            self.close()
            where = self.scheduler or "a local cluster"
            raise ExecutorError(f"cannot start Dask on {where}: {exc}") from None

    def close(self) -> None:
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()

    @staticmethod
    def _wait_stopped(client: Client, keys: set[str]) -> None:
        """Wait until no worker executes any of ``keys`` any more: a cancelled task that is
        already running runs to its end (Dask cannot interrupt it), and may still be writing."""
        while True:
            try:
                running = client.run(_executing_keys)
            except Exception:  # no workers to ask (the cluster is going away): nothing runs
                return
            if not keys.intersection(key for found in running.values() for key in found):
                return
            time.sleep(0.1)

    def map(
        self, function: Callable[..., Any], arguments: Sequence[Arguments], progress: Callable[[], None] | None = None
    ) -> list[Any]:
        if not arguments:
            return []
        from distributed import as_completed as completed

        client = self.client
        futures: list[Any] = []  # distributed.Future
        try:
            futures = [
                client.submit(_call, function, tuple(args), pure=False, retries=self.retries) for args in arguments
            ]
            position = {future.key: index for index, future in enumerate(futures)}
            results: list[Any] = [None] * len(futures)
            for future in completed(futures):
                outcome = future.result()  # re-raises what the task raised after its retries
                if isinstance(outcome, _Raised):
                    raise outcome.error
                results[position[future.key]] = outcome
                if progress:
                    progress()
            return results
        except BaseException:
            if futures and self._client is not None:
                client.cancel(futures)
                self._wait_stopped(client, {str(future.key) for future in futures})
            raise
        finally:
            del futures
            if self._depth == 0:
                self.close()


def make_executor(name: str = "local", jobs: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor called ``name`` (``local`` or ``dask``: the two the command line names; a
    third kind is built by its caller and passed in as it is)."""
    if name == "local":
        if scheduler:
            raise ExecutorError("--scheduler needs --executor dask")
        return LocalExecutor(jobs or default_jobs())
    if name == "dask":
        return DaskExecutor(scheduler, jobs)
    raise ExecutorError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {name!r}")


def run_all(
    function: Callable[..., Any],
    arguments: Sequence[Arguments],
    jobs: int = 1,
    progress: Callable[[], None] | None = None,
    executor: Executor | None = None,
) -> list[Any]:
    """``[function(*a) for a in arguments]`` on ``executor`` (default: ``jobs`` local processes,
    inline when ``jobs <= 1``), in the order of ``arguments``.

    The first exception raised by any call is re-raised here (the rest are cancelled)."""
    return (executor or LocalExecutor(jobs)).map(function, arguments, progress)


def stream_all(
    function: Callable[..., Any],
    arguments: Iterable[Arguments],
    jobs: int = 1,
    progress: Callable[[], None] | None = None,
    executor: Executor | None = None,
    window: int | None = None,
) -> Iterator[Any]:
    """:func:`run_all` as a stream: the results in the order of ``arguments``, each as soon as it
    and those before it are done, with at most ``window`` calls given out ahead (default: four
    per job). An executor with a ``stream`` method (:meth:`LocalExecutor.stream`: one pool for
    the whole stream) runs it; any other gets the arguments ``window`` at a time through its
    ``map``. Use it in a ``with contextlib.closing(...)`` block: when the block ends, none of
    the calls is still running."""
    executor = executor or LocalExecutor(jobs)
    window = max(1, window or 4 * max(1, executor.jobs))
    stream = getattr(executor, "stream", None)
    if stream is not None:
        yield from stream(function, arguments, progress, window)
        return
    batch: list[Arguments] = []
    for args in arguments:
        batch.append(args)
        if len(batch) == window:
            yield from executor.map(function, batch, progress)
            batch = []
    if batch:
        yield from executor.map(function, batch, progress)
