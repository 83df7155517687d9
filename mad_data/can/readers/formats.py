"""Which format a log is: the registry of readers by suffix (python-can's ``MESSAGE_READERS``
shape), and the check that a file's first bytes do not say it is something else.

Every format's reader has the one signature of :class:`.base.ReadChunks`,
``read(path, *, limits=DEFAULT_LIMITS, keep=None) -> Iterator[FrameChunk]``; every entry here is a
:class:`.base.Reader` (``tests/test_reader_battery.py`` runs one battery over each).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mad_data.can.readers.base import Keep, ReadChunks, Reader
from mad_data.core.errors import InputError

if TYPE_CHECKING:  # not run: the readers load when a log of theirs is read (Format._module); named
    # here for the type checker, the import graph and the stages' code digest (engine/code.py)
    from mad_data.can.readers import asc, blf, candump, csvlog, generic, mf4  # noqa: F401

__all__ = ["MAGIC", "READERS", "Format", "Keep", "Reader", "disguised", "log_format", "reader_for", "refuse_disguised"]


@dataclass(frozen=True)
class Format:
    """One log format, a :class:`.base.Reader`: its name in reports (python-can's for the same
    suffix), the module of ``mad_data.can.readers`` that reads it, the reader's name in the ingest
    report (a string, or the name of the module's attribute giving it: a string, or a function of
    the path), and for text
    formats the name of the module's check of one line.

    The module is imported when the format is first read, not with the registry: a command that
    reads one log pays for one reader (the MF4 one brings asammdf's machinery, the generic one
    python-can)."""

    format: str
    module: str
    name: str = ""
    name_of: str | None = None
    line_check: str | None = None

    def _module(self):
        return importlib.import_module(f"mad_data.can.readers.{self.module}")

    @property
    def read(self) -> ReadChunks:
        reader: ReadChunks = self._module().iter_chunks
        return reader

    @property
    def line_problem(self) -> Callable[[str], str | None] | None:
        return None if self.line_check is None else getattr(self._module(), self.line_check)

    def describe(self, path: Path) -> str:
        if self.name_of is None:
            return self.name
        name = getattr(self._module(), self.name_of)
        return str(name(path) if callable(name) else name)


#: suffix (without .gz) → reader; adding a format is adding a module and a line here
READERS: dict[str, Reader] = {
    ".blf": Format("blf", "blf", "mad-data blf"),
    ".asc": Format("asc", "asc", "mad-data asc", line_check="line_problem"),
    ".log": Format("log", "candump", "mad-data log", line_check="line_problem"),
    ".csv": Format("csv", "csvlog", name_of="reader_name"),
    ".trc": Format("trc", "generic", name_of="NAME"),
    ".mf4": Format("mf4", "mf4", name_of="reader_name"),
    ".db": Format("db", "generic", name_of="NAME"),
}


def reader_for(path: Path) -> Reader:
    """The reader of a log, by its suffix (``.gz`` allowed after it)."""
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes = suffixes[:-1]
    if not suffixes or suffixes[-1] not in READERS:
        raise InputError(
            path,
            f"unknown CAN log format {''.join(path.suffixes) or '(no suffix)'!r}; "
            f"expected one of {', '.join(sorted(READERS))} (optionally .gz)",
        )
    return READERS[suffixes[-1]]


def log_format(path: Path) -> str:
    return reader_for(path).format


#: leading bytes → what a file holding them is
MAGIC = (
    (b"LOGG", "BLF"),
    (b"\x1f\x8b", "gzip"),
    (b"MDF     ", "MF4"),
    (b"UnFinMF ", "MF4"),
    (b"SQLite format 3\0", "SQLite"),
    (b"PK\x03\x04", "zip"),
)
_EXPECTED = {"blf": "BLF", "mf4": "MF4", "db": "SQLite"}
_TEXT = ("asc", "log", "csv", "trc")


def looks_like(path: Path) -> str | None:
    """The format a file's first bytes say it is (``BLF``, ``gzip``, ``MF4``, ``SQLite``, ``zip``,
    ``binary`` for text with NUL bytes), or ``None`` when they say nothing."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096)
    except OSError:
        return None
    for magic, name in MAGIC:
        if head.startswith(magic):
            return name
    control = sum(head.count(bytes([c])) for c in (*range(9), *range(14, 32), 127))
    return "binary" if b"\0" in head or control > len(head) // 100 else None


def disguised(path: Path, fmt: str | None = None) -> str | None:
    """Why the file is not what its name says, when its first bytes say so; ``None`` otherwise."""
    fmt = fmt or log_format(path)
    gz = path.suffix.lower() == ".gz"
    if gz and fmt not in _TEXT:  # the binary readers seek in the file: they read it as it is
        return f"{_EXPECTED.get(fmt, fmt)} logs are read uncompressed (only text logs may be .gz); gunzip it first"
    found = looks_like(path)
    expected = "gzip" if gz else _EXPECTED.get(fmt)
    if found is None or found == expected:
        return None
    if found == "binary":
        if gz or fmt not in _TEXT:
            return None
        return f"looks like a binary file (NUL or control bytes in its first 4 KiB), not a {fmt} text log"
    named = "".join(path.suffixes[-2:]) if gz else path.suffix
    return f"looks like {found} (by its first bytes), not what its name {named!r} says"


def refuse_disguised(path: Path, fmt: str | None = None) -> None:
    problem = disguised(path, fmt)
    if problem:
        raise InputError(path, problem, field="offset 0")
