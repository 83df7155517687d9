"""Reading CAN logs into frame arrays through python-can's ``LogReader``.

Text logs (ASC, candump) are also checked line by line first: python-can's ASC reader skips a
line it cannot parse without a word, and its candump reader fails without saying where, so the
check is what lets an error name the line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mad_data.core.errors import InputError

#: suffix (without .gz) → python-can reader format name
LOG_FORMATS = {".blf": "blf", ".asc": "asc", ".log": "log", ".csv": "csv", ".trc": "trc",
               ".mf4": "mf4", ".db": "db"}


def log_format(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes = suffixes[:-1]
    if not suffixes or suffixes[-1] not in LOG_FORMATS:
        raise InputError(path, f"unknown CAN log format {''.join(path.suffixes) or '(no suffix)'!r}; "
                         f"expected one of {', '.join(sorted(LOG_FORMATS))} (optionally .gz)")
    return LOG_FORMATS[suffixes[-1]]


@dataclass
class Frames:
    """Frames of one log as parallel arrays (data as a list of bytes)."""

    timestamp: np.ndarray  # float64, seconds since 1970 (as the log states them)
    arbitration_id: np.ndarray  # uint32
    is_extended: np.ndarray  # bool
    data: list[bytes]
    bad_frames: int = 0

    def __len__(self) -> int:
        return int(self.timestamp.size)


def _text_lines(path: Path, limits=None):
    """``(number, text)`` of every line of a text log (gzip or not), read in bounded blocks:
    a line longer than ``can.max_line_bytes`` or a gzip past its inflated cap is an InputError."""
    from mad_data.can.frames import read_blocks
    from mad_data.can.readers.base import DEFAULT_LIMITS, open_binary

    limits = limits or DEFAULT_LIMITS
    with open_binary(path, limits) as handle:
        for block, first in read_blocks(handle, 1 << 20, limits.max_line_bytes, path):
            lines = block.split(b"\n")
            if lines and not lines[-1]:
                lines.pop()
            for offset, raw in enumerate(lines):
                if len(raw) > limits.max_line_bytes:
                    raise InputError(path, f"line longer than can.max_line_bytes = {limits.max_line_bytes} bytes",
                                     line=first + offset)
                yield first + offset, raw.decode("utf-8", "replace")


_CANDUMP = re.compile(
    r"^\(\d+(?:\.\d+)?\)\s+\S+\s+(?:[0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#"
    r"(?:R\d?|[0-9A-Fa-f]{0,16}|#[0-9A-Fa-f][0-9A-Fa-f]{0,128})(?:\s+[RT])?$"
)
_ASC_HEADER = re.compile(
    r"^(date\s|base\s|internal events|no internal events|begin triggerblock|end triggerblock|//|"
    r"\s*\d+(?:\.\d+)?\s+(start of measurement|statistic|errorframe|j1939|can\s|chip\s|\d+\s+statistic))",
    re.IGNORECASE,
)
_ASC_FRAME = re.compile(
    r"^\s*\d+(?:\.\d+)?\s+\d+\s+[0-9A-Fa-f]{1,8}x?\s+(?:Rx|Tx)\s+(?:d\s+[0-9A-Fa-f]{1,2}(?:\s+[0-9A-Fa-f]{2})*|r(?:\s+[0-9A-Fa-f]+)?)(?:\s.*)?$",
    re.IGNORECASE,
)
_ASC_FD = re.compile(r"^\s*\d+(?:\.\d+)?\s+CANFD\s", re.IGNORECASE)


def check_text_log(path: Path, fmt: str, limits=None) -> list[InputError]:
    """Malformed lines of a candump or ASC log, each as an :class:`InputError` with its line."""
    return scan_text_log(path, fmt, limits)[0]


def scan_text_log(path: Path, fmt: str, limits=None, keep_first: int | None = None) -> tuple[list[InputError], int]:
    """``(problems, count)``: the malformed lines of a candump or ASC log (only the first
    ``keep_first`` of them kept, when given) and how many there are."""
    problems: list[InputError] = []
    count = 0
    if fmt not in ("log", "asc"):
        return problems, count
    for number, line in _text_lines(path, limits):
        text = line.rstrip("\r")
        if not text.strip():
            continue
        problem = None
        if fmt == "log":
            if not _CANDUMP.match(text.strip()):
                problem = f"not a candump frame `(time) iface id#data`: {text[:60]!r}"
        elif not (_ASC_HEADER.match(text) or _ASC_FRAME.match(text) or _ASC_FD.match(text)):
            problem = f"not an ASC header, event or CAN frame line: {text[:60]!r}"
        elif _ASC_FRAME.match(text):
            problem = _asc_dlc_problem(text)
        if problem:
            count += 1
            if keep_first is None or len(problems) < keep_first:
                problems.append(InputError(path, problem, line=number))
    return problems, count


def _asc_dlc_problem(text: str) -> str | None:
    parts = text.split()
    if len(parts) < 6 or parts[4].lower() != "d":
        return None
    try:
        dlc = int(parts[5], 16)
    except ValueError:
        return f"DLC {parts[5]!r} is not a number"
    payload = [p for p in parts[6:6 + dlc]]
    if len(payload) < min(dlc, 8) or not all(re.fullmatch(r"[0-9A-Fa-f]{2}", p) for p in payload):
        return f"DLC {dlc} but the data bytes do not follow"
    return None


def read_frames(path: Path, on_bad_frame: str = "error") -> Frames:
    """All frames of a log via python-can's ``LogReader``; error frames and remote frames dropped."""
    import can

    fmt = log_format(path)
    bad = check_text_log(path, fmt)
    if bad and on_bad_frame == "error":
        raise bad[0]
    timestamps: list[float] = []
    ids: list[int] = []
    extended: list[bool] = []
    data: list[bytes] = []
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # python-can raises many kinds on a bad header
        raise InputError(path, f"cannot open as a {fmt} log: {exc}") from None
    truncated = _blf_truncation(reader, path) if fmt == "blf" else None
    if truncated and on_bad_frame == "error":
        reader.stop()
        raise InputError(path, truncated)
    try:
        for message in _guarded(reader, path, fmt, on_bad_frame == "skip"):
            if message.is_error_frame or message.is_remote_frame:
                continue
            timestamps.append(message.timestamp)
            ids.append(message.arbitration_id)
            extended.append(message.is_extended_id)
            data.append(bytes(message.data))
    finally:
        reader.stop()
    offset = asc_start(path) if fmt == "asc" else 0.0
    frames = Frames(np.asarray(timestamps, dtype=np.float64) + offset, np.asarray(ids, dtype=np.uint32),
                    np.asarray(extended, dtype=bool), data, bad_frames=len(bad))
    if len(frames) == 0:
        raise InputError(path, f"no CAN frames in this {fmt} log")
    return frames


