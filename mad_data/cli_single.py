"""The single-log commands (``ingest``, ``inspect``) run as a process without typer.

Typer (its import, click's, and a pydantic adapter built for every parameter of the command run)
cost 0.04-0.08 s of CPU of a warm ``mad-data ingest`` that decodes a 1 M-frame log in 0.2 s, and
kept pydantic in a process that otherwise needs none (:mod:`mad_data.can.plain`).
So every process entry point (``mad-data``, ``python -m mad_data``, ``python -m mad_data.cli``)
first offers its arguments to :func:`run_argv`: a plain ``ingest`` or ``inspect`` call is parsed
here (argparse, the same options as cli.py's commands) and run by the same functions the typer
commands call, with the same output and exit codes. Anything else (``--help``, shell completion,
any usage error, every other command) is left to typer, so help and usage errors stay click's,
byte for byte.

Also the one place of the error and signal handling both paths share (cli.py imports it).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from mad_data.core.errors import BuildLockedError, InputError

COMMANDS = ("ingest", "inspect")


def _os_error(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else "<output>"
    return f"{where}: {exc.strerror or exc}"


def _guarded(call):
    """``call()``; an InputError, a locked output, an executor error or an OSError becomes one
    ``error:`` line on standard error and exit status 2 (returned); otherwise ``call``'s value."""
    try:
        return call()
    except OSError as exc:
        print(f"error: {_os_error(exc)}", file=sys.stderr)
    except Exception as exc:  # an ExecutorError only once a command imported the executor (~15 ms)
        executor_error = getattr(sys.modules.get("mad_data.engine.executor"), "ExecutorError", ())
        if not isinstance(exc, (InputError, BuildLockedError, executor_error)):
            raise
        print(f"error: {exc}", file=sys.stderr)
    return 2


def ingest_cli(
    log: Path,
    dbc: Path,
    channel: list[str],
    out: Path,
    *,
    unit: Sequence[str] = (),
    full_scale: Sequence[str] = (),
    rate: float = 10.0,
    bus: int | None = None,
    json_output: bool = False,
    quiet: bool = False,
    force: bool = False,
) -> int:
    """``mad-data ingest``: the report (or its JSON) on standard output; 0, or 2 on bad input."""
    from mad_data.can.single import ingest_one, parse_full_scales, parse_pairs, report_lines

    def run():
        channels, units = parse_pairs(list(channel), "--channel"), parse_pairs(list(unit), "--unit")
        scales = parse_full_scales(list(full_scale))
        options = {"units": units, "rate_hz": rate, "bus": bus, "full_scales": scales, "force": force}
        return ingest_one(log, dbc, channels, out, plain=True, **options)

    outcome = _guarded(run)
    if outcome == 2:
        return 2
    if json_output:
        import json

        print(json.dumps(outcome.report.model_dump(mode="json"), indent=2, sort_keys=True), flush=True)
    elif not quiet:
        for line in report_lines(outcome.report):
            print(line)
        print(f"{outcome.out}: {outcome.rows} row(s)", flush=True)
    return 0


def inspect_cli(log: Path, dbc: Path | None = None, json_output: bool = False) -> int:
    """``mad-data inspect``: what the log holds on standard output; 0, or 2 on bad input."""
    from mad_data.can.tools import inspect_log, inspection_lines

    found = _guarded(lambda: inspect_log(log, dbc))
    if found == 2:
        return 2
    if json_output:
        import json

        print(json.dumps(found.as_dict(), indent=2), flush=True)
    else:
        for line in inspection_lines(found):
            print(line)
        sys.stdout.flush()
    return 0


class _NotOurs(Exception):
    """The arguments are not a plain single-log call: typer parses them (and says what is wrong)."""


def _parser(command: str):
    import argparse

    class Parser(argparse.ArgumentParser):
        def error(self, message):  # never argparse's own message: click's, from the typer path
            raise _NotOurs(message)

    parser = Parser(prog=f"mad-data {command}", add_help=False, allow_abbrev=False, exit_on_error=False)
    parser.add_argument("log", type=Path)
    parser.add_argument("--json", dest="json_output", action="store_true")
    if command == "inspect":
        parser.add_argument("--dbc", type=Path)
        return parser
    parser.add_argument("--dbc", type=Path, required=True)
    parser.add_argument("--channel", action="append", required=True)
    parser.add_argument("--unit", action="append", default=[])
    parser.add_argument("--full-scale", dest="full_scale", action="append", default=[])
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--bus", type=int)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--quiet", "-q", action="store_true")
    parser.add_argument("--force", action="store_true")
    return parser


