"""``mad-data``: a thin shell over the library; each command is one library call.

This is the one place that prints and chooses exit codes: the library raises. Every command maps
errors the same way (:func:`_guarded`): bad input, a locked or unwritable output, an executor that
cannot start → one ``error: <path>:<line>: <message>`` line and exit 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __name__ == "__main__":  # python -m mad_data.cli: a single-log command runs (and exits) without typer
    from mad_data.cli_single import run_argv

    run_argv()

import typer  # noqa: E402

from mad_data import __version__  # noqa: E402
from mad_data.cli_compat import click_exceptions, click_like_exit  # noqa: E402
from mad_data.cli_help import EXECUTOR_HELP, JOBS_HELP, QUIET_HELP, SCHEDULER_HELP, epilog  # noqa: E402
from mad_data.cli_single import _guarded, ingest_cli, inspect_cli, run_argv, with_signals  # noqa: E402

app = typer.Typer(
    add_completion=True,
    rich_markup_mode=None,
    no_args_is_help=True,
    help="Dataset and benchmark toolkit for human-style-aligned driver agents.",
)

RAW_DEFAULT = Path("raw")
OUT_DEFAULT = Path("processed")


#: each command's ``Example:`` lines, shown at the end of its ``--help`` and in docs/cli.md; they run
#: on the bundled sample from the repository's root (tests/test_cli_docs.py parses every one)
def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


from mad_data.core.progress import progress as _progress  # noqa: E402


def _jobs(jobs: int | None) -> int:
    from mad_data.engine.executor import default_jobs

    return default_jobs() if jobs is None else max(1, jobs)


def _executor(name: str, scheduler: str | None, jobs: int | None):
    """The executor the options ask for, started (a Dask problem is an error before any work)."""
    from mad_data.engine.executor import ExecutorError, make_executor

    try:
        executor = make_executor(name, _jobs(jobs), scheduler)
        executor.start()
    except ExecutorError as exc:
        _fail(str(exc))
    return executor


@app.command(epilog=epilog("build"))
def build(
    raw: Path = typer.Option(RAW_DEFAULT, "--raw", help="raw study folder (holds mad-data.toml)"),
    out: Path = typer.Option(OUT_DEFAULT, "--out", help="output folder, replaced atomically"),
    jobs: int | None = typer.Option(None, "--jobs", "-j", help=JOBS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
    on_bad_frame: str | None = typer.Option(
        None, "--on-bad-frame", help="error (stop at a malformed frame) or skip (count it); overrides can.on_bad_frame"
    ),
    executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
) -> None:
    """Regenerate everything in the output folder from the raw folder."""
    from mad_data.engine.runner import run_build
    from mad_data.study_plan.plan import plan

    overrides = {}
    if on_bad_frame is not None:
        if on_bad_frame not in ("error", "skip"):
            _fail(f"--on-bad-frame: expected error or skip, got {on_bad_frame!r}")
        overrides["can.on_bad_frame"] = on_bad_frame
    runner = _executor(executor, scheduler, jobs)

    def run():
        with runner, _progress(quiet) as progress:
            return run_build(raw, out, plan, jobs=_jobs(jobs), progress=progress, overrides=overrides, executor=runner)

    result = _guarded(run)
    if result == 2:
        raise typer.Exit(2)
    if not quiet:
        for warning in result.warnings:
            typer.echo(f"warning: {warning}", err=True)
        state = "updated" if result.changed else "unchanged"
        typer.echo(f"{out}: {state}; {len(result.ran)} stage(s) ran, {len(result.skipped)} skipped")


@app.command(epilog=epilog("validate"))
def validate(
    raw: Path = typer.Argument(RAW_DEFAULT, help="raw study folder"),
    jobs: int | None = typer.Option(None, "--jobs", "-j", help=JOBS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
) -> None:
    """Check every input of a raw folder; list all problems, exit 2 if there are any."""
    from mad_data.study_plan.validate import validate as run_validate

    found: list[str] = []
    with _progress(quiet) as progress:
        problems = run_validate(raw, jobs=_jobs(jobs), progress=progress, warnings=found)
    if not quiet:
        for warning in found:  # values outside their range: the build would warn the same
            typer.echo(f"warning: {warning}", err=True)
    for problem in problems:
        typer.echo(f"error: {problem}", err=True)
    if problems:
        raise typer.Exit(2)
    if not quiet:
        from mad_data.core.config import CONFIG_NAME
        from mad_data.study_plan.validate import notes, unstated_card_fields

        for warning in unstated_card_fields(raw):
            typer.echo(f"warning: {raw / CONFIG_NAME}: {warning}", err=True)
        for note in notes(raw):  # an absent input is no problem, but the build will skip its stages
            typer.echo(f"warning: {note}", err=True)
        typer.echo(f"{raw}: no problems found")


@app.command(epilog=epilog("sample"))
def sample(
    out: Path = typer.Option(RAW_DEFAULT, "--out", help="folder to write the sample study into (replaced)"),
    jobs: int | None = typer.Option(None, "--jobs", "-j", help=JOBS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
    force: bool = typer.Option(False, "--force", help="replace --out even if it is not a sample study"),
) -> None:
    """Write the deterministic synthetic sample study."""
    from mad_data.sample import write_sample

    def write():
        with _progress(quiet) as progress:
            return write_sample(out, jobs=_jobs(jobs), progress=progress, force=force)

    files = _guarded(write)
    if files == 2:
        raise typer.Exit(2)
    if not quiet:
        typer.echo(f"{out}: {len(files)} files of the synthetic sample study")


@app.command(epilog=epilog("evaluate"))
def evaluate(
    runs: Path = typer.Argument(..., help="agent runs: RUNS/<condition>/<run>/ or a folder with runs.toml"),
    out: Path = typer.Option(Path("results"), "--out", help="results folder, replaced atomically"),
    config: Path | None = typer.Option(
        None, "--config", help="a mad-data.toml with [evaluate] options (default: RUNS/mad-data.toml if there is one)"
    ),
    jobs: int | None = typer.Option(None, "--jobs", "-j", help=JOBS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
    executor: str = typer.Option("local", "--executor", help=EXECUTOR_HELP),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    force: bool = typer.Option(
        False, "--force", help="replace --out even if it holds files no earlier evaluation wrote"
    ),
) -> None:
    """Score agent telemetry on the study's metrics, per run and per condition, with comparisons."""
    runner = _executor(executor, scheduler, jobs)
    with runner:
        status = evaluate_cli(runs, out, config, _jobs(jobs), quiet, executor=runner, force=force)
    raise typer.Exit(status)


