"""What an output folder may be, and the lock that keeps two writers out of it.

A command that replaces a whole folder (``build --out``, ``evaluate --out``, ``report --out``)
must never remove anything that is not its own earlier output. :func:`mad_data.engine.guard.check_build_out` refuses,
before any work, an ``--out`` that is the raw folder, lies inside it or above it, is an existing
file, or is a non-empty folder that holds no earlier build's manifest, and a previous build
whose folder has gained files the build did not write. A symbolic link given as ``--out`` is
followed on purpose: the build replaces the folder it points to and the link stays.

The lock is :class:`mad_data.engine.lock.OutputLock` (portable: ``flock`` on POSIX, ``msvcrt`` on
Windows), a file beside the *resolved* output folder, so two spellings of one folder meet at one lock
and nothing stays beside the output when the writer is done (see that module).
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import threading
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from mad_data.core.errors import InputError
from mad_data.engine.lock import OutputLock


def resolve_out(out: Path) -> Path:
    """The folder to write: ``out`` made absolute, a symlink followed to its target."""
    out = Path(os.path.abspath(out))
    if out.is_symlink():
        target = out.resolve()
        if not target.is_dir():
            raise InputError(
                out,
                f"is a symbolic link to {target}, which is not a folder; point it at a folder or choose another --out",
            )
        return target
    return out.parent.resolve() / out.name


def _relation(a: Path, b: Path) -> str | None:
    if a == b:
        return "is"
    if b in a.parents:
        return "inside"
    if a in b.parents:
        return "above"
    return None


def _files(root: Path) -> list[str]:
    found = []
    for folder, _dirs, names in os.walk(root):
        for name in names:
            found.append(Path(folder, name).relative_to(root).as_posix())
    return found


def own_leftovers(parent: Path, prefix: str) -> list[Path]:
    """Folders ``<prefix><pid>`` in ``parent``: a killed writer's staging trees (nothing else)."""
    return [p for p in parent.glob(f"{prefix}*") if p.name[len(prefix) :].isdigit()]


# -- the commit: two renames, and the recovery of an interrupted one --------------------------------

#: outputs whose commit finished while a Ctrl-C or SIGTERM waited (the CLI says so when it stops)
COMMITTED_UNDER_SIGNAL: list[Path] = []


def _phase(name: str) -> None:
    """Called at each step of the commit; a test replaces it to send a signal at that very step."""


@contextmanager
def deferred_signals() -> Iterator[list[int]]:
    """Hold Ctrl-C and SIGTERM until the block is done, then deliver them.

    The commit (two renames, then removing the old tree) must run to its end once it starts: a
    signal between the renames would leave no output, one while the old tree is removed a
    committed output and an exit that says "stopped". Python runs signal handlers in the main
    thread only, so swapping the handlers there defers the signal whichever thread the kernel
    gave it to (``pthread_sigmask`` would block it only in this thread). Elsewhere (a library
    caller's thread) nothing is deferred: there are no handlers to swap."""
    if threading.current_thread() is not threading.main_thread():
        yield []
        return
    caught: list[int] = []
    previous: dict[int, Any] = {}  # signal.signal's handlers: a callable, SIG_DFL, SIG_IGN or None

    def hold(signum: int, frame: FrameType | None) -> None:
        caught.append(signum)

    for number in (signal.SIGINT, signal.SIGTERM):
        previous[number] = signal.signal(number, hold)
    try:
        yield caught
    finally:
        for held, handler in previous.items():
            signal.signal(held, handler)
        for signum in dict.fromkeys(caught):
            handler = previous[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), signum)  # the default action, now that the handler is back


def restore_interrupted(out: Path, backup: Path) -> list[str]:
    """Undo a :func:`replace_folder` interrupted between its two renames (warnings returned)."""
    if backup.exists():
        if out.exists():
            return remove_stale([backup])
        backup.rename(out)
    return remove_stale(sorted(out.parent.glob(f".{out.name}.stale-*")))


