"""Bounds a signal database must keep before cantools sees it, and the guard its parse runs under.

cantools' cost grows with what a file claims, not with its size: a 103-byte SYM holding one
message of 99,999 bytes, or a DBC with one message of 400,000 signals, keeps it busy for minutes
and gigabytes before it says anything. So the text is scanned first — message lengths (a CAN FD
frame holds at most 64 bytes), signals per message and in all, the file's size — and the parse
itself runs under a deadline (SIGALRM, where the process's main thread loads the database).
"""

from __future__ import annotations

import re
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

from mad_data.core.errors import InputError

#: a CAN FD frame's longest payload
MAX_MESSAGE_BYTES = 64
#: signals one message may define: 64 bytes hold 512 one-bit signals; multiplexed pages more
MAX_MESSAGE_SIGNALS = 4096
#: signals a database may define: a whole J1939 digital annex has a few tens of thousands;
#: cantools takes about 0.1-0.2 ms and a few kB for each
MAX_DATABASE_SIGNALS = 100_000
#: the largest database file read (real DBC and KCD files are kilobytes to a few megabytes)
MAX_DATABASE_BYTES = 64 << 20
#: seconds cantools may take to parse a database that passed the scan
PARSE_SECONDS = 30.0

_DBC_LINE = re.compile(r"(?m)^[ \t]*(?:BO_[ \t]+(\d+)[ \t]+(\w+)[ \t]*:[ \t]*(\d+)|(SG_)\b)")
_SYM_LINE = re.compile(r"(?m)^[ \t]*(?:\[([^\]\r\n]*)\]|(\{[^}\r\n]*\})|Len[ \t]*=[ \t]*(\d+)|((?:Var|Sig)[ \t]*=))")


def check_size(path: Path) -> None:
    size = path.stat().st_size
    if size > MAX_DATABASE_BYTES:
        raise InputError(path, f"{size} bytes, more than the {MAX_DATABASE_BYTES} a signal database may have here")


def scan(path: Path, data: bytes, tree=None) -> None:
    """An :class:`InputError` for a message longer than a CAN frame, or more signals than the
    bounds, found in the text (``tree``: the KCD's XML, parsed already)."""
    suffix = path.suffix.lower()
    if suffix == ".dbc":
        _scan_lines(path, data.decode("utf-8", "replace"), _DBC_LINE, _dbc_match)
    elif suffix == ".sym":
        text = data.decode("cp1252", "replace")
        number, first = next(
            ((n, line.strip()) for n, line in enumerate(text.splitlines(), 1) if line.strip()), (1, "")
        )
        if not first.startswith("FormatVersion="):  # cantools' grammar would try the whole file
            raise InputError(
                path, f"not a SYM database: its first line is {first[:40]!r}, not `FormatVersion=6.0`", line=number
            )
        _scan_lines(path, text, _SYM_LINE, _sym_match)
    elif suffix == ".kcd" and tree is not None:
        _scan_kcd(path, tree)


def _dbc_match(match) -> tuple[str, object]:
    if match.group(4):
        return "signal", None
    return "message", (f"{match.group(2)} (BO_ {match.group(1)})", int(match.group(3)))


def _sym_match(match) -> tuple[str, object]:
    if match.group(1) is not None:
        return "message", (f"[{match.group(1)}]", None)
    if match.group(2) is not None:
        return "section", None
    if match.group(3) is not None:
        return "length", int(match.group(3))
    return "signal", None


def _scan_lines(path: Path, text: str, pattern: re.Pattern, kind_of) -> None:
    current, signals, total = None, 0, 0
    line, at = 1, 0
    for match in pattern.finditer(text):
        line += text.count("\n", at, match.start())
        at = match.start()
        kind, value = kind_of(match)
        if kind == "message":
            current, signals = value[0], 0
            if value[1] is not None:
                _check_length(path, current, value[1], line)
        elif kind == "section":
            current = None
        elif kind == "length" and current is not None:
            _check_length(path, current, value, line)
        elif kind == "signal":
            total += 1
            if current is not None:
                signals += 1
                if signals > MAX_MESSAGE_SIGNALS:
                    raise InputError(path, f"message {current} has more than {MAX_MESSAGE_SIGNALS} signals", line=line)
            if total > MAX_DATABASE_SIGNALS:
                raise InputError(path, f"defines more than {MAX_DATABASE_SIGNALS} signals", line=line)


def _check_length(path: Path, message: str, length: int, line: int | None) -> None:
    if length > MAX_MESSAGE_BYTES:
        raise InputError(
            path,
            f"message {message} is {length} bytes long; a CAN frame holds at most {MAX_MESSAGE_BYTES}",
            line=line,
        )


def _scan_kcd(path: Path, tree) -> None:
    total = 0
    for element in tree.iter():
        if not isinstance(element.tag, str) or element.tag.rsplit("}", 1)[-1] != "Message":
            continue
        name = f"{element.get('name')} (id {element.get('id')})"
        length = (element.get("length") or "").strip()
        if length.isdigit():
            _check_length(path, name, int(length), None)
        signals = sum(1 for child in element.iter() if str(child.tag).rsplit("}", 1)[-1] == "Signal")
        if signals > MAX_MESSAGE_SIGNALS:
            raise InputError(path, f"message {name} has more than {MAX_MESSAGE_SIGNALS} signals")
        total += signals
        if total > MAX_DATABASE_SIGNALS:
            raise InputError(path, f"defines more than {MAX_DATABASE_SIGNALS} signals")


class _Expired(BaseException):
    """Raised by the alarm inside cantools: a BaseException, so that its ``except Exception``
    clauses let it through."""


@contextmanager
def deadline(path: Path, seconds: float | None = None):
    """Stop a parse still running after ``seconds`` with an :class:`InputError`. Only where a
    signal can be delivered (the main thread, POSIX, no other timer running); elsewhere the
    scan's bounds are the guard."""
    seconds = PARSE_SECONDS if seconds is None else seconds
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if usable and signal.getitimer(signal.ITIMER_REAL)[0] > 0:
        usable = False
    if not usable:
        yield
        return

    def expire(signum, frame):
        raise _Expired

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _Expired:
        raise InputError(
            path, f"cantools did not finish parsing the signal database within {seconds:g} s; is it a database?"
        ) from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def signal_problems(path: Path, database, problem_of) -> list[str]:
    """One warning per signal whose decoding plan cannot be compiled (``problem_of(signal)`` says
    why), naming the message and signal (and its ``SG_`` line in a DBC). Such a signal is never
    decoded; only a channel that maps it is refused (:func:`mad_data.can.locate.check_plan`), so
    a database with a broken signal nobody uses still serves the ones that work."""
    found = []
    for message in database.messages:
        for sig in message.signals:
            problem = problem_of(sig)
            if problem:
                line = signal_line(path, message.name, sig.name)
                where = f"{path}:{line}" if line else str(path)
                found.append(f"{where}: message {message.name}, signal {sig.name}: {problem} (not decoded)")
    return found


def signal_line(path: Path, message: str, name: str) -> int | None:
    """The line of signal ``name`` of ``message`` in a DBC (``None`` for other formats)."""
    if path.suffix.lower() != ".dbc":
        return None
    pattern = re.compile(rf"^\s*SG_\s+{re.escape(name)}\b")
    current = None
    with open(path, encoding="utf-8", errors="replace") as handle:
        for number, text in enumerate(handle, 1):
            found = re.match(r"^\s*BO_\s+\d+\s+(\w+)", text)
            if found:
                current = found.group(1)
            elif current == message and pattern.match(text):
                return number
    return None
