"""Any format python-can reads without a reader of ours (TRC, SQLite, python-can's CSV), in
chunks of ``Message`` objects turned into arrays. Slower than the dedicated readers, but complete.

python-can reads these unbounded and quietly: a line of any length, a payload of any size, a bad
TRC line logged to stderr and dropped, a bad CSV line ending the read. Here a text log reaches
python-can through :class:`_Lines` (bounded lines, each numbered), a frame whose payload cannot
exist is a bad frame counted with its line, and a line python-can cannot parse is a bad frame too
(its warning captured, not printed) — the way the native readers count bad lines.
"""

from __future__ import annotations

import io
import logging
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, from_messages
from mad_data.can.readers.base import CHUNK_FRAMES, DEFAULT_LIMITS, Keep, Limits, open_binary
from mad_data.core.errors import InputError

#: the reader's name in the ingest report
NAME = "python-can LogReader"

#: the most data bytes a classic and a CAN FD frame hold
CLASSIC_BYTES, FD_BYTES = 8, 64


class _Lines(io.TextIOBase):
    """A text log's lines for python-can: each at most ``can.max_line_bytes`` (a longer one is an
    InputError naming it), numbered (``number``: the line last handed out), gzip bounded by
    :func:`open_binary`. ``header`` collects the leading lines a reader needs again when it is
    restarted after a line it could not parse; ``replay`` hands them out once more."""

    def __init__(self, path: Path, limits: Limits, is_header):
        super().__init__()
        self.path = path
        self.max_line = limits.max_line_bytes
        self.handle = open_binary(path, limits)
        self.number = 0
        self.header: list[str] = []
        self.replay: list[str] = []
        self._is_header = is_header
        self.in_header = True  # every line handed out so far was a header line

    def readable(self) -> bool:
        return True

    def readline(self, size: int = -1) -> str:
        if self.replay:
            return self.replay.pop(0)
        raw = self.handle.readline(self.max_line + 1)
        if not raw:
            return ""
        self.number += 1
        if len(raw) > self.max_line and not raw.endswith(b"\n"):
            raise InputError(
                self.path,
                f"line longer than can.max_line_bytes = {self.max_line} bytes (no newline within that many bytes)",
                line=self.number,
            )
        text = raw.decode("utf-8", "replace")
        if self.in_header and self._is_header(self.number, text):
            self.header.append(text)
        else:
            self.in_header = False
        return text

    def __next__(self) -> str:
        line = self.readline()
        if not line:
            raise StopIteration
        return line

    def __iter__(self):
        return self

    def restart(self) -> None:
        """The next lines handed out are the header again (for a fresh reader), then the rest."""
        self.replay = list(self.header)

    def close(self) -> None:
        try:
            self.handle.close()
        finally:
            super().close()


#: which leading lines a text format's reader needs again on a restart
_HEADERS = {
    ".trc": lambda number, text: text.strip().startswith(";"),
    ".csv": lambda number, text: number == 1,
}


#: TRC record types that are not frames, which python-can drops by design (status, error
#: counter, error frame, event; PEAK's 1.x warning and error lines)
_NOT_FRAMES = {"ST", "EC", "ER", "EV", "Warng", "Error"}


