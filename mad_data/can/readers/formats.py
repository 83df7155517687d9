"""Which format a log is: the registry of readers by suffix (python-can's ``MESSAGE_READERS``
shape), and the check that a file's first bytes do not say it is something else.

Every format's reader has the one signature of :class:`.base.ReadChunks`,
``read(path, *, limits=DEFAULT_LIMITS, keep=None) -> Iterator[FrameChunk]``; every entry here is a
:class:`.base.Reader` (``tests/test_reader_battery.py`` runs one battery over each).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mad_data.can.readers import asc, blf, candump, csvlog, generic, mf4
from mad_data.can.readers.base import Keep, ReadChunks, Reader
from mad_data.core.errors import InputError

__all__ = ["MAGIC", "READERS", "Format", "Keep", "Reader", "disguised", "log_format", "reader_for", "refuse_disguised"]


@dataclass(frozen=True)
class Format:
    """One log format, a :class:`.base.Reader`: its name in reports (python-can's for the same
    suffix), the function that reads it, the reader's name in the ingest report (or a function
    of the path giving it), and for text formats the check of one line."""

    format: str
    read: ReadChunks
    name: str | Callable[[Path], str]
    line_problem: Callable[[str], str | None] | None = None

    def describe(self, path: Path) -> str:
        return self.name(path) if callable(self.name) else self.name


#: suffix (without .gz) → reader; adding a format is adding a module and a line here
READERS: dict[str, Reader] = {
    ".blf": Format("blf", blf.iter_chunks, "mad-data blf"),
    ".asc": Format("asc", asc.iter_chunks, "mad-data asc", asc.line_problem),
    ".log": Format("log", candump.iter_chunks, "mad-data log", candump.line_problem),
    ".csv": Format("csv", csvlog.iter_chunks, csvlog.reader_name),
    ".trc": Format("trc", generic.iter_chunks, generic.NAME),
    ".mf4": Format("mf4", mf4.iter_chunks, mf4.reader_name),
    ".db": Format("db", generic.iter_chunks, generic.NAME),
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
