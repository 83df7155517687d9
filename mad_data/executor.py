"""The one way independent work is run: per log, per driver, per run.

Stage code hands a module-level function and its argument tuples to :func:`run_all`; which
executor runs them is the caller's choice. Results come back in the order of the arguments,
whatever order the work finished in, so outputs do not depend on scheduling.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any


def default_jobs() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


def run_all(
    function: Callable[..., Any],
    arguments: Sequence[tuple],
    jobs: int = 1,
    progress: Callable[[], None] | None = None,
) -> list[Any]:
    """``[function(*a) for a in arguments]``, on ``jobs`` local processes when ``jobs > 1``.

    The first exception raised by any call is re-raised here (the rest are cancelled)."""
    if jobs <= 1 or len(arguments) <= 1:
        results = []
        for args in arguments:
            results.append(function(*args))
            if progress:
                progress()
        return results
    results: list[Any] = [None] * len(arguments)
    with ProcessPoolExecutor(max_workers=min(jobs, len(arguments))) as pool:
        futures = {pool.submit(function, *args): index for index, args in enumerate(arguments)}
        try:
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                if progress:
                    progress()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    return results


