"""One CAN log → the driver's tidy telemetry and an ingest report.

This is the reference path: python-can's ``LogReader`` and cantools ``decode_message`` frame by
frame, for the ids the channel map uses.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mad_data.can.logs import log_format, read_frames
from mad_data.can.resample import hold, make_grid
from mad_data.can.units import converter
from mad_data.config import CHANNELS, CanSection, ResampleSection
from mad_data.errors import InputError
from mad_data.models import IngestReport


def telemetry_columns() -> list[str]:
    return ["t_s", *CHANNELS]


def load_database(path: Path):
    """A cantools database from any format cantools knows."""
    import cantools

    try:
        return cantools.database.load_file(str(path))
    except FileNotFoundError:
        raise InputError(path, "signal database not found") from None
    except Exception as exc:
        raise InputError(path, f"cannot load signal database: {exc}") from None


@dataclass(frozen=True)
class MappedSignal:
    channel: str
    frame_id: int
    message: str
    signal: str
    convert: object


def map_channels(database, can: CanSection, database_path: Path) -> list[MappedSignal]:
    """Resolve the config's ``MESSAGE.SIGNAL`` names against the database."""
    mapped = []
    for channel in CHANNELS:
        spec = can.channels.get(channel)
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
        unit = spec.unit if spec.unit is not None else signal.unit
        convert = converter(channel, unit, spec.full_scale, f"can.channels.{channel}.unit")
        mapped.append(MappedSignal(channel, message.frame_id, message.name, signal.name, convert))
    return mapped


def ingest_log(
    driver_id: str,
    log_path: Path,
    log_name: str,
    database,
    mapped: list[MappedSignal],
    can: CanSection,
    resample: ResampleSection,
) -> tuple[pd.DataFrame, IngestReport]:
    """Decode ``log_path`` and resample the mapped channels.

    ``log_name`` is the log's path relative to the raw folder (for provenance)."""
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
    grid = make_grid(duration, resample.rate_hz)
    columns: dict[str, np.ndarray] = {"t_s": grid}
    decoded_counts: dict[str, int] = {}
    gaps: dict[str, int] = {}
    bad = frames.bad_frames
    decoded_cache: dict[int, tuple[np.ndarray, list[dict]]] = {}
    for frame_id in sorted(wanted):
        positions = by_message.get(frame_id, [])
        message = database.get_message_by_frame_id(frame_id)
        times, rows = [], []
        for position in positions:
            try:
                rows.append(message.decode(frames.data[position], decode_choices=False))
            except Exception as exc:
                if can.on_bad_frame == "error":
                    raise InputError(log_path, f"frame {position} (id 0x{frame_id:X}, {message.name}) does not decode: {exc}") from None
                bad += 1
                continue
            times.append(frames.timestamp[position] - start)
        decoded_cache[frame_id] = (np.asarray(times, dtype=np.float64), rows)
        decoded_counts[message.name] = len(rows)
    for channel in CHANNELS:
        columns[channel] = np.full(grid.shape, np.nan)
    for signal in mapped:
        times, rows = decoded_cache[signal.frame_id]
        present = [i for i, row in enumerate(rows) if signal.signal in row]  # multiplexed signals
        values = signal.convert(np.asarray([float(rows[i][signal.signal]) for i in present], dtype=np.float64))
        columns[signal.channel], gaps[signal.channel] = hold(times[present], values, grid, resample.max_gap_s)
    table = pd.DataFrame(columns, columns=telemetry_columns())
    report = IngestReport(
        driver_id=driver_id,
        log=log_name,
        log_format=log_format(log_path),
        reader="python-can LogReader + cantools",
        start_unix_s=start,
        duration_s=duration,
        frames_read=len(frames),
        frames_decoded=dict(sorted(decoded_counts.items())),
        unknown_ids={f"0x{k:X}": v for k, v in sorted(unknown.items())},
        bad_frames=bad,
        gaps=dict(sorted(gaps.items())),
        samples=int(grid.size),
        rate_hz=resample.rate_hz,
        max_gap_s=resample.max_gap_s,
    )
    return table, report
