"""Single-log tools, in the spirit of ``cantools decode`` and python-can's ``can.logconvert``:
decode one log without writing a study (:func:`ingest_one`), look at what a log holds against a
database (:func:`inspect_log`), start a study folder (:func:`init_study`). Functions return
data; the CLI prints it.
"""

from __future__ import annotations

import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mad_data.can.single import (  # noqa: F401  (the single-log ingest, named here as before)
    INGEST_FLAGS,
    SINGLE_LOG_DRIVER,
    IngestOutcome,
    ingest_one,
    parse_full_scales,
    parse_pairs,
    report_lines,
    single_log_options,
)
from mad_data.core.errors import InputError, input_file

__all__ = [
    "IdCount",
    "LogInspection",
    "ingest_one",
    "init_study",
    "inspect_log",
    "parse_full_scales",
    "parse_pairs",
    "report_lines",
]


@dataclass(frozen=True)
class SignalSummary:
    """One signal of a message the log holds: what the database says of it (unit, range, scale,
    offset) and what its frames decode to (samples, finite extremes, how many outside the range)."""

    name: str
    unit: str | None
    minimum: float | None
    maximum: float | None
    scale: float
    offset: float
    samples: int
    outside: int
    observed_min: float | None
    observed_max: float | None

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def line(self) -> str:
        def number(value, digits: int = 6) -> str:
            return "" if value is None else f"{value:.{digits}g}"

        stated = f"[{number(self.minimum, 10)}, {number(self.maximum, 10)}]"
        text = f"{self.name}: {self.unit or 'no unit'}, range {stated}"
        text += f", scale {self.scale:.10g}, offset {self.offset:.10g}; {self.samples} sample(s)"
        if self.observed_min is not None:
            text += f", observed {number(self.observed_min)} to {number(self.observed_max)}"
        if self.outside:
            text += f", {self.outside} outside the range"
        return text


@dataclass(frozen=True)
class IdCount:
    """One CAN id of a log: frames, mean rate over the log, buses, and what the database calls it."""

    can_id: int
    extended: bool
    frames: int
    rate_hz: float
    buses: tuple[int, ...]
    message: str | None = None
    signals: tuple[str, ...] = ()
    details: tuple[SignalSummary, ...] = ()  # per signal, in the order of ``signals``

    @property
    def hex(self) -> str:
        return f"0x{self.can_id:X}"

    def as_dict(self) -> dict:
        return {
            "id": self.hex,
            "extended": self.extended,
            "frames": self.frames,
            "rate_hz": round(self.rate_hz, 6),
            "buses": list(self.buses),
            "message": self.message,
            "signals": list(self.signals),
            "signal_details": [d.as_dict() for d in self.details],
        }


@dataclass
class LogInspection:
    log: str
    log_format: str
    frames: int
    duration_s: float
    start_s: float | None
    buses: dict[int, int]
    ids: list[IdCount]
    bad_frames: int
    bad_examples: list[str] = field(default_factory=list)
    database: str | None = None

    @property
    def known(self) -> list[IdCount]:
        return [i for i in self.ids if i.message is not None]

    @property
    def unknown(self) -> list[IdCount]:
        return [i for i in self.ids if i.message is None]

    def as_dict(self) -> dict:
        return {
            "log": self.log,
            "log_format": self.log_format,
            "frames": self.frames,
            "duration_s": round(self.duration_s, 6),
            "start_s": self.start_s,
            "buses": {str(k): v for k, v in sorted(self.buses.items())},
            "bad_frames": self.bad_frames,
            "bad_examples": self.bad_examples,
            "database": self.database,
            "ids": [i.as_dict() for i in self.ids],
            "unknown_ids": [i.hex for i in self.unknown] if self.database else None,
        }


def _names(database, keys: list[tuple[int, bool]]) -> dict[tuple[int, bool], object]:
    """The database message of each ``(id, extended)``, matched as the build does (``auto``)."""
    import numpy as np

    from mad_data.can.ingest import MappedSignal, _matcher

    every = [MappedSignal("", m.frame_id, m.name, "", None) for m in database.messages]
    if not every or not keys:
        return {}
    messages, match = _matcher(database, every, "auto")
    ids = np.asarray([k[0] for k in keys], np.uint32)
    extended = np.asarray([k[1] for k in keys], bool)
    found = match.ids(ids, extended)
    return {key: messages[int(index)] for key, index in zip(keys, found, strict=True) if index >= 0}


