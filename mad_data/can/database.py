"""Signal databases through cantools, forgiving the harmless defects real DBC files have.

cantools refuses some real files outright for defects that do not touch any signal a study uses
— an unused ``VAL_`` entry (a value table for a signal the message does not have), overlapping
signals. Those files are loaded anyway, with a warning that names the line that was set aside;
any other problem is an :class:`InputError`.
"""

from __future__ import annotations

import re
from pathlib import Path

from mad_data.errors import InputError


def load_database(path: str | Path) -> tuple[object, list[str]]:
    """``(cantools database, warnings)`` for a DBC, KCD, SYM or ARXML file."""
    import cantools

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "signal database not found")
    if path.suffix.lower() in (".kcd", ".arxml", ".xml"):
        _refuse_dangerous_xml(path)
    try:
        return cantools.database.load_file(str(path)), []
    except Exception as first:
        message = str(first)
    if path.suffix.lower() == ".dbc":
        text = path.read_text(encoding="utf-8", errors="replace")
        warnings: list[str] = []
        unused = re.findall(r"VAL_ (\d+) (\w+)", message) if "unused VAL_" in message else []
        if unused:
            lines = text.splitlines(keepends=True)
            for frame_id, signal in unused:
                pattern = re.compile(rf"^\s*VAL_\s+{frame_id}\s+{re.escape(signal)}\b")
                for number, line in enumerate(lines, 1):
                    if pattern.match(line):
                        lines[number - 1] = "\n" if line.endswith("\n") else ""
                        warnings.append(f"{path}:{number}: value table for {signal} in message {frame_id}, "
                                        "which has no such signal; ignored")
            text = "".join(lines)
        for strict in (True, False):
            try:
                database = cantools.database.load_string(text, database_format="dbc", strict=strict)
            except Exception as exc:
                message = str(exc)
                continue
            if not strict:
                warnings.append(f"{path}: loaded without cantools' strict checks ({first_line(message)})")
            return database, warnings
    raise InputError(path, f"cannot load signal database: {first_line(message)}")


def _refuse_dangerous_xml(path: Path) -> None:
    """cantools parses KCD and ARXML with the standard library; parse them first with defusedxml,
    which refuses entity expansion and external references (billion laughs, XXE)."""
    from defusedxml import DefusedXmlException
    from defusedxml.ElementTree import ParseError, parse

    try:
        parse(str(path))
    except DefusedXmlException as exc:
        raise InputError(path, f"refused: the XML uses {type(exc).__name__} (entities or external references)") from None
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
