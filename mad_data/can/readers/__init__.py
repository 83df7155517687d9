"""One reader per log format, chosen by suffix (``.gz`` allowed for text logs) and, for CSV,
by the header line. Every reader yields :class:`~mad_data.can.frames.FrameChunk` s.

| format | reader |
| --- | --- |
| ``.blf`` | :mod:`.blf` (arrays straight from the inflated containers) |
| ``.asc`` | :mod:`.asc` (numpy tokenizer) |
| ``.log`` (candump) | :mod:`.candump` (numpy tokenizer) |
| ``.csv`` panda/strym layout | :mod:`.csvlog` (pyarrow) |
| ``.mf4`` | :mod:`.mf4` (asammdf) |
| ``.csv`` python-can layout, ``.trc``, ``.db`` | :mod:`.generic` (python-can ``LogReader``) |

Adding a format is adding a module and a line in :data:`READERS`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

from mad_data.can.frames import FrameChunk
from mad_data.can.logs import log_format
from mad_data.can.readers import asc, blf, candump, csvlog, generic, mf4
from mad_data.can.readers.base import DEFAULT_LIMITS, Limits
from mad_data.core.errors import InputError


def _csv(path: Path, limits: Limits = DEFAULT_LIMITS) -> Iterator[FrameChunk]:
    layout = csvlog.sniff(path, limits)
    if layout == "panda":
        return csvlog.iter_panda_chunks(path, limits=limits)
    if layout == "python-can":
        return generic.iter_chunks(path, limits=limits)
    header = ",".join(csvlog.header_of(path))[:80]
    raise InputError(path, f"unknown CSV layout (header {header!r}); expected "
                     f"{','.join(csvlog.PANDA)} or {','.join(csvlog.PYTHON_CAN)}", line=1)


READERS: dict[str, Callable[..., Iterator[FrameChunk]]] = {
    "blf": blf.iter_chunks,
    "asc": asc.iter_chunks,
    "log": candump.iter_chunks,
    "csv": _csv,
    "mf4": mf4.iter_chunks,
    "trc": generic.iter_chunks,
    "db": generic.iter_chunks,
}


#: readers that can skip the payloads of frames nobody wants
_KEEPING = {"asc": asc.iter_chunks, "log": candump.iter_chunks}


def iter_chunks(path: Path, keep=None, limits: Limits = DEFAULT_LIMITS) -> Iterator[FrameChunk]:
    """Frame chunks of any supported log. ``keep(ids, extended) -> mask``, when given, lets a
    text reader skip parsing and checking the payloads of other frames (their time, id and
    length are still read). ``limits``: what one log may cost (:class:`.base.Limits`).

    A file whose first bytes are another format's signature is refused before it is read."""
    fmt = log_format(path)
    refuse_disguised(path, fmt)
    if keep is not None and fmt in _KEEPING:
        return _KEEPING[fmt](path, keep=keep, limits=limits)
    return READERS[fmt](path, limits=limits)


#: leading bytes → what a file holding them is
MAGIC = ((b"LOGG", "BLF"), (b"\x1f\x8b", "gzip"), (b"MDF     ", "MF4"), (b"UnFinMF ", "MF4"),
         (b"SQLite format 3\0", "SQLite"), (b"PK\x03\x04", "zip"))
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


def reader_name(path: Path) -> str:
    fmt = log_format(path)
    if fmt == "csv":
        return f"mad-data csv ({csvlog.sniff(path) or 'unknown'})"
    if READERS[fmt] is generic.iter_chunks:
        return "python-can LogReader"
    return f"mad-data {fmt}"
