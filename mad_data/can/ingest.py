"""One CAN log → the driver's tidy telemetry and an ingest report.

Two paths give the same values:

- ``fast`` (default): the format's array reader (:mod:`mad_data.can.readers`) in chunks, only
  the ids the channel map uses kept, every mapped signal of a message decoded at once
  (:mod:`mad_data.can.decode`). Memory is bounded by the chunk plus the decoded samples.
- ``python-can``: python-can's ``LogReader`` and cantools ``decode`` frame by frame, the obvious
  way; kept as the reference the fast path is tested and benchmarked against.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.can.database import j1939_pgn, load_database as _load_database
from mad_data.can.decode import decode, plan_signal, undecodable
from mad_data.can.logs import log_format, read_frames
from mad_data.can.resample import check_grid, hold, make_grid
from mad_data.can.units import converter
from mad_data.core.config import CHANNELS, CanSection, ChannelMap, ResampleSection
from mad_data.core.errors import InputError
from mad_data.core.records import IngestReport


def telemetry_columns() -> list[str]:
    return ["t_s", *CHANNELS]


def load_database(path: Path):
    """A cantools database (the warnings of a forgiven defect are dropped; see
    :func:`mad_data.can.database.load_database` to keep them)."""
    return _load_database(path)[0]


@dataclass(frozen=True)
class MappedSignal:
    channel: str
    frame_id: int
    message: str
    signal: str
    convert: object


def map_channels(database, can: CanSection | dict[str, ChannelMap], database_path: Path) -> list[MappedSignal]:
    """Resolve ``MESSAGE.SIGNAL`` names of a channel map against the database."""
    channels = can.channels if isinstance(can, CanSection) else can
    mapped = []
    for channel in CHANNELS:
        spec = channels.get(channel)
        if spec is None:
            continue
        field = f"can.channels.{channel}.signal"
        try:
            message = database.get_message_by_name(spec.message)
        except KeyError:
            raise InputError(database_path, f"no message {spec.message!r} (from {field})") from None
        try:
            signal = message.get_signal_by_name(spec.signal_name)
        except KeyError:
            raise InputError(database_path, f"message {spec.message} has no signal {spec.signal_name!r} (from {field})") from None
        _check_fits(database_path, message, signal)
        unit = spec.unit if spec.unit is not None else signal.unit
        convert = converter(channel, unit, spec.full_scale, f"can.channels.{channel}.unit")
        mapped.append(MappedSignal(channel, message.frame_id, message.name, signal.name, convert))
    return mapped


def _check_fits(database_path: Path, message, signal) -> None:
    """An InputError (with the ``SG_`` line of a DBC) for a mapped signal that does not fit in
    its message: cantools' lenient load lets ``3|64@0+`` in an 8-byte message through."""
    bits = 8 * int(message.length)
    length, start = int(signal.length), int(signal.start)
    if signal.byte_order == "big_endian":
        last = (start // 8) * 8 + (7 - start % 8) + length - 1  # bits counted from the first byte's MSB
    else:
        last = start + length - 1
    if 1 <= length <= 64 and last < bits:
        return
    line = None
    if Path(database_path).suffix.lower() == ".dbc":
        import re

        pattern = re.compile(rf"^\s*SG_\s+{re.escape(signal.name)}\b")
        with open(database_path, encoding="utf-8", errors="replace") as handle:
            current = None
            for number, text in enumerate(handle, 1):
                found = re.match(r"^\s*BO_\s+\d+\s+(\w+)", text)
                if found:
                    current = found.group(1)
                elif current == message.name and pattern.match(text):
                    line = number
                    break
    order = "big-endian" if signal.byte_order == "big_endian" else "little-endian"
    raise InputError(database_path, f"signal {message.name}.{signal.name} ({order}, start bit {start}, {length} bits) "
                     f"does not fit in the message's {message.length} bytes", line=line, field=f"SG_ {signal.name}")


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

    def lookup(keys: np.ndarray, table: list[int], index: list[int]) -> np.ndarray:
        out = np.full(keys.size, -1, np.int64)
        if not table:
            return out
        order = np.argsort(table)
        sorted_table = np.asarray(table, np.int64)[order]
        position = np.clip(np.searchsorted(sorted_table, keys), 0, len(table) - 1)
        hit = sorted_table[position] == keys
        out[hit] = np.asarray(index, np.int64)[order][position[hit]]
        return out

    def match_ids(can_id: np.ndarray, extended: np.ndarray) -> np.ndarray:
        ids = can_id.astype(np.int64)
        found = lookup(ids | (extended.astype(np.int64) << 31), exact_keys, exact_index)
        if pgn_keys:
            pgn = (ids >> 8) & 0x3FFFF
            pgn = np.where(((pgn >> 8) & 0xFF) < 240, pgn & 0x3FF00, pgn)
            by_pgn = lookup(np.where(extended, pgn, -1), pgn_keys, pgn_index)
            found = np.where(found >= 0, found, by_pgn)
        return found

    def match(chunk) -> np.ndarray:
        return match_ids(chunk.can_id, chunk.extended)

    match.ids = match_ids
    return messages, match


def _where(chunk, where: int) -> dict:
    return {"line": where} if chunk.where_kind == "line" else {"field": f"frame {where}"}


def _describe(at: tuple[str, int]) -> str:
    kind, where = at
    return f"line {where}" if kind == "line" else f"frame {where}"


def _bad_frame(log_path: Path, chunk, row: int, message, reason: str) -> InputError:
    where = int(chunk.where[row])
    frame = f"0x{int(chunk.can_id[row]):X} ({message.name})"
    if chunk.where_kind == "line":
        return InputError(log_path, f"frame {frame} does not decode: {reason}", line=where)
    return InputError(log_path, f"frame {where} of the log, id {frame}, does not decode: {reason}")


def _check_jumps(log_path: Path, chunk, previous, max_jump_s: float):
    """An :class:`InputError` when two frames one after the other in the file are more than
    ``resample.max_jump_s`` apart in time (one corrupt timestamp stretches the grid by its
    whole jump); returns the chunk's last frame for the next call."""
    t = chunk.t
    steps = np.abs(np.diff(t))
    far = np.flatnonzero(steps > max_jump_s)
    before = after = None
    if previous is not None and abs(float(t[0]) - previous[0]) > max_jump_s:
        before, after = previous, (float(t[0]), chunk.where_kind, int(chunk.where[0]))
    elif far.size:
        row = int(far[0])
        before = (float(t[row]), chunk.where_kind, int(chunk.where[row]))
        after = (float(t[row + 1]), chunk.where_kind, int(chunk.where[row + 1]))
    if before is not None and np.isfinite(before[0]) and np.isfinite(after[0]):
        jump = after[0] - before[0]
        where = {"line": after[2]} if after[1] == "line" else {"field": f"frame {after[2]}"}
        raise InputError(log_path, f"timestamp jumps {jump:+.6g} s from the frame before ({_describe(before[1:])}), "
                         f"more than resample.max_jump_s = {max_jump_s:g}; a corrupt timestamp? (raise the limit "
                         "for a log that really pauses this long)", **where)
    return float(t[-1]), chunk.where_kind, int(chunk.where[-1])


def ingest_log(
    driver_id: str,
    log_path: Path,
    log_name: str,
    database,
    mapped: list[MappedSignal],
    can: CanSection,
    resample: ResampleSection,
) -> tuple[pd.DataFrame, IngestReport]:
    """Decode ``log_path`` and resample the mapped channels (``log_name``: the log's path
    relative to the raw folder, for provenance)."""
    if can.reader == "python-can":
        return _ingest_reference(driver_id, log_path, log_name, database, mapped, can, resample)
    from mad_data.can.readers import iter_chunks, reader_name
    from mad_data.can.readers.base import Limits

    bus = can.bus_for(driver_id)
    messages, match = _matcher(database, mapped, can.id_match)
    plans = {(m.message, m.signal): plan_signal(database.get_message_by_name(m.message), m.signal) for m in mapped}
    samples = {m.channel: _Samples([], []) for m in mapped}
    decoded: Counter[str] = Counter()
    longer: Counter[str] = Counter()
    unknown: Counter[int] = Counter()
    frames_read = bad = 0
    first = last = None
    previous = None  # (time, kind, where) of the last frame of the chunk before
    keep = lambda ids, extended: match.ids(ids, extended) >= 0  # noqa: E731
    for chunk in iter_chunks(log_path, keep=keep, limits=Limits.of(can)):
        if chunk.bad:
            if can.on_bad_frame == "error":
                raise chunk.bad[0]
            bad += len(chunk.bad)
        if len(chunk):
            previous = _check_jumps(log_path, chunk, previous, resample.max_jump_s)
        if bus is not None:
            chunk = chunk.take(chunk.channel == bus)
        if len(chunk) == 0:
            continue
        frames_read += len(chunk)
        finite = np.isfinite(chunk.t)
        if not finite.all():
            row = int(np.argmin(finite))
            where = int(chunk.where[row])
            raise InputError(log_path, "timestamp is not a number", **_where(chunk, where))
        low_row, high_row = int(np.argmin(chunk.t)), int(np.argmax(chunk.t))
        low, high = float(chunk.t[low_row]), float(chunk.t[high_row])
        if first is None or low < first:
            first, first_at = low, (chunk.where_kind, int(chunk.where[low_row]))
        if last is None or high > last:
            last, last_at = high, (chunk.where_kind, int(chunk.where[high_row]))
        if last - first > resample.max_duration_s:
            raise InputError(log_path, f"frames span {last - first:.0f} s (earliest at {_describe(first_at)}, latest at "
                             f"{_describe(last_at)}), more than resample.max_duration_s = {resample.max_duration_s:g}; "
                             "a corrupt timestamp?")
        index = match(chunk)
        other = index < 0
        if other.any():
            keys, counts = np.unique(chunk.can_id[other].astype(np.int64), return_counts=True)
            unknown.update(dict(zip(keys.tolist(), counts.tolist())))
        for number, message in enumerate(messages):
            rows = np.flatnonzero(index == number)
            if rows.size == 0:
                continue
            data, length = chunk.data[rows], chunk.length[rows]
            refused = undecodable(data, length, message)
            if refused.any():
                if can.on_bad_frame == "error":
                    row = int(rows[np.argmax(refused)])
                    short = chunk.length[row] < message.length
                    reason = (f"{int(chunk.length[row])} data bytes, the database defines {message.length}" if short
                              else "multiplexer value not defined in the database")
                    raise _bad_frame(log_path, chunk, row, message, reason)
                bad += int(refused.sum())
                rows, data, length = rows[~refused], data[~refused], length[~refused]
            decoded[message.name] += int(rows.size)
            longer[message.name] += int(np.count_nonzero(length > message.length))
            times = chunk.t[rows]
            for signal in mapped:
                if signal.message != message.name:
                    continue
                values, carried = decode(data, plans[(signal.message, signal.signal)])
                samples[signal.channel].times.append(times[carried])
                samples[signal.channel].values.append(signal.convert(values[carried]))
    if first is None:
        raise InputError(log_path, "no CAN frames in this log" + (f" on bus {bus}" if bus is not None else ""))
    check_grid(log_path, last - first, resample)
    grid = make_grid(last - first, resample.rate_hz)
    columns: dict[str, np.ndarray] = {"t_s": grid}
    gaps: dict[str, int] = {}
    for channel in CHANNELS:
        columns[channel] = np.full(grid.shape, np.nan)
    for channel, found in samples.items():
        times, values = found.arrays()
        columns[channel], gaps[channel] = hold(times - first, values, grid, resample.max_gap_s)
    report = IngestReport(
        driver_id=driver_id, log=log_name, log_format=log_format(log_path), reader=reader_name(log_path),
        start_unix_s=first, duration_s=last - first, frames_read=frames_read,
        frames_decoded={m.name: decoded[m.name] for m in sorted(messages, key=lambda m: m.name)},
        frames_longer_than_database={k: v for k, v in sorted(longer.items()) if v},
        unknown_ids={f"0x{k:X}": v for k, v in sorted(unknown.items())},
        bad_frames=bad, gaps=dict(sorted(gaps.items())), samples=int(grid.size),
        rate_hz=resample.rate_hz, max_gap_s=resample.max_gap_s, bus=bus, id_match=can.id_match,
    )
    return pd.DataFrame(columns, columns=telemetry_columns()), report


def _ingest_reference(driver_id, log_path, log_name, database, mapped, can, resample):
    """python-can ``LogReader`` and cantools ``decode`` frame by frame, exact ids, every bus."""
    frames = read_frames(log_path, can.on_bad_frame)
    order = np.argsort(frames.timestamp, kind="stable")
    start = float(frames.timestamp[order[0]])
    duration = float(frames.timestamp[order[-1]]) - start
    wanted = {m.frame_id for m in mapped}
    by_message: dict[int, list[int]] = {}
    unknown: Counter[int] = Counter()
    for position in order:
        frame_id = int(frames.arbitration_id[position])
        if frame_id in wanted:
            by_message.setdefault(frame_id, []).append(int(position))
        else:
            unknown[frame_id] += 1
    check_grid(log_path, duration, resample)
    grid = make_grid(duration, resample.rate_hz)
    columns: dict[str, np.ndarray] = {"t_s": grid}
    decoded_counts: dict[str, int] = {}
    gaps: dict[str, int] = {}
    bad = frames.bad_frames
    decoded: dict[int, tuple[np.ndarray, list[dict]]] = {}
    for frame_id in sorted(wanted):
        message = database.get_message_by_frame_id(frame_id)
        times, rows = [], []
        for position in by_message.get(frame_id, []):
            try:
                rows.append(message.decode(frames.data[position], decode_choices=False))
            except Exception as exc:
                if can.on_bad_frame == "error":
                    raise InputError(log_path, f"frame {position} (id 0x{frame_id:X}, {message.name}) does not decode: {exc}") from None
                bad += 1
                continue
            times.append(frames.timestamp[position] - start)
        decoded[frame_id] = (np.asarray(times, dtype=np.float64), rows)
        decoded_counts[message.name] = len(rows)
    for channel in CHANNELS:
        columns[channel] = np.full(grid.shape, np.nan)
    for signal in mapped:
        times, rows = decoded[signal.frame_id]
        present = [i for i, row in enumerate(rows) if signal.signal in row]  # multiplexed signals
        values = signal.convert(np.asarray([float(rows[i][signal.signal]) for i in present], dtype=np.float64))
        columns[signal.channel], gaps[signal.channel] = hold(times[present], values, grid, resample.max_gap_s)
    report = IngestReport(
        driver_id=driver_id, log=log_name, log_format=log_format(log_path), reader="python-can LogReader + cantools",
        start_unix_s=start, duration_s=duration, frames_read=len(frames),
        frames_decoded=dict(sorted(decoded_counts.items())), frames_longer_than_database={},
        unknown_ids={f"0x{k:X}": v for k, v in sorted(unknown.items())}, bad_frames=bad,
        gaps=dict(sorted(gaps.items())), samples=int(grid.size), rate_hz=resample.rate_hz,
        max_gap_s=resample.max_gap_s, bus=None, id_match="exact",
    )
    return pd.DataFrame(columns, columns=telemetry_columns()), report
