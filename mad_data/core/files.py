"""Reading the project's plain-text inputs with the line numbers an error must name: CSV tables,
TOML files, JSONL records; and the sha256 of a file.

Every reader here raises :class:`~mad_data.core.errors.InputError` with the file, the line and,
where there is one, the field; nothing here imports a stage.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import re
import stat
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from mad_data.core.errors import ConfigError, InputError, read_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def sha256_file(path: str | Path) -> str:
    """The sha256 of a file's bytes, read in blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# -- CSV ------------------------------------------------------------------------------------------


class _Lines:
    """The lines of a handle as the csv module reads them, noting for each line read since the
    last record whether it was blank (a blank line is no record: ``csv.DictReader`` skips it)."""

    def __init__(self, handle) -> None:
        self._handle = iter(handle)
        self.blank: list[bool] = []

    def __iter__(self):
        return self

    def __next__(self) -> str:
        line = next(self._handle)
        self.blank.append(not line.strip("\r\n"))
        return line


class CheckedReader:
    """A ``csv.reader`` / ``csv.DictReader`` whose ``csv.Error`` (a field over the csv module's
    limit of 131,072 characters, a NUL byte) is an InputError naming the file and line, and which
    knows the first line of each record (``first_line``): a quoted cell may run over several
    lines, and an unclosed quote runs to the end of the file, where ``line_num`` stands."""

    def __init__(self, reader, path: str | Path, lines: _Lines) -> None:
        self._reader, self._path, self._lines = reader, path, lines
        self._first = 0

    def _refuse(self, exc: csv.Error, start: int) -> InputError:
        return InputError(self._path, f"not readable as CSV: {exc}", line=start)  # the record's first line

    def __iter__(self):
        return self

    def __next__(self):
        if isinstance(self._reader, csv.DictReader):
            _ = self.fieldnames  # the header first (DictReader reads it lazily), so it is not this record's
        before = self._reader.line_num
        self._lines.blank.clear()
        try:
            row = next(self._reader)
        except csv.Error as exc:
            raise self._refuse(exc, before + 1 + self._leading_blanks()) from None
        self._first = before + 1 + self._leading_blanks()
        return row

    def _leading_blanks(self) -> int:
        """Blank lines read before the record's first line (skipped by ``csv.DictReader``)."""
        blank = self._lines.blank
        return next((i for i, b in enumerate(blank) if not b), max(len(blank) - 1, 0))

    @property
    def line_num(self) -> int:
        """The last line of the record read last (the csv module's count)."""
        return self._reader.line_num

    @property
    def first_line(self) -> int:
        """The first line of the record read last."""
        return self._first or self._reader.line_num

    def span_note(self) -> str:
        """For a record over several lines, what that means (a quoted cell with line breaks, or a
        quote never closed: the rest of the file read as one cell); else ""."""
        first, last = self.first_line, self.line_num
        if last <= first:
            return ""
        return (
            f"; this record runs from line {first} to line {last}: a quoted cell holds line breaks, "
            "or a quote is never closed and takes in the rest of the file"
        )

    def records(self, width: int):
        """``(line, cells)`` of each remaining row that is not blank; a row of other than
        ``width`` cells is refused, naming its first line."""
        for cells in self:
            if not any(c.strip() for c in cells):
                continue
            if len(cells) != width:
                raise InputError(
                    self._path, f"{len(cells)} cells, expected {width}{self.span_note()}", line=self.first_line
                )
            yield self.first_line, cells

    @property
    def fieldnames(self):
        try:
            return self._reader.fieldnames
        except csv.Error as exc:
            raise self._refuse(exc, 1) from None

    @fieldnames.setter
    def fieldnames(self, value) -> None:
        self._reader.fieldnames = value


def csv_reader(handle, path: str | Path, *, dict_rows: bool = False) -> CheckedReader:
    """``csv.reader(handle)`` (or ``csv.DictReader``) with errors that name ``path`` and the line."""
    lines = _Lines(handle)
    return CheckedReader(csv.DictReader(lines) if dict_rows else csv.reader(lines), path, lines)


# -- TOML -----------------------------------------------------------------------------------------

_TABLE = re.compile(r"^\s*\[+\s*([^\]]+?)\s*\]+")
_KEY = re.compile(r"^\s*(\"[^\"]+\"|[A-Za-z0-9_.-]+)\s*=")