def parse_single(argv: list[str]):
    """``(command, options)`` of a plain ``ingest``/``inspect`` call; None for anything typer
    should see: another command, ``--help``, shell completion, an option or value argparse and
    click might read differently (any parse error)."""
    if not argv or argv[0] not in COMMANDS or "--help" in argv:
        return None
    if any(key.startswith("_") and key.endswith("_COMPLETE") for key in os.environ):
        return None
    from argparse import ArgumentError

    try:
        return argv[0], _parser(argv[0]).parse_args(argv[1:])
    except (_NotOurs, ArgumentError):
        return None


_TERMINATED: list[int] = []  # set by the handler: the work stops as after Ctrl-C


def _on_sigterm(signum, frame) -> None:
    """SIGTERM is handled as Ctrl-C is: the work stops, nothing half-written stays."""
    _TERMINATED.append(signum)
    raise KeyboardInterrupt


def with_signals(call, usage_errors: tuple = (), aborts: tuple = (), click_like=None) -> int:
    """``call()``'s exit code, every failure ending in one ``error:`` line and an exit code (2 for
    bad input, a usage error, a locked or unwritable output; 130 after Ctrl-C, 143 after SIGTERM).
    ``usage_errors``, ``aborts``, ``click_like``: the typer path's click exceptions."""
    import signal

    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        code = call()
    except KeyboardInterrupt:
        code = 130
    except EOFError as exc:  # a truncated input; typer's path sees it as an Abort (and its newline)
        print(file=sys.stderr)
        print(f"error: unexpected end of input ({exc})", file=sys.stderr)
        code = 2
    except aborts as exc:  # an EOFError inside a typer command
        print(f"error: unexpected end of input ({exc.__cause__ or 'EOF'})", file=sys.stderr)
        code = 2
    except usage_errors as exc:  # a misspelt command or option, a missing or ill-typed value
        from mad_data.cli_compat import usage_line

        print(usage_line(exc), file=sys.stderr)
        code = getattr(exc, "exit_code", 2)
    except BrokenPipeError:  # standard output closed early (| head): quietly 1, as click does
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more to flush there
        code = 1
    except OSError as exc:  # disk full, a read-only folder, a vanished file
        print(f"error: {_os_error(exc)}", file=sys.stderr)
        code = 2
    except Exception as exc:  # a vendored click at a path click_exceptions does not know
        found = click_like(exc) if click_like is not None else None
        if found is None:
            raise
        code = found
    finally:
        signal.signal(signal.SIGTERM, previous)
    if code == 130 or _TERMINATED:
        from mad_data.engine.commit import COMMITTED_UNDER_SIGNAL

        stopped = "terminated" if _TERMINATED else "interrupted"
        if COMMITTED_UNDER_SIGNAL:  # the signal came while the output was being committed: it was
            done = ", ".join(str(p) for p in COMMITTED_UNDER_SIGNAL)
            print(f"{stopped} after the commit: {done} holds the new output, complete", file=sys.stderr)
        else:
            print(stopped, file=sys.stderr)
        code = 143 if _TERMINATED else 130
    return code if isinstance(code, int) else 0


def run_parsed(command: str, options) -> int:
    """Run a call :func:`parse_single` parsed."""
    if command == "inspect":
        return inspect_cli(options.log, options.dbc, options.json_output)
    fields = vars(options)
    return ingest_cli(
        **{name: fields[name] for name in ("log", "dbc", "channel", "out")},
        **{name: fields[name] for name in ("unit", "full_scale", "rate", "bus", "json_output", "quiet", "force")},
    )


def run_argv(argv: list[str] | None = None) -> None:
    """Run ``argv`` (default: the process's) and exit when it is a plain single-log call; return
    (having done nothing) otherwise, for the typer app to take it."""
    parsed = parse_single(sys.argv[1:] if argv is None else argv)
    if parsed is not None:
        sys.exit(with_signals(lambda: run_parsed(*parsed)))
