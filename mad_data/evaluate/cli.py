"""The shell of ``mad-data evaluate RUNS [--out DIR] [--config FILE] [--jobs N] [--quiet]``.

Exit status: 0 when at least one run was scored (failed runs are reported, not fatal); 1 when
nothing could be scored (the report is still written, with every run's reason); 2 on bad input
(``error: <path>:<line>: <message>``, nothing written).
"""

from __future__ import annotations

import sys
from pathlib import Path


from mad_data.core.progress import progress as _progress  # noqa: E402


def evaluate_cli(runs: Path, out: Path, config_path: Path | None, jobs: int, quiet: bool, executor=None) -> int:
    """Evaluate ``runs`` into ``out``; print a summary; return the exit status. ``executor``: see
    :mod:`mad_data.build.executor` (default: ``jobs`` local processes)."""
    from mad_data.core.errors import BuildLockedError, InputError
    from mad_data.evaluate.api import load_options, run_evaluation

    try:
        options, config_file = load_options(config_path, runs)
        with _progress(quiet) as progress:
            result = run_evaluation(runs, out, options, jobs=max(1, jobs), progress=progress, config_file=config_file,
                                    executor=executor)
    except (InputError, BuildLockedError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    counts = result.status_counts
    if not quiet:
        for run in result.metrics.runs:
            if run.status != "ok":
                print(f"{run.status}: {run.run_id}: {run.reasons[0] if run.reasons else ''}", file=sys.stderr)
        codes = len(result.metrics.conditions)
        print(f"{out}: {len(result.metrics.runs)} run(s) in {codes} condition(s): {counts['ok']} ok, "
              f"{counts['partial']} partial, {counts['failed']} failed"
              + (f" (from {config_file})" if config_file else " (default options)"))
    if result.scored == 0:
        print(f"error: {runs}: no run could be scored; see {out}/metrics.json for each run's reason", file=sys.stderr)
        return 1
    return 0
