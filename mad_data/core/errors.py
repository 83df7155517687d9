"""Errors that name the input at fault.

Every reader raises :class:`InputError` with the file, and where known the line and field, so
that the CLI can print ``error: <path>:<line>: <message>`` and exit 2 without a traceback.
"""

from __future__ import annotations

from pathlib import Path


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
        super().__init__(self.location() + ": " + self.describe())

    def location(self) -> str:
        where = self.path or "<input>"
        if self.line is not None:
            where += f":{self.line}"
        return where

    def describe(self) -> str:
        if self.field:
            return f"{self.field}: {self.message}"
        return self.message

    def __str__(self) -> str:  # the CLI prints exactly this after "error: "
        return self.location() + ": " + self.describe()

    def __reduce__(self):  # keep path/line/field when crossing a process boundary
        return (_rebuild, (type(self), self.path, self.message, self.line, self.field))


def _rebuild(cls, path, message, line, field):
    return cls(path, message, line=line, field=field)


class ConfigError(InputError):
    """A problem with ``mad-data.toml`` or a value in it."""


class BuildLockedError(Exception):
    """Another build holds the lock on the output folder."""


def read_text(path: str | Path, encoding: str = "utf-8-sig") -> str:
    """A text file's contents, or an InputError naming the line of the first undecodable byte."""
    data = Path(path).read_bytes()
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputError(
            path,
            f"not {encoding.replace('-sig', '')} text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
            line=line,
        ) from None