def evaluate_cli(
    runs: Path, out: Path, config_path: Path | None, jobs: int, quiet: bool, executor=None, force: bool = False
) -> int:
    """``mad-data evaluate``: score ``runs`` into ``out`` and print a summary. Exit status 0 when at
    least one run was scored (failed runs are reported, not fatal); 1 when nothing could be scored
    (the results are still written, with every run's reason); 2 on bad input, nothing written."""
    from mad_data.evaluate.api import run_evaluation
    from mad_data.study_plan.config import evaluate_options  # the file whole, as the build reads it

    def score():
        options, config_file = evaluate_options(config_path, runs)
        with _progress(quiet) as progress:
            return run_evaluation(
                runs,
                out,
                options,
                jobs=max(1, jobs),
                progress=progress,
                config_file=config_file,
                executor=executor,
                force=force,
            ), config_file

    outcome = _guarded(score)
    if outcome == 2:
        return 2
    result, config_file = outcome
    counts = result.status_counts
    if not quiet:
        for run in (r for r in result.runs if r["status"] != "ok"):  # compact records, not metrics.json's
            print(f"{run['status']}: {run['run_id']}: {(run['reasons'] or [''])[0]}", file=sys.stderr)
        print(
            f"{out}: {len(result.runs)} run(s) in {len(result.summary.conditions)} condition(s): "
            f"{counts['ok']} ok, {counts['partial']} partial, {counts['failed']} failed"
            + (f" (from {config_file})" if config_file else " (default options)")
        )
    if result.scored == 0:
        print(f"error: {runs}: no run could be scored; see {out}/metrics.json for each run's reason", file=sys.stderr)
        return 1
    return 0


