"""Errors that name the input at fault.

Every reader raises :class:`InputError` with the file, and where known the line and field, so
that the CLI can print ``error: <path>:<line>: <message>`` and exit 2 without a traceback.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any


class InputError(Exception):
    """A problem with an input file: which file, which line or field, what was expected."""

    def __init__(
        self,
        path: str | Path | None,
        message: str,
        *,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = str(path) if path is not None else None
        self.message = message
        self.line = line
        self.field = field
        super().__init__(str(self))

    def location(self) -> str:
        """``path[:line]``; empty for a problem of no file (a command-line flag names itself)."""
        where = self.path or ("<input>" if self.line is not None else "")
        if self.line is not None:
            where += f":{self.line}"
        return where

    def describe(self) -> str:
        if self.field:
            return f"{self.field}: {self.message}"
        return self.message

    def __str__(self) -> str:  # the CLI prints exactly this after "error: "
        where = self.location()
        return f"{where}: {self.describe()}" if where else self.describe()

    def __reduce__(self) -> tuple[Any, ...]:  # keep path/line/field when crossing a process boundary
        return (_rebuild, (type(self), self.path, self.message, self.line, self.field))


def _rebuild(cls: type[InputError], path: str, message: str, line: int | None, field: str | None) -> InputError:
    return cls(path, message, line=line, field=field)


class ConfigError(InputError):
    """A problem with ``mad-data.toml`` or a value in it."""


class BuildLockedError(Exception):
    """Another build holds the lock on the output folder."""


def regular_file(path: str | Path, what: str = "a file") -> None:
    """Refuse ``path`` unless it is a regular file (after links): a FIFO blocks a read forever, a
    device like ``/dev/zero`` never ends, a folder cannot be read; an InputError says which."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise InputError(path, f"cannot be read: {exc.strerror or exc}; expected {what}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
        raise InputError(path, f"{kind}, not a regular file; expected {what}")


_KINDS = {
    stat.S_IFDIR: "a folder",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def input_file(path: str | Path, missing: str, what: str = "a file") -> Path:
    """``path`` as an input to read: ``missing`` (an InputError) when there is nothing by that
    name, refused when it is not a regular file (:func:`regular_file`) or cannot be opened for
    reading (permissions), so that a reader never meets any of these half-way through."""
    if not os.path.lexists(path):
        raise InputError(path, missing)
    regular_file(path, what)
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise InputError(path, f"cannot be read: {exc.strerror or exc}") from None
    return Path(path)


def read_bytes(path: str | Path, what: str = "a file") -> bytes:
    """A regular file's bytes, or an InputError: not a regular file, or not readable (permissions)."""
    regular_file(path, what)
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot be read: {exc.strerror or exc}") from None


def read_text(path: str | Path, encoding: str = "utf-8-sig") -> str:
    """A text file's contents, or an InputError naming the line of the first undecodable byte
    (or saying that it is not a regular file, or not readable)."""
    data = read_bytes(path, f"a {encoding.replace('-sig', '').upper()} text file")
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(
            path,
            f"not {encoding.replace('-sig', '').upper()} text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            f"expected {encoding.replace('-sig', '').upper()}",
            line=line,
        ) from None
