"""The output lock, portable: an exclusive, non-blocking lock on a file beside the output folder.

One interface over the two operating-system locks: ``fcntl.flock`` on POSIX, ``msvcrt.locking``
(the file's first byte) on Windows. Each is imported when a lock is taken or released, never at
module level, so every module of the package imports on both (a test imports them all with
``fcntl`` made unimportable). The semantics are the same on both: exclusive, non-blocking (a held
lock is refused at once with a :class:`~mad_data.core.errors.BuildLockedError` naming the folder),
and dropped by the kernel when the holder's process dies.

The lock file lies beside the *resolved* output folder (``.<out>.lock``), so two spellings of one
folder (a symbolic link, ``..``) meet at one lock. Nothing stays beside the output when the writer
is done: the holder unlinks the file before it unlocks, and a writer that locked a file checks that
the path still names that very file (same device and inode) and otherwise starts again. That check
is what makes removal safe: a second writer that opened the file just before the first removed it
holds a lock on a file no one else can find, sees the path gone or renamed to another file, and
retries; unlinking while still holding the lock means no one can be between "locked" and "checked"
on the removed file with the path still naming it. A killed holder's file stays until the next
writer takes it over and removes it. A lock in a per-user temporary folder would leave nothing
beside the output either, but it would not keep two users (or two machines sharing the folder)
apart, and temporary-file cleaners may remove a held lock.

The descriptor is registered here so that a worker process forked while the lock is held closes
its copy at once (:func:`close_inherited_locks`): a worker left running after its parent was killed
then holds no lock, and the next build is not blocked.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from types import TracebackType
from typing import IO

from mad_data.core.errors import BuildLockedError

#: descriptors of the locks this process holds (a forked child closes its copies)
_HELD: set[int] = set()

#: Windows has no flock; there msvcrt locks a byte range (the first byte) of the open file
_WINDOWS = os.name == "nt"


def close_inherited_locks() -> None:
    """In a forked worker: close the copies of the parent's lock descriptors."""
    for fd in list(_HELD):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


def try_lock(handle: IO[str]) -> bool:
    """Take an exclusive lock on the open file ``handle`` without waiting; False if another holds it."""
    if _WINDOWS:
        import msvcrt

        handle.seek(0)
        try:
            msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined,unused-ignore]
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def unlock(handle: IO[str]) -> None:
    """Release the lock :func:`try_lock` took on ``handle``."""
    if _WINDOWS:
        import msvcrt

        handle.seek(0)
        msvcrt.locking(handle.fileno(), msvcrt.LK_UNLCK, 1)  # type: ignore[attr-defined,unused-ignore]
        return
    import fcntl

    fcntl.flock(handle, fcntl.LOCK_UN)


def _names(path: Path, handle: IO[str]) -> bool:
    """Whether ``path`` still names the open file ``handle``."""
    try:
        now = os.stat(path)
    except FileNotFoundError:
        return False
    held = os.fstat(handle.fileno())
    return (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino)


class OutputLock:
    """An exclusive, non-blocking lock on the file ``path``, removed when released; ``what`` names
    the writer in the error (``build``, ``evaluation``, ``report``, ``sample``)."""

    #: attempts at taking a lock whose file another writer keeps removing under us
    ATTEMPTS = 50

    def __init__(self, path: Path, what: str = "build"):
        self.path = Path(path)
        self.what = what
        self.handle: IO[str] | None = None

    def __enter__(self) -> OutputLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(self.ATTEMPTS):
            handle = open(self.path, "a+")  # noqa: SIM115 - held open past this block, closed in __exit__
            if not try_lock(handle):
                handle.close()
                raise BuildLockedError(
                    f"another {self.what} is writing {self.path.parent}; lock file {self.path}"
                ) from None
            if _names(self.path, handle):  # else the holder removed it between our open and lock
                self.handle = handle
                _HELD.add(handle.fileno())
                return self
            handle.close()
        raise BuildLockedError(f"could not take the lock {self.path}: its file keeps being replaced")

    def __exit__(
        self,
        exc_type: type[BaseException] | None = None,
        exc: BaseException | None = None,
        traceback: TracebackType | None = None,
    ) -> None:
        handle = self.handle
        if handle is None:  # not held
            return
        self.handle = None
        _HELD.discard(handle.fileno())
        try:
            if not _WINDOWS:  # Windows cannot remove an open file; it is removed after close
                self.path.unlink(missing_ok=True)  # before unlocking: see the module's docstring
        finally:
            unlock(handle)
            handle.close()
        if _WINDOWS:
            with contextlib.suppress(OSError):  # another writer has it open (and will remove it)
                self.path.unlink(missing_ok=True)