def replace_folder(staging: Path, out: Path, backup: Path) -> list[str]:
    """Put the finished ``staging`` tree in place of ``out``: two renames, the old tree kept at
    ``backup`` in between (see :func:`restore_interrupted`), then removed. An old tree that cannot
    be removed is renamed aside (``.<out>.stale-…``) with a warning, so it never blocks the next
    commit; the next commit tries again to remove it."""
    _phase("before-renames")
    if out.exists():
        out.rename(backup)
    _phase("between-renames")
    staging.rename(out)
    _phase("after-renames")
    warnings = remove_stale([backup])
    _phase("after-removal")
    return warnings


def remove_stale(paths: Iterable[Path]) -> list[str]:
    """Remove old trees of this writer; one that will not go is moved aside and named in a warning."""
    warnings = []
    for path in paths:
        if not path.exists() and not path.is_symlink():
            continue
        try:
            shutil.rmtree(path)
        except OSError as exc:
            where = path
            if ".stale-" not in path.name:
                base = re.sub(r"\.(previous|[a-z]+-\d+)$", "", path.name)  # .<out>.previous, .<out>.building-<pid>
                aside = path.with_name(f"{base}.stale-{os.getpid()}-{time.time_ns()}")
                try:
                    path.rename(aside)
                    where = aside
                except OSError:
                    pass
            warnings.append(
                f"could not remove the old output tree {where} ({exc.strerror or exc}); "
                "it no longer blocks a build: remove it by hand"
            )
    return warnings


class StagedOutput:
    """One writer's whole-folder commit of ``out``: the lock, the clean-up of a killed writer's
    staging trees and of an interrupted commit, a fresh staging folder to write into, and on
    leaving the ``with`` block the two-rename commit (or, after an exception or :meth:`discard`,
    the staging folder removed and ``out`` untouched). Warnings about old trees that would not go
    are collected in ``warnings``.

    ``kind`` names the files beside ``out`` while it writes: ``.<out>.<lock>``,
    ``.<out>.<kind>-<pid>``, ``.<out>.<backup>``; none of them stays when it is done. ``out`` is
    resolved first (:func:`resolve_out`): a symbolic link is followed, and its target is written."""

    def __init__(self, out: Path, what: str, kind: str, lock: str = "lock", backup: str = "previous"):
        self.out = resolve_out(out)  # every spelling of one folder takes one lock and one staging name
        parent, name = self.out.parent, self.out.name
        self.lock = OutputLock(parent / f".{name}.{lock}", what)
        self.prefix = f".{name}.{kind}-"
        self.backup = parent / f".{name}.{backup}"
        self.staging = parent / f"{self.prefix}{os.getpid()}"
        self.warnings: list[str] = []
        self.committed = False
        self._discarded = False

    def __enter__(self) -> StagedOutput:
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.lock.__enter__()
        try:
            self.warnings += restore_interrupted(self.out, self.backup)
            self.warnings += remove_stale(own_leftovers(self.out.parent, self.prefix))
            self.staging.mkdir(parents=True)
        except BaseException:
            self.lock.__exit__(None, None, None)
            raise
        return self

    def discard(self) -> None:
        """Leave ``out`` as it is (nothing changed) and remove the staging folder."""
        self._discarded = True

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, traceback: TracebackType | None
    ) -> None:
        # the commit, or the removal of the staging tree, and the release of the lock run to their
        # end: a signal meanwhile is delivered after them (see deferred_signals)
        with deferred_signals() as caught:
            try:
                if exc_type is None and not self._discarded:
                    try:
                        self.warnings += replace_folder(self.staging, self.out, self.backup)
                        self.committed = True
                    except BaseException:
                        if self.backup.exists() and not self.out.exists():  # failed between the renames
                            self.backup.rename(self.out)
                        shutil.rmtree(self.staging, ignore_errors=True)
                        raise
                else:
                    shutil.rmtree(self.staging, ignore_errors=True)
            finally:
                self.lock.__exit__(None, None, None)
                if caught and self.committed:
                    COMMITTED_UNDER_SIGNAL.append(self.out)