def toml_line_of(text: str, loc: tuple) -> int | None:
    """Line of a dotted key in the TOML text (tomllib keeps no positions): the ``key =`` line
    of the exact key if there is one, else the line of its nearest enclosing table or key."""
    wanted = [str(k) for k in loc if not isinstance(k, int)]
    best, best_depth = None, 0
    table: list[str] = []
    for number, line in enumerate(text.splitlines(), 1):
        header = _TABLE.match(line)
        if header:
            table = [part.strip().strip('"') for part in header.group(1).split(".")]
            path = table
        else:
            key = _KEY.match(line)
            if not key:
                continue
            path = table + [part.strip('"') for part in key.group(1).split(".")]
        depth = len(path)
        if path == wanted[:depth] and depth > best_depth:
            best, best_depth = number, depth
    return best


#: arrays and inline tables nested deeper than this are refused (tomllib recurses once per level
#: and runs out of stack near 500)
MAX_TOML_DEPTH = 100


#: dotted keys and table names of more parts than this are refused (tomllib's memory and time grow
#: with the square of the parts: 10,000 take 400 MB, 50,000 exhaust the machine)
MAX_TOML_KEY_PARTS = 100
#: TOML files larger than this are refused before they are read (a config or a runs list is kB)
MAX_TOML_BYTES = 16 * 2**20

_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*')"""
#: a dotted chain of key parts; linear: after a part only ``[ \t]*.`` can continue it, so a failed
#: continuation ends the match without backtracking into the part
_DOTTED = re.compile(rf"{_KEY_PART}(?:[ \t]*\.[ \t]*{_KEY_PART})*")
_QUOTED = re.compile(r""""[^"\n]*"|'[^'\n]*'""")


def _key_parts(text: str) -> tuple[int, int | None]:
    """The most parts of a dotted chain (``a.b.c`` or ``[a.b.c]``) in ``text`` and the line of the
    first chain over MAX_TOML_KEY_PARTS (a number like ``1.5`` is a chain of two: harmless)."""
    if text.count(".") < MAX_TOML_KEY_PARTS:
        return 0, None
    most, where = 0, None
    for match in _DOTTED.finditer(text):
        chain = match.group()
        if len(chain) < 2 * MAX_TOML_KEY_PARTS - 1:  # shorter cannot hold that many parts
            continue
        parts = _QUOTED.sub("q", chain).count(".") + 1  # dots inside quoted parts do not separate
        if parts > most:
            most = parts
            if parts > MAX_TOML_KEY_PARTS and where is None:
                where = text.count("\n", 0, match.start()) + 1
    return most, where


def parse_toml(text: str, path: str | Path, error: type[InputError] = ConfigError) -> dict:
    """The TOML document ``text`` of ``path``, or ``error`` (a ConfigError by default) naming the
    line at fault."""
    depth, line = _nesting(text)
    if depth > MAX_TOML_DEPTH:
        raise error(path, f"arrays or inline tables nested more than {MAX_TOML_DEPTH} deep", line=line)
    parts, line = _key_parts(text)
    if parts > MAX_TOML_KEY_PARTS:
        raise error(path, f"a dotted key or table name of {parts} parts; at most {MAX_TOML_KEY_PARTS}", line=line)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        raise error(path, f"not valid TOML: {exc}", line=int(match.group(1)) if match else None) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise error(path, f"arrays or inline tables nested too deep (more than {MAX_TOML_DEPTH})", line=line) from None


def _nesting(text: str) -> tuple[int, int | None]:
    """The deepest ``[``/``{`` nesting of values (outside strings and comments) and the first line
    that passes MAX_TOML_DEPTH; table headers (``[a]``, ``[[a]]`` at a line start) do not nest."""
    depth = deepest = 0
    where = None
    for number, raw in enumerate(text.splitlines(), 1):
        line = re.sub(r"'[^']*'|\"(?:[^\"\\]|\\.)*\"|#.*", "", raw)  # drop one-line strings and comments
        if depth == 0 and re.match(r"\s*\[", line) and "=" not in line:
            continue  # a table header
        for char in line:
            if char in "[{":
                depth += 1
                if depth > deepest:
                    deepest = depth
                    if depth > MAX_TOML_DEPTH and where is None:
                        where = number
            elif char in "]}":
                depth = max(depth - 1, 0)
    return deepest, where


def load_toml(path: str | Path, error: type[InputError] = ConfigError) -> tuple[dict, str]:
    """``(document, text)`` of a TOML file: undecodable bytes, bad TOML and too deep a nesting are
    ``error`` naming the file and line (the text is kept to find the line of a bad value later,
    :func:`toml_line_of`)."""
    text = read_text(path)
    return parse_toml(text, path, error), text