class _SignalValues:
    """Every signal of every database message in the log, decoded chunk by chunk and tallied
    against the range the database states (frames shorter than their message are left out)."""

    def __init__(self, database) -> None:
        self.database = database
        self.names: dict[tuple[int, bool], object] = {}
        self.seen: set[tuple[int, bool]] = set()
        self.plans: dict[tuple[str, str], object] = {}
        self.tallies: dict[tuple[str, str], object] = {}

    def add(self, chunk) -> None:
        if self.database is None:
            return
        import numpy as np

        from mad_data.can.decode import decode, plan_problem, plan_signal
        from mad_data.can.ranges import RangeTally

        pairs = zip(chunk.can_id.tolist(), chunk.extended.tolist(), strict=True)
        keys = sorted({(int(i), bool(e)) for i, e in set(pairs)})
        fresh = [k for k in keys if k not in self.seen]
        self.names.update(_names(self.database, fresh))
        self.seen.update(fresh)
        for key in keys:
            message = self.names.get(key)
            if message is None:
                continue
            rows = (chunk.can_id == key[0]) & (chunk.extended == key[1]) & (chunk.length >= message.length)
            data = chunk.data[np.flatnonzero(rows)]
            for signal in message.signals:
                ident = (message.name, signal.name)
                if plan_problem(signal):  # warned about when the database loaded; never decoded
                    continue
                if ident not in self.plans:
                    self.plans[ident] = plan_signal(message, signal.name)
                    self.tallies[ident] = RangeTally(signal.minimum, signal.maximum, signal.unit, "")
                found, carried = decode(data, self.plans[ident])
                self.tallies[ident].add(found[carried])

    def summaries(self, message) -> tuple[SignalSummary, ...]:
        out = []
        for signal in message.signals:
            tally = self.tallies.get((message.name, signal.name))
            out.append(
                SignalSummary(
                    name=signal.name,
                    unit=signal.unit,
                    minimum=signal.minimum,
                    maximum=signal.maximum,
                    scale=float(signal.scale),
                    offset=float(signal.offset),
                    samples=tally.samples if tally else 0,
                    outside=tally.outside if tally else 0,
                    observed_min=tally.low if tally else None,
                    observed_max=tally.high if tally else None,
                )
            )
        return tuple(out)


def inspect_log(log: Path, database_path: Path | None = None) -> LogInspection:
    """Frames, duration, buses, ids with counts and mean rates, and, with a database, which ids it
    defines (message and signal names), each signal's unit, range, scale and offset and the least
    and greatest value its frames decode to, and which ids it does not. Malformed frames are counted."""
    import numpy as np

    from mad_data.can.readers import iter_chunks, log_format

    log = Path(log)
    input_file(log, "CAN log not found", "a CAN log file")
    database = None
    if database_path is not None:
        from mad_data.can.compiled import load_compiled  # no cantools import once compiled

        database, _ = load_compiled(database_path)
    values = _SignalValues(database)
    counts: Counter[tuple[int, bool]] = Counter()
    buses_of: dict[tuple[int, bool], set[int]] = {}
    buses: Counter[int] = Counter()
    frames = bad = 0
    examples: list[str] = []
    low = high = None
    for chunk in iter_chunks(log):
        bad += len(chunk.bad)
        examples.extend(str(e) for e in chunk.bad[: max(0, 3 - len(examples))])
        if not len(chunk):
            continue
        frames += len(chunk)
        low = float(chunk.t.min()) if low is None else min(low, float(chunk.t.min()))
        high = float(chunk.t.max()) if high is None else max(high, float(chunk.t.max()))
        keys = chunk.can_id.astype(np.int64) | (chunk.extended.astype(np.int64) << 32)
        pairs = np.unique(np.stack([keys, chunk.channel.astype(np.int64)]), axis=1, return_counts=True)
        for (key, bus), count in zip(pairs[0].T.tolist(), pairs[1].tolist(), strict=True):
            ident = (key & 0xFFFFFFFF, bool(key >> 32))
            counts[ident] += count
            buses_of.setdefault(ident, set()).add(bus)
            buses[bus] += count
        values.add(chunk)
    duration = (high - low) if low is not None else 0.0
    names = _names(database, sorted(counts)) if database is not None else {}
    ids = []
    for ident in sorted(counts):
        message = names.get(ident)
        ids.append(
            IdCount(
                can_id=ident[0],
                extended=ident[1],
                frames=counts[ident],
                rate_hz=counts[ident] / duration if duration > 0 else 0.0,
                buses=tuple(sorted(buses_of[ident])),
                message=message.name if message is not None else None,
                signals=tuple(s.name for s in message.signals) if message is not None else (),
                details=values.summaries(message) if message is not None else (),
            )
        )
    return LogInspection(
        log=str(log),
        log_format=log_format(log),
        frames=frames,
        duration_s=duration,
        start_s=low,
        buses=dict(sorted(buses.items())),
        ids=ids,
        bad_frames=bad,
        bad_examples=examples,
        database=str(database_path) if database_path is not None else None,
    )


