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

Adding a format is adding a module and a line in :data:`.formats.READERS`, the one registry;
:mod:`.formats` also tells a log's format from its name and refuses files whose first bytes
say they are something else.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from mad_data.can.frames import FrameChunk
from mad_data.can.readers.base import DEFAULT_LIMITS, Keep, Limits, ReadChunks, Reader
from mad_data.can.readers.formats import READERS, Format, disguised, log_format, reader_for, refuse_disguised
from mad_data.can.readers.text import text_lines
from mad_data.core.errors import InputError

__all__ = [
    "READERS",
    "Format",
    "Keep",
    "ReadChunks",
    "Reader",
    "check_text_log",
    "disguised",
    "iter_chunks",
    "log_format",
    "reader_for",
    "reader_name",
    "refuse_disguised",
    "scan_text_log",
]


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    """Frame chunks of any supported log, with the signature of every format's reader
    (:class:`.base.ReadChunks`). ``keep(ids, extended) -> mask``, when given, lets a text reader
    skip parsing and checking the payloads of other frames (their time, id and length are still
    read). ``limits``: what one log may cost (:class:`.base.Limits`).

    A file whose first bytes are another format's signature is refused before it is read."""
    reader = reader_for(path)
    refuse_disguised(path, reader.format)
    return reader.read(path, limits=limits, keep=keep)


def reader_name(path: Path) -> str:
    return reader_for(path).describe(path)


def check_text_log(path: Path, fmt: str, limits: Limits | None = None) -> list[InputError]:
    """Malformed lines of a candump or ASC log, each as an :class:`InputError` with its line."""
    return scan_text_log(path, fmt, limits)[0]


def scan_text_log(
    path: Path, fmt: str, limits: Limits | None = None, keep_first: int | None = None
) -> tuple[list[InputError], int]:
    """``(problems, count)``: the malformed lines of a candump or ASC log (only the first
    ``keep_first`` of them kept, when given) and how many there are; nothing for other formats."""
    problems: list[InputError] = []
    count = 0
    line_problem = next((reader.line_problem for reader in READERS.values() if reader.format == fmt), None)
    if line_problem is None:
        return problems, count
    for number, line in text_lines(path, limits):
        text = line.rstrip("\r")
        if not text.strip():
            continue
        problem = line_problem(text)
        if problem:
            count += 1
            if keep_first is None or len(problems) < keep_first:
                problems.append(InputError(path, problem, line=number))
    return problems, count