@app.command(epilog=epilog("prompts"))
def prompts(
    template: Path = typer.Option(..., "--template", help="a framework prompt file to inject into or extract from"),
    style: str | None = typer.Option(None, "--style", help="cautious, risky or not-aligned"),
    demos: Path | None = typer.Option(
        None, "--demos", help="demonstrations JSONL (default: processed/demonstrations/<style>.jsonl)"
    ),
    out: Path | None = typer.Option(None, "--out", help="write here instead of standard output"),
    extract: bool = typer.Option(
        False, "--extract", help="print the demonstrations already in the file (and what was repaired)"
    ),
    force: bool = typer.Option(False, "--force", help="replace --out if it exists"),
    allow_fewer: bool = typer.Option(
        False, "--allow-fewer", help="inject fewer demonstrations than the template holds (never none)"
    ),
) -> None:
    """Inject demonstrations into a framework prompt file, replacing only its demonstration block."""
    raise typer.Exit(prompts_cli(template, style, demos, out, extract, force=force, allow_fewer=allow_fewer))


def prompts_cli(
    template: Path,
    style: str | None,
    demos: Path | None = None,
    out: Path | None = None,
    extract: bool = False,
    processed: Path = Path("processed"),
    *,
    force: bool = False,
    allow_fewer: bool = False,
) -> int:
    """``mad-data prompts``: the injected (or, with ``extract``, the extracted) prompt file to
    ``out`` (default: standard output); warnings on standard error; 0, or 2 on bad input."""
    from mad_data.demos.prompts import prompt_file_bytes, write_atomic

    def run() -> int:
        if out is not None:  # before any work: never the template, the demonstrations or a file not asked for
            from mad_data.engine.guard import check_out_file

            inputs = {"template": Path(template), "demonstrations file": Path(demos) if demos else None}
            check_out_file(Path(out), inputs, force, "prompt file")
        data, warnings = prompt_file_bytes(template, style, demos, extract, processed, allow_fewer)
        for warning in warnings:
            print(f"warning: {warning}", file=sys.stderr)
        if out is None:
            sys.stdout.buffer.write(data)
            sys.stdout.flush()
        else:
            write_atomic(Path(out), data)
        return 0

    return _guarded(run)