_ASC_MONTHS = {name: number for number, name in enumerate(
    ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"), 1)}
_ASC_DATE = re.compile(
    r"^(?:date|begin triggerblock)\s+\w{3}\s+(?P<month>\w{3})\s+(?P<day>\d{1,2})\s+(?P<h>\d{1,2}):(?P<m>\d{2}):(?P<s>\d{2})"
    r"(?:\.(?P<ms>\d{1,3}))?\s*(?P<ampm>am|pm)?\s+(?P<year>\d{4})", re.IGNORECASE)


def asc_start(path: Path, limits=None) -> float:
    """Start of an ASC log from its ``Begin Triggerblock`` (or ``date``) line, read as UTC.

    python-can reads ASC times relative to this start and converts the date in the local time
    zone; the toolkit takes it as UTC so that a build does not depend on the machine's zone.
    ASC writes milliseconds as three digits; python-can's writer has been seen to drop the
    zero padding, so a shorter field is read as written (``.5`` = 5 ms), not as a fraction."""
    from datetime import datetime, timezone

    from mad_data.can.readers.base import DEFAULT_LIMITS, open_binary

    found = 0.0
    with open_binary(path, limits or DEFAULT_LIMITS) as handle:
        head = handle.read(256 << 10)  # the header: a few short lines at the top
    for number, raw in enumerate(head.split(b"\n")[:51], 1):
        line = raw.decode("utf-8", "replace")
        match = _ASC_DATE.match(line.strip())
        if match:
            hour = int(match["h"]) % 12 + (12 if (match["ampm"] or "").lower() == "pm" else 0) if match["ampm"] else int(match["h"])
            month = _ASC_MONTHS.get(match["month"].title())
            if month is None:
                raise InputError(path, f"unknown month {match['month']!r} in the ASC date", line=number)
            try:
                stamp = datetime(int(match["year"]), month, int(match["day"]), hour, int(match["m"]),
                                 int(match["s"]), tzinfo=timezone.utc).timestamp()
            except ValueError as exc:
                raise InputError(path, f"not a valid ASC date: {exc}", line=number) from None
            found = stamp + int(match["ms"] or 0) / 1000.0
            if line.lower().startswith("begin"):
                return found
    return found


def _guarded(reader, path: Path, fmt: str, skip: bool):
    """The reader's messages; a reader that fails mid-file becomes an InputError that says
    after how many frames (under ``skip``: the frames read so far are kept)."""
    iterator = iter(reader)
    count = 0
    while True:
        try:
            message = next(iterator)
        except StopIteration:
            return
        except Exception as exc:  # a truncated or corrupt binary log
            if skip:
                return
            raise InputError(path, f"cannot read {fmt} log after frame {count}: {type(exc).__name__}: {exc}") from None
        count += 1
        yield message


def _blf_truncation(reader, path: Path) -> str | None:
    """python-can stops quietly at the end of a cut-off BLF; its header says how long it was."""
    expected = getattr(reader, "file_size", None)
    actual = path.stat().st_size
    if expected and actual < expected:
        return f"truncated BLF: the header says {expected} bytes, the file ends at byte {actual}"
    return None
