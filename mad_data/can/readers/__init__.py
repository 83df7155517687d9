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
from mad_data.errors import InputError


def _csv(path: Path) -> Iterator[FrameChunk]:
    layout = csvlog.sniff(path)
    if layout == "panda":
        return csvlog.iter_panda_chunks(path)
    if layout == "python-can":
        return generic.iter_chunks(path)
    header = ",".join(csvlog.header_of(path))[:80]
    raise InputError(path, f"unknown CSV layout (header {header!r}); expected "
                     f"{','.join(csvlog.PANDA)} or {','.join(csvlog.PYTHON_CAN)}", line=1)


READERS: dict[str, Callable[[Path], Iterator[FrameChunk]]] = {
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


def iter_chunks(path: Path, keep=None) -> Iterator[FrameChunk]:
    """Frame chunks of any supported log. ``keep(ids, extended) -> mask``, when given, lets a
    text reader skip parsing and checking the payloads of other frames (their time, id and
    length are still read)."""
    fmt = log_format(path)
    if keep is not None and fmt in _KEEPING:
        return _KEEPING[fmt](path, keep=keep)
    return READERS[fmt](path)


def reader_name(path: Path) -> str:
    fmt = log_format(path)
    if fmt == "csv":
        return f"mad-data csv ({csvlog.sniff(path) or 'unknown'})"
    if READERS[fmt] is generic.iter_chunks:
        return "python-can LogReader"
    return f"mad-data {fmt}"
