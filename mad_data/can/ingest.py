"""One CAN log → the driver's tidy telemetry and an ingest report.

Two paths give the same values:

- ``fast`` (default): the format's array reader (:mod:`mad_data.can.readers`) in chunks, only
  the ids the channel map uses kept, every mapped signal of a message decoded at once
  (:mod:`mad_data.can.decode`). Memory is bounded by the chunk plus the decoded samples.
- ``python-can``: python-can's ``LogReader`` and cantools ``decode`` frame by frame, the obvious
  way (:mod:`mad_data.can.reference`); kept as the reference the fast path is tested and
  benchmarked against.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mad_data.can.database import j1939_pgn
from mad_data.can.decode import decode, plan_signal, undecodable
from mad_data.can.frames import FrameChunk, payload_rows
from mad_data.can.locate import UnitSource, check_fits, check_plan, closest_signals, unknown_signal
from mad_data.can.readers import iter_chunks, log_format, reader_name
from mad_data.can.readers.base import Limits
from mad_data.can.resample import check_grid
from mad_data.can.span import _check_jumps, _Span
from mad_data.core.errors import ConfigError, InputError
from mad_data.core.units import converter

if TYPE_CHECKING:  # pydantic's models: imported where a log is ingested, not with the module
    from mad_data.can.plain import PlainIngestReport
    from mad_data.core.options.can import CanSection, ChannelMap, ResampleSection
    from mad_data.core.records import IngestReport

__all__ = [
    "MappedSignal",
    "closest_signals",
    "decode_log",
    "ingest_log",
    "map_channels",
    "map_driver_channels",
    "telemetry_columns",
]


def telemetry_columns() -> list[str]:
    """:func:`mad_data.can.telemetry.telemetry_columns`."""
    from mad_data.can.telemetry import telemetry_columns as columns

    return columns()


@dataclass(frozen=True)
class MappedSignal:
    channel: str
    frame_id: int
    message: str
    signal: str
    convert: object
    minimum: float | None = None  # the range the database states for the signal (none: unstated)
    maximum: float | None = None
    unit: str | None = None  # the database's unit of the signal


def _one_message_per_id(database, message, database_path: Path) -> None:
    """A mapped message whose id another message of the database shares is refused: a frame of
    that id would decode as either, and the channel would be empty or wrong for every driver."""
    others = sorted(
        m.name
        for m in database.messages
        if m is not message
        and m.frame_id == message.frame_id
        and bool(m.is_extended_frame) == bool(message.is_extended_frame)
    )
    if others:
        raise InputError(
            database_path,
            f"messages {message.name} and {', '.join(others)} share the id 0x{message.frame_id:03X}; "
            "expected one message per id",
            field=message.name,
        )


def map_channels(
    database,
    can: CanSection | dict[str, ChannelMap],
    database_path: Path,
    *,
    config_file: Path | None = None,
    config_prefix: tuple[str, ...] = ("can", "channels"),
    flags: dict[str, str] | None = None,
) -> list[MappedSignal]:
    """Resolve ``MESSAGE.SIGNAL`` names of a channel map against the database. A name the
    database lacks is an :class:`InputError` suggesting the closest names it has; it names the
    ``config_file`` line of the channel (the table at ``config_prefix``) when one is given, else
    the database. A unit that cannot be converted (or a ``full_scale`` where none applies) is an
    :class:`InputError` at the ``unit`` (``full_scale``) key's line listing the accepted units;
    ``flags`` (``{"unit": "--unit", ...}``) names command-line flags instead of config fields."""
    from mad_data.core.channels import CHANNELS

    channels = can if isinstance(can, dict) else can.channels
    mapped = []
    for channel in CHANNELS:
        spec = channels.get(channel)
        if spec is None:
            continue
        loc = (*config_prefix, channel, "signal")
        try:
            message = database.get_message_by_name(spec.message)
            signal = message.get_signal_by_name(spec.signal_name)
        except KeyError:
            raise unknown_signal(database, spec, database_path, config_file, loc) from None
        check_fits(database_path, message, signal)
        check_plan(database_path, message, signal)
        _one_message_per_id(database, message, database_path)
        unit = spec.unit if spec.unit is not None else signal.unit
        try:
            convert = converter(channel, unit, spec.full_scale, f"{'.'.join(config_prefix)}.{channel}.unit")
        except ConfigError as exc:
            where = UnitSource(database_path, message, signal, config_file, config_prefix, flags)
            raise where.error(exc, channel, spec) from None
        mapped.append(
            MappedSignal(
                channel,
                message.frame_id,
                message.name,
                signal.name,
                convert,
                signal.minimum,
                signal.maximum,
                signal.unit,
            )
        )
    return mapped


def map_driver_channels(
    database,
    can: CanSection,
    driver_id: str | None,
    database_path: Path,
    *,
    config_file: Path | None = None,
    problems: list[InputError] | None = None,
) -> list[MappedSignal]:
    """:func:`map_channels` of one driver's channel map (``can.channels_for(driver_id)``), each
    channel's error naming the table it comes from: the driver's ``[can.drivers.<id>.channels]``
    override or the study's ``[can.channels]``. With ``problems`` every channel's error is
    appended there instead of raised (``mad-data validate`` lists them all); the build and
    validate both map through here, so they refuse the same channels at the same line."""
    from mad_data.core.channels import CHANNELS

    override = can.drivers.get(driver_id) if driver_id is not None else None  # None: the study's own map
    own = override.channels if override else {}
    channels = {**can.channels, **own}  # can.channels_for(driver_id)
    mapped = []
    for channel in CHANNELS:
        if channel not in channels:
            continue
        prefix = ("can", "drivers", driver_id, "channels") if channel in own else ("can", "channels")
        try:
            mapped += map_channels(
                database, {channel: channels[channel]}, database_path, config_file=config_file, config_prefix=prefix
            )
        except InputError as exc:
            if problems is None:
                raise
            problems.append(exc)
    return mapped


@dataclass
class _Samples:
    """Decoded samples of one mapped signal, gathered chunk by chunk."""

    times: list
    values: list

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        times = np.concatenate(self.times) if self.times else np.zeros(0)
        values = np.concatenate(self.values) if self.values else np.zeros(0)
        order = np.argsort(times, kind="stable")
        return times[order], values[order]


def _matcher(database, mapped: list[MappedSignal], id_match: str):
    """A function from a chunk to the index (into ``messages``) of each frame's mapped message,
    -1 for frames the map does not use."""
    messages = []
    for signal in mapped:
        message = database.get_message_by_frame_id(signal.frame_id)
        if message not in messages:
            messages.append(message)
    exact_keys, exact_index, pgn_keys, pgn_index = [], [], [], []
    for index, message in enumerate(messages):
        j1939 = id_match == "j1939" or (id_match == "auto" and getattr(message, "protocol", None) == "j1939")
        if j1939 and message.is_extended_frame:
            pgn_keys.append(j1939_pgn(message.frame_id))
            pgn_index.append(index)
        else:
            exact_keys.append(message.frame_id | (int(message.is_extended_frame) << 31))
            exact_index.append(index)

    def table_of(keys: list[int], index: list[int]):
        order = np.argsort(keys)
        return np.asarray(keys, np.int64)[order], np.asarray(index, np.int64)[order]

    exact_table, pgn_table = table_of(exact_keys, exact_index), table_of(pgn_keys, pgn_index)
    # standard ids straight from a table of all 2048 (the common case), the rest by search
    standard = np.full(2048, -1, np.int64)
    for key, at in zip(exact_keys, exact_index, strict=True):
        if key < 2048:
            standard[key] = at

    def lookup(keys: np.ndarray, table) -> np.ndarray:
        sorted_keys, sorted_index = table
        out = np.full(keys.size, -1, np.int64)
        if not sorted_keys.size:
            return out
        position = np.clip(np.searchsorted(sorted_keys, keys), 0, sorted_keys.size - 1)
        hit = sorted_keys[position] == keys
        out[hit] = sorted_index[position[hit]]
        return out

    def match_ids(can_id: np.ndarray, extended: np.ndarray) -> np.ndarray:
        short = ~extended & (can_id < 2048)
        found = np.where(short, standard[np.where(short, can_id, 0)], -1)
        if not short.all():
            long = np.flatnonzero(~short)
            keys = can_id[long].astype(np.int64) | (extended[long].astype(np.int64) << 31)
            found[long] = lookup(keys, exact_table)
        if pgn_keys:
            ids = can_id.astype(np.int64)
            pgn = (ids >> 8) & 0x3FFFF
            pgn = np.where(((pgn >> 8) & 0xFF) < 240, pgn & 0x3FF00, pgn)
            by_pgn = lookup(np.where(extended, pgn, -1), pgn_table)
            found = np.where(found >= 0, found, by_pgn)
        return found

    def match(chunk) -> np.ndarray:
        return match_ids(chunk.can_id, chunk.extended)

    match.ids = match_ids
    return messages, match


def _bad_frame(log_path: Path, chunk, row: int, message, reason: str) -> InputError:
    where = int(chunk.where[row])
    frame = f"0x{int(chunk.can_id[row]):X} ({message.name})"
    if chunk.where_kind == "line":
        return InputError(log_path, f"frame {frame} does not decode: {reason}", line=where)
    return InputError(log_path, f"frame {where} of the log, id {frame}, does not decode: {reason}")


def ingest_log(
    driver_id: str,
    log_path: Path,
    log_name: str,
    database,
    mapped: list[MappedSignal],
    can: CanSection,
    resample: ResampleSection,
):
    """``(telemetry table, IngestReport)``: decode ``log_path`` and resample the mapped
    channels (``log_name``: the log's path relative to the raw folder, for provenance). Samples
    outside their database range or ``can.bounds`` are counted and warned about in the report.
    ``database``: a cantools database or a :class:`~mad_data.can.compiled.CompiledDatabase`."""
    from mad_data.can.telemetry import columns_frame

    if can.reader == "python-can":
        return _reference(driver_id, log_path, log_name, database, mapped, can, resample)
    columns, report = decode_log(driver_id, log_path, log_name, database, mapped, can, resample)
    return columns_frame(columns), report


def _reference(driver_id, log_path, log_name, database, mapped, can, resample):
    from mad_data.can.compiled import as_cantools
    from mad_data.can.reference import ingest_reference

    return ingest_reference(driver_id, log_path, log_name, as_cantools(database), mapped, can, resample)


def decode_log(
    driver_id: str,
    log_path: Path,
    log_name: str,
    database,
    mapped: list[MappedSignal],
    can: CanSection,
    resample: ResampleSection,
    *,
    plain: bool = False,
) -> tuple[dict[str, np.ndarray], IngestReport | PlainIngestReport]:
    """:func:`ingest_log` with the telemetry as ``{column: array}`` (no pandas). ``plain``: the
    report as :mod:`mad_data.can.plain` records, the same values without importing pydantic."""
    from mad_data.can.ranges import Tallies
    from mad_data.can.telemetry import telemetry_arrays

    report_type: type
    range_type: type
    if plain:
        from mad_data.can.plain import PlainIngestReport, PlainValueRange

        report_type, range_type = PlainIngestReport, PlainValueRange
    else:
        from mad_data.core.records import IngestReport, ValueRange

        report_type, range_type = IngestReport, ValueRange

    if can.reader == "python-can":
        table, report = _reference(driver_id, log_path, log_name, database, mapped, can, resample)
        return {name: table[name].to_numpy() for name in table.columns}, report
    bus = can.bus_for(driver_id)
    messages, match = _matcher(database, mapped, can.id_match)
    decoder = _Decoder(
        log_path, database, messages, mapped, can.on_bad_frame, Tallies(mapped, can.bounds, can.database)
    )
    span = _Span()
    previous = None  # (time, kind, where) of the last frame of the chunk before
    keep = lambda ids, extended: match.ids(ids, extended) >= 0  # noqa: E731
    for chunk in iter_chunks(log_path, keep=keep, limits=Limits.of(can)):
        decoder.count_bad(chunk)
        if len(chunk):
            previous = _check_jumps(log_path, chunk, previous, resample.max_jump_s)
        if bus is not None:
            chunk = chunk.take(chunk.channel == bus)
        if len(chunk) == 0:
            continue
        span.add(log_path, chunk, resample.max_duration_s)
        decoder.add(chunk, match(chunk))
    if span.first is None:
        raise InputError(log_path, "no CAN frames in this log" + (f" on bus {bus}" if bus is not None else ""))
    first, duration = span.first, span.last - span.first
    check_grid(log_path, duration, resample)
    series = {}
    for channel, found in decoder.samples.items():
        times, values = found.arrays()
        series[channel] = (times - first, values)
    table, gaps, samples = telemetry_arrays(duration, series, resample, driver_id)
    report = report_type(
        driver_id=driver_id,
        log=log_name,
        log_format=log_format(log_path),
        reader=reader_name(log_path),
        start_unix_s=first,
        duration_s=duration,
        frames_read=decoder.frames_read,
        frames_decoded={m.name: decoder.decoded[m.name] for m in sorted(messages, key=lambda m: m.name)},
        frames_longer_than_database={k: v for k, v in sorted(decoder.longer.items()) if v},
        unknown_ids={f"0x{k:X}": v for k, v in sorted(decoder.unknown.items())},
        bad_frames=decoder.bad,
        gaps=dict(sorted(gaps.items())),
        samples=samples,
        rate_hz=resample.rate_hz,
        max_gap_s=resample.max_gap_s,
        bus=bus,
        id_match=can.id_match,
        **_with_absent(
            decoder.tallies.report_fields(log_name, range_type), log_name, messages, mapped, decoder.decoded
        ),
    )
    return table, report


def _with_absent(fields: dict, log_name: str, messages, mapped: list[MappedSignal], decoded: dict) -> dict:
    """The report fields with a warning first for each mapped message no frame of the log carries:
    its channels are all-NaN, which would otherwise pass as a drive without data (an id the
    database gives another car, a log of another bus)."""
    absent = []
    for message in sorted(messages, key=lambda m: m.name):
        if decoded.get(message.name, 0):
            continue
        channels = ", ".join(sorted({m.channel for m in mapped if m.message == message.name}))
        absent.append(
            f"no frame of {message.name} (0x{message.frame_id:03X}) in {log_name}: "
            f"{channels} {'is' if ',' not in channels else 'are'} empty"
        )
    return {**fields, "warnings": absent + list(fields.get("warnings", []))}


@dataclass
class _Decoder:
    """The mapped signals' samples decoded chunk by chunk, and the counts the report gives."""

    log_path: Path
    database: object
    messages: list
    mapped: list[MappedSignal]
    on_bad_frame: str
    tallies: object  # mad_data.can.ranges.Tallies
    frames_read: int = 0
    bad: int = 0
    decoded: Counter[str] = field(default_factory=Counter)
    longer: Counter[str] = field(default_factory=Counter)
    unknown: Counter[int] = field(default_factory=Counter)
    samples: dict[str, _Samples] = field(default_factory=dict)
    plans: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.plans = {
            (m.message, m.signal): plan_signal(self.database.get_message_by_name(m.message), m.signal)
            for m in self.mapped
        }
        self.samples = {m.channel: _Samples([], []) for m in self.mapped}

    def count_bad(self, chunk: FrameChunk) -> None:
        """Count the chunk's malformed lines or records (the first raised, under ``error``)."""
        if chunk.bad:
            if self.on_bad_frame == "error":
                raise chunk.bad[0]
            self.bad += len(chunk.bad)

    def add(self, chunk: FrameChunk, index: np.ndarray) -> None:
        """Decode a chunk whose frames are matched (``index`` into the messages, -1: unmapped)."""
        self.frames_read += len(chunk)
        other = index < 0
        if other.any():
            ids = chunk.can_id[other]
            short = ids < 2048
            counts = np.bincount(ids[short], minlength=2048)  # standard ids without a sort
            keys = np.flatnonzero(counts)
            self.unknown.update(dict(zip(keys.tolist(), counts[keys].tolist(), strict=True)))
            if not short.all():
                keys, counts = np.unique(ids[~short], return_counts=True)
                self.unknown.update(dict(zip(keys.tolist(), counts.tolist(), strict=True)))
        for number, message in enumerate(self.messages):
            rows = np.flatnonzero(index == number)
            if rows.size:
                self._decode(chunk, rows, message)

    def _decode(self, chunk: FrameChunk, rows: np.ndarray, message) -> None:
        data, length = payload_rows(chunk.data, rows), chunk.length[rows]
        refused = undecodable(data, length, message)
        if refused.any():
            if self.on_bad_frame == "error":
                row = int(rows[np.argmax(refused)])
                short = chunk.length[row] < message.length
                reason = (
                    f"{int(chunk.length[row])} data bytes, the database defines {message.length}"
                    if short
                    else "multiplexer value not defined in the database"
                )
                raise _bad_frame(self.log_path, chunk, row, message, reason)
            self.bad += int(refused.sum())
            rows, data, length = rows[~refused], data[~refused], length[~refused]
        self.decoded[message.name] += int(rows.size)
        self.longer[message.name] += int(np.count_nonzero(length > message.length))
        times = chunk.t[rows]
        for signal in self.mapped:
            if signal.message != message.name:
                continue
            values, carried = decode(data, self.plans[(signal.message, signal.signal)])
            raw = values[carried]
            converted = signal.convert(raw)
            self.tallies.add(signal, raw, converted)
            self.samples[signal.channel].times.append(times[carried])
            self.samples[signal.channel].values.append(converted)