def inspection_lines(found: LogInspection) -> list[str]:
    """The inspection as text: a summary, then one line per id."""
    buses = ", ".join(f"{bus if bus >= 0 else '?'}: {n}" for bus, n in found.buses.items()) or "none"
    lines = [
        f"{found.log}: {found.log_format} log, {found.frames} frame(s) over {found.duration_s:.3f} s, "
        f"{len(found.ids)} id(s); frames per bus: {buses}; {found.bad_frames} bad frame(s)"
    ]
    lines.extend(f"  bad: {e}" for e in found.bad_examples)
    if found.database:
        lines.append(f"{found.database}: defines {len(found.known)} of these ids; {len(found.unknown)} unknown to it")
    for ident in found.ids:
        name = (
            f"  {ident.message}: {', '.join(ident.signals)}"
            if ident.message
            else ("  (unknown)" if found.database else "")
        )
        lines.append(
            f"{ident.hex:>10}{' x' if ident.extended else '  '} {ident.frames:>8} frame(s) {ident.rate_hz:9.2f} Hz "
            f"bus {','.join(str(b) for b in ident.buses)}{name}"
        )
        lines.extend(f"{'':>14}{detail.line()}" for detail in ident.details)
    return lines


INIT_TOML = """\
# mad-data.toml: the study's inputs and options (paths relative to this folder).
# `mad-data validate .` checks every input and says what is missing; docs/config.md lists every option.

[study]
name = "{name}"
# one row per driver: driver_id,group[,can_log][,label] (group: the study's own name of the
# driver's group, e.g. ordinary, professional, novice; label: risky, cautious or empty, a label
# given by hand, used as given)
drivers = "drivers.csv"

# The label rule needs the questionnaire (MDSI) and the driving to agree. A study without MDSI
# answers labels nobody by rule unless it says to use the driving alone:
# [style]
# require_questionnaire = false

# CAN logs: put the signal database and the logs in can/, then uncomment and map the channels.
# `mad-data inspect can/LOG --dbc can/vehicle.dbc` lists the ids and signal names the log holds.
# [can]
# database = "can/vehicle.dbc"
# [can.channels]
# speed_mps = {{ signal = "MESSAGE.SIGNAL" }}
# throttle_pct = {{ signal = "MESSAGE.SIGNAL", unit = "fraction" }}
# brake_pct = {{ signal = "MESSAGE.SIGNAL" }}
# steering_deg = {{ signal = "MESSAGE.SIGNAL" }}

# MDSI questionnaire answers and the scoring key (optional).
# [mdsi]
# answers = "mdsi/answers.csv"
# key = "mdsi/key.csv"

# Post-drive interviews: transcripts or the interview spreadsheet, in interviews/ (optional; while
# the folder is empty the build skips demonstrations and prompts and says so).
# [interviews]
# folder = "interviews"
"""

INIT_FOLDERS = ("can", "mdsi", "interviews")


def init_study(folder: Path) -> list[Path]:
    """A minimal study in ``folder`` (new or empty): a commented ``mad-data.toml``, a
    ``drivers.csv`` with only its header, and empty input folders. Returns what it wrote."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(folder, "exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        raise InputError(folder, "folder is not empty; mad-data init starts a study only in a new or empty folder")
    name = folder.resolve().name.replace('"', "")
    # the folder was new or empty: on any failure (a full disk, Ctrl-C) what was written goes
    # again, and the folder too when init made it, so no half-started study stays
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for sub in INIT_FOLDERS:
            (folder / sub).mkdir()
        (folder / "mad-data.toml").write_text(INIT_TOML.format(name=name), encoding="utf-8")
        (folder / "drivers.csv").write_text("driver_id,group,can_log,label\n", encoding="utf-8")
    except BaseException:
        if created:
            shutil.rmtree(folder, ignore_errors=True)
        else:
            for child in folder.iterdir():
                (shutil.rmtree if child.is_dir() and not child.is_symlink() else Path.unlink)(child)
        raise
    written = [folder / sub for sub in INIT_FOLDERS] + [folder / "mad-data.toml", folder / "drivers.csv"]
    return sorted(written)