class _Captured(logging.Handler):
    """python-can's complaints (``can.io.*`` log records at WARNING and above, and a TRC record
    type it does not know), kept with the line being read when each was made instead of
    printed: its TRC reader drops a line it cannot parse and goes on to the next within one
    step of the iteration."""

    def __init__(self, lines: _Lines):
        super().__init__(logging.INFO)
        self.lines = lines
        self.found: list[tuple[int, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        unknown_type = str(record.msg).startswith("TRCReader: Unsupported type") and not (
            record.args and str(record.args[0]) in _NOT_FRAMES
        )
        # python-can's TRC reader parses the last header line (or '' in an empty file) as a frame
        # when no frame follows: a log without frames, not a bad line
        if self.lines.in_header:
            return
        if record.levelno >= logging.WARNING or unknown_type:
            self.found.append((self.lines.number, record.getMessage()))


#: the payload lengths a CAN FD frame can have
FD_LENGTHS = frozenset((*range(9), 12, 16, 20, 24, 32, 48, 64))
#: formats whose records have no CAN FD flag (python-can's CSV and SQLite layouts): python-can
#: writes an FD frame there as its bytes alone and reads it back with ``is_fd`` false
_NO_FD_FLAG = {".csv", ".db"}


def _bad_payload(message, fd_unflagged: bool = False) -> str | None:
    """Why a python-can message cannot be a CAN frame, or ``None``. ``fd_unflagged``: the format
    cannot say a frame is CAN FD, so a payload of a CAN FD length is one."""
    size = len(message.data) if message.data is not None else 0
    limit = FD_BYTES if message.is_fd else CLASSIC_BYTES
    if size > limit and not (fd_unflagged and size in FD_LENGTHS):
        kind = "CAN FD" if message.is_fd else "classic CAN"
        return f"{size} data bytes; a {kind} frame holds at most {limit}"
    ident = message.arbitration_id
    if isinstance(ident, int) and not isinstance(ident, bool):
        top = 0x1FFFFFFF if message.is_extended_id else 0x7FF
        if not 0 <= ident <= top:
            return f"id 0x{ident:X} does not fit a {'29' if message.is_extended_id else '11'}-bit id"
    return None


def _chunk(path: Path, batch: list, where: list[int], bad: list[InputError], kind: str) -> FrameChunk:
    """A chunk of python-can messages at ``where`` (lines or records), with the bad ones beside;
    a field python-can passed through unconverted (a text timestamp in a SQLite log, say) is an
    InputError naming the frame."""
    try:
        chunk = from_messages(batch, 0)
    except (TypeError, ValueError, OverflowError) as exc:
        for number, message in zip(where, batch, strict=True):
            for name in ("timestamp", "arbitration_id"):
                value = getattr(message, name, None)
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise InputError(path, f"{name} {str(value)[:40]!r} is not a number", **_at(kind, number)) from None
        raise InputError(
            path, f"cannot read frames {where[0]}-{where[-1]}: {type(exc).__name__}: {exc}"[:300]
        ) from None
    chunk.where = np.array(where, np.int64)
    chunk.where_kind = kind
    chunk.bad = bad
    return chunk


def _at(kind: str, number: int) -> dict:
    return {"line": number} if kind == "line" else {"field": f"frame {number}"}


def _format(path: Path) -> str:
    """The suffix that names the format (``.trc`` for ``x.trc.gz``)."""
    suffixes = [s.lower() for s in path.suffixes] or [""]
    return suffixes[-2] if suffixes[-1] == ".gz" and len(suffixes) > 1 else suffixes[-1]


def _text_reader(can, path: Path, lines: _Lines):
    return can.TRCReader(lines) if _format(path) == ".trc" else can.CSVReader(lines)


def _messages(can, path: Path, limits: Limits):
    """``(message or None, where, problem or None)`` for every frame or bad line of the log,
    ``where`` its line (text logs) or record number (SQLite). A text reader that fails on a
    line is restarted after it (on the header again), so one bad line costs only itself."""
    fmt = _format(path)
    if fmt not in _HEADERS:
        yield from _records(can, path)
        return
    lines = _Lines(path, limits, _HEADERS[fmt])
    captured = _Captured(lines)
    logger = logging.getLogger("can.io")
    logger.addHandler(captured)
    propagate, logger.propagate = logger.propagate, False
    level = logger.level
    logger.setLevel(logging.INFO)
    try:
        iterator = iter(_text_reader(can, path, lines))
        while True:
            failed = None
            try:
                message = next(iterator)
            except StopIteration:
                message = None
            except InputError:
                raise
            except Exception as exc:  # python-can raises whatever the line made it raise
                message, failed = None, exc
            for number, problem in captured.found:  # lines dropped with a warning before this one
                yield None, number, f"python-can: {problem}"[:200]
            captured.found.clear()
            if failed is not None:
                # a header field python-can cannot read, or a header without the fields its
                # version needs (python-can says "File has no ..." at the first data line)
                if lines.number <= len(lines.header) or str(failed).startswith("File has no"):
                    raise InputError(
                        path,
                        f"python-can cannot read this {fmt[1:]} header: {type(failed).__name__}: {failed}"[:300],
                        line=lines.number,
                    )
                yield None, lines.number, f"python-can cannot parse it ({type(failed).__name__}: {failed})"[:200]
                lines.restart()
                iterator = iter(_text_reader(can, path, lines))
            elif message is None:
                return
            else:
                yield message, lines.number, None
    finally:
        logger.removeHandler(captured)
        logger.propagate = propagate
        logger.setLevel(level)
        lines.close()


def _records(can, path: Path):
    """A SQLite log's messages with their record numbers (0-based)."""
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:
        raise InputError(path, f"python-can cannot open this log: {exc}"[:300]) from None
    count = 0
    try:
        iterator = iter(reader)
        while True:
            try:
                message = next(iterator)
            except StopIteration:
                return
            except Exception as exc:
                raise InputError(
                    path, f"cannot read past frame {count}: {type(exc).__name__}: {exc}"[:300], field=f"frame {count}"
                ) from None
            yield message, count, None
            count += 1
    finally:
        reader.stop()


def iter_chunks(path: Path, /, *, limits: Limits = DEFAULT_LIMITS, keep: Keep | None = None) -> Iterator[FrameChunk]:
    import can  # python-can: only the formats without a reader of their own need it

    kind = "line" if _format(path) in _HEADERS else "frame"
    fd_unflagged = _format(path) in _NO_FD_FLAG
    batch: list = []
    where: list[int] = []
    bad: list[InputError] = []
    for message, number, problem in _messages(can, path, limits):
        if message is not None and (message.is_error_frame or message.is_remote_frame):
            continue
        if message is not None:
            problem = _bad_payload(message, fd_unflagged)
        if problem:
            bad.append(InputError(path, f"bad frame: {problem}", **_at(kind, number)))
        else:
            batch.append(message)
            where.append(number)
        if len(batch) + len(bad) >= CHUNK_FRAMES:
            yield _chunk(path, batch, where, bad, kind)
            batch, where, bad = [], [], []
    if batch or bad:
        yield _chunk(path, batch, where, bad, kind)
