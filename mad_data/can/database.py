"""Signal databases through cantools, forgiving the harmless defects real DBC files have.

cantools refuses some real files outright for defects that do not touch any signal a study uses
— an unused ``VAL_`` entry (a value table for a signal the message does not have), overlapping
signals, a signal past its message's end. Those files (DBC, KCD, SYM, ARXML) are loaded anyway,
with a warning that names the line set aside or cantools' complaint; a mapped signal that does
not fit its message is refused when the channels are mapped. Any other problem is an
:class:`InputError`.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import re
from pathlib import Path

from mad_data.can import database_checks as checks
from mad_data.core.errors import InputError, input_file

#: databases loaded by this process, by (path, sha256 of the file): a build's stages (each
#: driver's ingest, in whichever worker process) load the study's database once per process
_CACHE: dict[tuple[str, str], tuple[object, list[str]]] = {}
_CACHE_SIZE = 4
#: most messages a DBC may define: real databases hold hundreds to a few thousand (a whole J1939
#: digital annex about 2,000 PGNs); cantools takes about 0.25 ms and 8 kB per message, so a small
#: file of 100,000 generated messages would cost half a minute and most of a gigabyte
MAX_DATABASE_MESSAGES = 20_000


def load_database(path: str | Path) -> tuple[object, list[str]]:
    """``(cantools database, warnings)`` for a DBC, KCD, SYM or ARXML file, loaded once per
    process for a given path and content (the database is shared: do not change it)."""
    path = Path(path)
    data = read_database(path)
    digest = hashlib.sha256(data).hexdigest()
    key = (str(path.resolve()), digest)
    if key not in _CACHE:
        loaded = _load(path, data)
        while len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = loaded
    database, warnings = _CACHE[key]
    return database, list(warnings)


def read_database(path: Path) -> bytes:
    """The bytes of a database file, after the checks that need no parse: it exists, is not too
    large, and a DBC defines at most :data:`MAX_DATABASE_MESSAGES` messages."""
    input_file(path, "signal database not found", "a signal database file")
    try:
        checks.check_size(path)
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read the signal database: {exc.strerror or exc}") from None
    if path.suffix.lower() == ".dbc":
        messages = len(_MESSAGE_LINE.findall(data))
        if messages > MAX_DATABASE_MESSAGES:
            raise InputError(
                path,
                f"defines {messages} messages (BO_ lines), more than the {MAX_DATABASE_MESSAGES} "
                "a signal database may hold here",
            )
    return data


def database_alone(path: str | Path) -> object:
    """The database of :func:`load_database` without its warnings, for a caller that reports
    only what keeps a database from loading (``mad-data validate``)."""
    return load_database(path)[0]


def _load(path: Path, data: bytes) -> tuple[object, list[str]]:
    """The database and its warnings: the text scanned for what would make cantools hang
    (:mod:`mad_data.can.database_checks`), parsed under a deadline, then every signal checked
    for a decoding plan."""
    from mad_data.can.decode import plan_problem

    tree = None
    if path.suffix.lower() in (".kcd", ".arxml", ".xml"):
        tree = _refuse_dangerous_xml(path)
    checks.scan(path, data, tree)
    with checks.deadline(path), _cantools_log() as said:
        database, warnings = _parse(path)
    # what cantools logs (two messages sharing an id: the later one wins) becomes a warning of the
    # database, not a stray stderr line; a mapped message that shares its id is an error later
    warnings = list(warnings) + [f"{path}: {text}" for text in said]
    return database, warnings + checks.signal_problems(path, database, plan_problem)


@contextlib.contextmanager
def _cantools_log():
    """The warnings cantools logs while a database loads, collected instead of printed."""
    said: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            said.append(record.getMessage())

    logger = logging.getLogger("cantools")
    handler, propagate = _Collect(logging.WARNING), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield said
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def _parse(path: Path) -> tuple[object, list[str]]:
    import cantools

    try:
        database = cantools.database.load_file(str(path))
    except Exception as first:
        message = str(first)
    else:
        return database, (_unused_value_tables(path, database) if path.suffix.lower() == ".dbc" else [])
    if path.suffix.lower() != ".dbc":  # KCD, SYM, ARXML: cantools' lenient load, or its error
        try:
            return cantools.database.load_file(str(path), strict=False), [_lenient(path, message)]
        except Exception as exc:
            raise InputError(path, f"cannot load signal database: {first_line(str(exc))}") from None
    text = path.read_text(encoding="utf-8", errors="replace")
    warnings: list[str] = []
    if "unused VAL_" in message:
        text, warnings = _drop_unused_value_tables(path, text, message)
    for strict in (True, False):
        try:
            database = cantools.database.load_string(text, database_format="dbc", strict=strict)
        except Exception as exc:
            message = str(exc)
            continue
        if not strict:
            warnings.append(_lenient(path, message))
        return database, warnings
    raise InputError(path, f"cannot load signal database: {first_line(message)}")


def _lenient(path: Path, message: str) -> str:
    """The warning of a database loaded without cantools' strict checks (overlapping signals,
    signals past their message's end): harmless unless a channel maps such a signal, which
    :func:`mad_data.can.ingest.map_channels` refuses."""
    return f"{path}: loaded without cantools' strict checks ({first_line(message)})"


_MESSAGE_LINE = re.compile(rb"(?m)^[ \t]*BO_ ")
_VAL = re.compile(r"^\s*VAL_\s+(\d+)\s+(\w+)\b")


def _drop_unused_value_tables(path: Path, text: str, message: str) -> tuple[str, list[str]]:
    """The DBC text without the ``VAL_`` lines cantools' error names (value tables for signals
    their message does not have), and a warning for each, in one pass over the lines."""
    lines = text.splitlines(keepends=True)
    named = set(re.findall(r"VAL_ (\d+) (\w+)", message))
    warnings = []
    for number, line in enumerate(lines, 1):
        found = _VAL.match(line)
        if found and (found.group(1), found.group(2)) in named:
            lines[number - 1] = "\n" if line.endswith("\n") else ""
            warnings.append(
                f"{path}:{number}: value table for {found.group(2)} in message {found.group(1)}, "
                "which has no such signal; ignored"
            )
    return "".join(lines), warnings


def _unused_value_tables(path: Path, database) -> list[str]:
    """The warnings of :func:`_drop_unused_value_tables` for a DBC that loaded as it is: cantools
    before 45.1 accepts value tables for signals a message does not have, without a word."""
    signals = {
        str(m.frame_id | (0x80000000 if m.is_extended_frame else 0)): {s.name for s in m.signals}
        for m in database.messages
    }
    warnings = []
    for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        found = _VAL.match(line)
        if found and found.group(2) not in signals.get(found.group(1), ()):
            warnings.append(
                f"{path}:{number}: value table for {found.group(2)} in message {found.group(1)}, "
                "which has no such signal; ignored"
            )
    return warnings


def _refuse_dangerous_xml(path: Path):
    """cantools parses KCD and ARXML with the standard library; parse them first with defusedxml,
    which refuses entity expansion and external references (billion laughs, XXE)."""
    from defusedxml import DefusedXmlException
    from defusedxml.ElementTree import ParseError, parse

    try:
        return parse(str(path))
    except DefusedXmlException as exc:
        raise InputError(
            path, f"refused: the XML uses {type(exc).__name__} (entities or external references)"
        ) from None
    except ParseError as exc:
        raise InputError(path, f"not well-formed XML: {exc}", line=getattr(exc, "position", (None,))[0]) from None


def first_line(text: str) -> str:
    return " ".join(text.split())[:200]


def j1939_pgn(frame_id: int) -> int:
    """The parameter group number of a 29-bit J1939 id: priority and source address dropped,
    and for PDU1 groups (PF < 240) the destination address too."""
    pgn = (frame_id >> 8) & 0x3FFFF
    if ((pgn >> 8) & 0xFF) < 240:
        pgn &= 0x3FF00
    return pgn
