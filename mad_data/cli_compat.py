"""What differs between the typer and click releases the bounds allow, in one place: typer >= 0.22
vendors its own click (``typer._click``) and raises its own copies of click's exceptions, which are
not click's classes, so a CLI catching only ``click.ClickException`` lets every usage error through
as a traceback."""

from __future__ import annotations

import sys


def click_exceptions() -> tuple[tuple[type[BaseException], ...], tuple[type[BaseException], ...]]:
    """``(usage errors, aborts)``: the exception classes of click and of the click that typer
    vendors (typer 0.2x raises its own copies, which are not click's classes)."""
    usage: list[type[BaseException]] = []
    abort: list[type[BaseException]] = []
    try:  # typer >= 0.22 does not need click itself: it may not be installed at all
        import click
    except ImportError:
        pass
    else:
        usage.append(click.ClickException)
        abort.append(click.exceptions.Abort)
    try:
        from typer._click import exceptions as vendored  # typer >= 0.22: its own click
    except ImportError:
        pass
    else:
        usage.append(vendored.ClickException)
    try:
        from typer.exceptions import Abort  # typer >= 0.22; older typers use click's
    except ImportError:
        pass
    else:
        abort.append(Abort)
    return tuple(dict.fromkeys(usage)), tuple(dict.fromkeys(abort))


def click_like_exit(exc: BaseException) -> int | None:
    """The exit code of an exception that is a click ``Exit`` or usage error by its class's name,
    for a typer that vendors click under a path :func:`click_exceptions` does not know (its
    classes are copies, not click's): an ``Exit`` gives its code, a usage error is shown as
    :func:`usage_line` and gives its code (2). None: not one of these, let it propagate."""
    names = {cls.__name__ for cls in type(exc).__mro__}
    if "Exit" in names:
        return int(getattr(exc, "exit_code", 0) or 0)
    if "ClickException" in names and callable(getattr(exc, "format_message", None)):
        print(usage_line(exc), file=sys.stderr)
        return int(getattr(exc, "exit_code", 2))
    return None


def usage_line(exc: BaseException) -> str:
    """A click usage error (a misspelt command or option, a missing or ill-typed value) as one
    ``error:`` line, as every other failure ends: what click says, and where the help is."""
    message = "; ".join(part.strip() for part in exc.format_message().splitlines() if part.strip())  # type: ignore[attr-defined]
    path = getattr(getattr(exc, "ctx", None), "command_path", None)
    return f"error: {message}" + (f" (see '{path} --help')" if path else "")