@app.command(epilog=epilog("report"))
def report(
    processed: Path | None = typer.Option(None, "--processed", help="a build (drivers, cohort, demonstrations)"),
    results: Path | None = typer.Option(None, "--results", help="an evaluation (mad-data evaluate)"),
    humaneval: Path | None = typer.Option(None, "--humaneval", help="human-evaluation questionnaires"),
    out: Path = typer.Option(Path("report"), "--out", help="report folder, replaced atomically"),
    config: Path | None = typer.Option(None, "--config", help="a mad-data.toml with [report] and [humaneval] options"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
    force: bool = typer.Option(False, "--force", help="replace --out even if it holds files no earlier report wrote"),
) -> None:
    """Tables (Markdown, LaTeX), figures (PNG, PDF), index.md/html and report.json for the paper."""
    raise typer.Exit(report_cli(processed, results, humaneval, out, quiet, config=config, force=force))


def report_cli(
    processed: Path | None,
    results: Path | None,
    humaneval: Path | None,
    out: Path,
    quiet: bool = False,
    *,
    config: Path | None = None,
    force: bool = False,
) -> int:
    """``mad-data report``: 0 when written; 2 on bad input or when another report holds the output
    folder (one ``error:`` line, nothing written)."""
    from mad_data.report.build import build_report
    from mad_data.study_plan.config import report_options  # the file whole, as the build reads it

    def run():
        options, humaneval_options = report_options(config)
        return build_report(processed, results, humaneval, out, options, humaneval_options, force=force)

    result = _guarded(run)
    if result == 2:
        return 2
    if not quiet:
        print(
            f"{result.out_dir}: report with {', '.join(result.sections)}: {len(result.tables)} table(s), "
            f"{len(result.figures)} figure(s)"
        )
    return 0


@app.command(epilog=epilog("ingest"))
def ingest(
    log: Path = typer.Argument(..., metavar="LOG", help="one CAN log (BLF, ASC, candump, CSV, TRC, MF4, SQLite)"),
    dbc: Path = typer.Option(..., "--dbc", help="the signal database (DBC, KCD, SYM, ARXML)"),
    channel: list[str] = typer.Option(
        ...,
        "--channel",
        metavar="CHANNEL=MESSAGE.SIGNAL",
        help="CHANNEL=MESSAGE.SIGNAL, e.g. speed_mps=SPEED.SPEED; repeat for each channel",
    ),
    unit: list[str] = typer.Option(
        [],
        "--unit",
        metavar="CHANNEL=UNIT",
        help="CHANNEL=UNIT: the raw signal's unit when the database's is wrong or missing (kph, fraction)",
    ),
    full_scale: list[str] = typer.Option(
        [],
        "--full-scale",
        metavar="CHANNEL=N",
        help="CHANNEL=N: for throttle_pct or brake_pct, the raw value that counts as 100 % (255 for a 0-255 count)",
    ),
    rate: float = typer.Option(10.0, "--rate", help="resampling rate of the tidy telemetry, in Hz"),
    bus: int | None = typer.Option(None, "--bus", help="keep only frames of this bus, as the log numbers it"),
    out: Path = typer.Option(..., "--out", help="the telemetry file to write: FILE.parquet or FILE.csv"),
    json_output: bool = typer.Option(False, "--json", help="print the ingest report as JSON"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
    force: bool = typer.Option(False, "--force", help="replace --out if it exists"),
) -> None:
    """Decode one CAN log into tidy telemetry, as the build does, and print its ingest report."""
    raise typer.Exit(
        ingest_cli(
            log,
            dbc,
            channel,
            out,
            unit=unit,
            full_scale=full_scale,
            rate=rate,
            bus=bus,
            json_output=json_output,
            quiet=quiet,
            force=force,
        )
    )


@app.command(epilog=epilog("inspect"))
def inspect(
    log: Path = typer.Argument(..., metavar="LOG", help="one CAN log"),
    dbc: Path | None = typer.Option(None, "--dbc", help="a signal database to name the ids against"),
    json_output: bool = typer.Option(False, "--json", help="print the inspection as JSON"),
) -> None:
    """What a CAN log holds: frames, duration, buses, ids with counts and rates, and which ids the
    database defines: the way to find what to put in the channel map."""
    raise typer.Exit(inspect_cli(log, dbc, json_output))


@app.command(epilog=epilog("init"))
def init(
    folder: Path = typer.Argument(..., metavar="DIR", help="the new study folder (must not exist or be empty)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help=QUIET_HELP),
) -> None:
    """Start a study: a commented mad-data.toml, a drivers.csv header and empty input folders."""
    from mad_data.can.tools import init_study

    written = _guarded(lambda: init_study(folder))
    if written == 2:
        raise typer.Exit(2)
    if not quiet:
        typer.echo(f"{folder}: study started ({len(written)} files and folders); next: mad-data validate {folder}")


@app.command(epilog=epilog("schemas"))
def schemas(
    out: Path = typer.Option(Path("schemas"), "--out", help="folder to write the JSON Schema files into"),
    force: bool = typer.Option(
        False, "--force", help="replace same-named files even if they are not earlier versions of the schemas"
    ),
) -> None:
    """Write the JSON Schema of every public record."""
    from mad_data.schemas import write_schemas

    written = _guarded(lambda: write_schemas(out, force=force))
    if written == 2:
        raise typer.Exit(2)
    for path in written:
        typer.echo(str(path))


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mad-data {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="print the version and exit"
    ),
) -> None:
    pass


def main() -> None:
    """The console script: a plain ``ingest`` or ``inspect`` runs without typer
    (:mod:`mad_data.cli_single`); every failure ends in one ``error:`` line and an exit code
    (2 for bad input, a usage error, a locked or unwritable output; 130 after Ctrl-C, 143 after
    SIGTERM). A usage error is one ``error:`` line too: what click says, and where the help is."""
    run_argv()
    usage_errors, aborts = click_exceptions()
    code = with_signals(lambda: app(standalone_mode=False), usage_errors, aborts, click_like_exit)
    sys.exit(code)


if __name__ == "__main__":
    main()