def load_toml_bounded(
    path: str | Path, error: type[InputError] = ConfigError, *, max_bytes: int = MAX_TOML_BYTES
) -> tuple[dict, str]:
    """:func:`load_toml` for a file a user or a tool may have made hostile: a regular file only (not
    a FIFO, a device like ``/dev/zero`` or a folder), at most ``max_bytes``, and dotted keys and
    nesting bounded before tomllib parses (both checks of :func:`parse_toml`)."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise error(path, f"cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise error(path, "not a regular file; a TOML file is expected")
    if info.st_size > max_bytes:
        raise error(path, f"{info.st_size} bytes, more than the {max_bytes} a TOML file may have")
    return load_toml(path, error)


_TYPE_ERRORS = {"float_type", "int_type", "bool_type", "string_type", "finite_number", "int_from_float"}


def _toml_kind(value) -> str:
    """A TOML value as its kind and a short spelling: ``the string '10'``, ``the boolean true``."""
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:40] + "..."
        return f"the string {shown!r}"
    if isinstance(value, (int, float)):
        return repr(value)
    return f"a {'table' if isinstance(value, dict) else 'array' if isinstance(value, list) else type(value).__name__}"


def toml_validation_error(path: str | Path, text: str, exc, prefix: tuple = ()) -> ConfigError:
    """The first error of a pydantic ``ValidationError`` raised by a model validated from the TOML
    ``text`` (the table at ``prefix``), as ``path:line: dotted.field: message``."""
    first = exc.errors()[0]
    loc = tuple(prefix) + tuple(first["loc"])
    message = first["msg"].removeprefix("Value error, ")
    if first["type"] in _TYPE_ERRORS:  # strict options: say what was written instead
        message += f", got {_toml_kind(first['input'])}"
    return ConfigError(
        path,
        message,
        line=toml_line_of(text, loc),
        field=".".join(str(part) for part in loc),
    )


def config_key_error(config_file: str | Path, field: str, message: str) -> ConfigError:
    """``config_file:LINE: field: message``: a problem with the value of the dotted key ``field`` of
    a TOML config (a file it names that is missing), at the key's line as :func:`toml_line_of`
    finds it (the line of its table when the key is not written, a default; no line when the file
    cannot be read again)."""
    line = None
    with contextlib.suppress(OSError, InputError):
        line = toml_line_of(read_text(config_file), tuple(field.split(".")))
    return ConfigError(config_file, message, line=line, field=field)


# -- JSON / JSONL ---------------------------------------------------------------------------------

#: JSON arrays and objects nested deeper than this are refused before parsing (json recurses once
#: per level: 1,000 levels are a RecursionError, and what reads the result recurses again)
MAX_JSON_DEPTH = 100
_JSON_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def json_depth(text: str) -> int:
    """The deepest nesting of arrays and objects in a JSON text (brackets in strings do not count);
    quick when the text has few brackets."""
    if text.count("[") + text.count("{") <= MAX_JSON_DEPTH:
        return 0  # cannot be deeper than the bound: not worth scanning
    depth = deepest = 0
    for token in _JSON_TOKEN.finditer(text):
        char = token.group()[0]
        if char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def parse_json(text: str, path: str | Path, line: int | None = None, error: type[InputError] = InputError):
    """The JSON value of ``text`` (the whole of ``path``, or its ``line``), or ``error`` naming the
    file and line: not JSON, or nested more than MAX_JSON_DEPTH deep."""
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise error(path, f"JSON nested {depth} deep; at most {MAX_JSON_DEPTH}", line=line)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        if line is None:  # a whole file: its line says where
            raise error(path, f"not valid JSON: {exc.msg}", line=exc.lineno) from None
        raise error(path, f"not valid JSON: {exc.msg} (column {exc.colno})", line=line) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise error(path, f"JSON nested too deep; at most {MAX_JSON_DEPTH}", line=line) from None


def jsonl_objects(path: str | Path, lines: Iterable[str], *, comments: bool = True) -> Iterator[tuple[int, dict]]:
    """``(line number, object)`` for each record of a JSONL text; blank lines (and, with
    ``comments``, lines starting with ``#``) are skipped; anything but a JSON object is an
    InputError naming the line."""
    for number, line in enumerate(lines, 1):
        stripped = line.strip()
        if not stripped or (comments and stripped.startswith("#")):
            continue
        record = parse_json(stripped, path, number)
        if not isinstance(record, dict):
            raise InputError(path, "expected a JSON object", line=number)
        yield number, record
