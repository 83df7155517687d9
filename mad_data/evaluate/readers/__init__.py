"""Readers of agent telemetry, one module per format, all returning the same neutral records.

``framework``: the alignment framework's own logs (``canbus_log*.csv``, ``collision*.txt``,
``times*.txt``); ``generic``: the documented generic telemetry and events tables; ``gpt``: the
framework's ``gpt_log*.csv``. A reader converts units once (SI inside) and reports every line it
could not use to a :class:`Problems` collector, so a run is scored with its defects named rather
than dropped; with ``on_bad_input = "fail"`` the first defect raises :class:`RunFailure`.
"""

from __future__ import annotations

import contextvars
import csv
import gzip
import hashlib
import io
import os
import re
import stat
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.core import files
from mad_data.core.errors import InputError
from mad_data.core.files import sha256_file


class RunFailure(Exception):
    """A run that cannot be scored: which file, which line, why. Not an :class:`InputError`:
    the other runs are still scored, and this one is reported with status ``failed``."""

    def __init__(self, path: str | None, message: str, line: int | None = None):
        self.path, self.message, self.line = path, message, line
        super().__init__(self.text())

    def text(self) -> str:
        if self.path is None:
            return self.message
        where = self.path
        if self.line is not None:
            where += f":{self.line}"
        return f"{where}: {self.message}"


@dataclass
class _Problem:
    path: str
    line: int | None
    message: str
    lines: list[int] = field(default_factory=list)

    def text(self) -> str:
        where = self.path + (f":{self.line}" if self.line is not None else "")
        text = f"{where}: {self.message}"
        if len(self.lines) > 1:
            shown = ", ".join(str(n) for n in self.lines[:5]) + (", …" if len(self.lines) > 5 else "")
            text += f" ({len(self.lines)} such lines: {shown})"
        return text


class Problems:
    """Defects found while reading a run, grouped by file and kind: the first occurrence with its
    line and message, then how many more and where."""

    def __init__(self, fail: bool = False):
        self.fail = fail
        self._items: dict[tuple[str, str], _Problem] = {}

    def add(self, path: str, line: int | None, kind: str, message: str) -> None:
        if self.fail:
            raise RunFailure(path, message, line)
        key = (path, kind)
        if key not in self._items:
            self._items[key] = _Problem(path, line, message)
        if line is not None:
            self._items[key].lines.append(line)

    def extend_lines(self, path: str, kind: str, lines: list[int]) -> None:
        """More lines of a kind already added (a vectorised reader's remaining rejects)."""
        self._items[(path, kind)].lines.extend(lines)

    def texts(self) -> list[str]:
        return [p.text() for p in self._items.values()]

    def __bool__(self) -> bool:
        return bool(self._items)


#: the default bound of a gzipped file's inflated size (option ``max_inflated_bytes``)
DEFAULT_INFLATED_BYTES = 512 * 1024 * 1024


#: while a run is scored (:func:`hashing_reads`): the sha256 of each plain file read_bytes read
#: whole, by path, so that the run's input digests need not read the file a second time
_READ_DIGESTS: contextvars.ContextVar[dict[str, str] | None] = contextvars.ContextVar("read_digests", default=None)


@contextmanager
def hashing_reads() -> Iterator[dict[str, str]]:
    """Collect the sha256 (hex) of every file :func:`read_bytes` reads in this context (not a
    ``.gz``: its digest is of the compressed bytes, which are not kept), keyed by its path."""
    seen: dict[str, str] = {}
    token = _READ_DIGESTS.set(seen)
    try:
        yield seen
    finally:
        _READ_DIGESTS.reset(token)


def read_bytes(path: Path, rel: str, limit: int | None = None) -> bytes:
    """The file's bytes, gunzipped when it ends in ``.gz`` (at most ``limit`` bytes inflated:
    a larger one is refused, never inflated whole). Only a regular file is read: a link to
    ``/dev/zero``, a FIFO or a folder fails the run, as does a file that cannot be opened."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise RunFailure(rel, f"cannot be read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):
        raise RunFailure(rel, "not a regular file; a log must be a regular file")
    if path.name.lower().endswith(".gz"):
        limit = DEFAULT_INFLATED_BYTES if limit is None else limit
        try:
            with gzip.open(path, "rb") as handle:
                data = handle.read(limit + 1)
        except (OSError, EOFError, zlib.error) as exc:
            raise RunFailure(rel, f"not a readable gzip file ({exc})") from None
        if len(data) > limit:
            raise RunFailure(rel, f"inflates to more than {limit} bytes (max_inflated_bytes)")
        return data
    try:
        data = path.read_bytes()
    except OSError as exc:  # unreadable (permissions): this run fails, the others are scored
        raise RunFailure(rel, f"cannot be read ({exc.strerror or exc})") from None
    seen = _READ_DIGESTS.get()
    if seen is not None:
        seen[os.fspath(path)] = hashlib.sha256(data).hexdigest()
    return data


def read_text(path: Path, rel: str, limit: int | None = None) -> str:
    return decode_text(read_bytes(path, rel, limit), rel)


def decode_text(data: bytes, rel: str) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise RunFailure(rel, f"not UTF-8 text (byte {exc.start})", line) from None


_LINE = re.compile(r".*?(?:\r\n|\r|\n)|.+", re.S)


def iter_lines(text: str):
    """The lines of ``text`` with their endings, one at a time (as ``io.StringIO(text,
    newline="")`` gives them, without a copy of the whole text)."""
    return (match.group() for match in _LINE.finditer(text))


#: the evaluator's message for a TOML file nested too deeply (users and tests know it; the shared
#: loader's own message names the depth)
TOML_TOO_DEEP = "not valid TOML: nested too deeply (tables or arrays inside each other hundreds of levels deep)"
_SHARED_TOO_DEEP = "arrays or inline tables nested"


def load_toml(path: Path, error: type[InputError] = InputError) -> tuple[dict, str]:
    """``(document, text)`` of a TOML file of the runs folder or the evaluator's config, read by the
    one bounded TOML loader (:func:`mad_data.core.files.load_toml_bounded`), as ``error``."""
    try:
        return files.load_toml_bounded(path, error)
    except error as exc:
        if exc.message.startswith(_SHARED_TOO_DEEP):
            raise error(path, TOML_TOO_DEEP) from None
        raise


def csv_limit_message(exc: Exception) -> str:
    return f"not readable as CSV ({exc}); a field over {csv.field_size_limit()} characters is refused"


def csv_log(text: str, rel: str) -> tuple[list[str], Iterator[tuple[int, list[str]]]]:
    """The header (stripped, lower case) of a CSV log and its records after it, as ``(line,
    fields)`` with blank records left out. A record the csv module cannot read (a field over its
    limit) fails the run, naming the record's first line: the run is scored or not as a whole."""
    reader = csv.reader(iter_lines(text))
    try:
        header = [h.strip().lower() for h in next(reader)]
    except csv.Error as exc:
        raise RunFailure(rel, csv_limit_message(exc), 1) from None
    return header, _records(reader, rel)


def _records(reader, rel: str) -> Iterator[tuple[int, list[str]]]:
    previous = 1  # the header's line
    while True:
        try:
            fields = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise RunFailure(rel, csv_limit_message(exc), previous + 1) from None
        line, previous = previous + 1, reader.line_num
        if fields and any(f.strip() for f in fields):
            yield line, fields


def text_stream(text: str) -> io.StringIO:
    return io.StringIO(text, newline="")


sha256_of = sha256_file
