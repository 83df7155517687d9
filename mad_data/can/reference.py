"""The reference path: python-can's ``LogReader`` and cantools ``decode`` frame by frame, the
obvious way, exact ids, every bus. The fast path (:mod:`mad_data.can.ingest`) is tested and
benchmarked against it.

Text logs (ASC, candump) are checked line by line first: python-can's ASC reader skips a line it
cannot parse without a word, and its candump reader fails without saying where, so the check is
what lets an error name the line.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from mad_data.can.frames import FrameChunk, concat, from_messages
from mad_data.can.ranges import Tallies
from mad_data.can.readers import check_text_log, log_format
from mad_data.can.readers.asc import asc_start
from mad_data.can.readers.base import CHUNK_FRAMES
from mad_data.can.resample import check_grid
from mad_data.can.telemetry import telemetry_table
from mad_data.core.errors import InputError
from mad_data.core.records import IngestReport

#: the reader named in the ingest report
NAME = "python-can LogReader + cantools"


def read_frames(path: Path, on_bad_frame: str = "error") -> FrameChunk:
    """All frames of a log via python-can's ``LogReader``, error and remote frames dropped;
    ``bad`` holds the malformed lines of a text log (under ``on_bad_frame = "error"`` the first
    of them is raised instead)."""
    import can  # python-can: only this path and the formats without a reader of their own need it

    fmt = log_format(path)
    bad = check_text_log(path, fmt)
    if bad and on_bad_frame == "error":
        raise bad[0]
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # python-can raises many kinds on a bad header
        raise InputError(path, f"cannot open as a {fmt} log: {exc}") from None
    truncated = _blf_truncation(reader, path) if fmt == "blf" else None
    if truncated and on_bad_frame == "error":
        reader.stop()
        raise InputError(path, truncated)
    chunks: list[FrameChunk] = []
    batch: list = []
    try:
        for message in _guarded(reader, path, fmt, on_bad_frame == "skip"):
            batch.append(message)
            if len(batch) == CHUNK_FRAMES:  # python-can's Message objects are large: keep few at a time
                chunks.append(from_messages(batch, sum(map(len, chunks))))
                batch = []
        chunks.append(from_messages(batch, sum(map(len, chunks))))
    finally:
        reader.stop()
    frames = concat(chunks)
    frames.t = frames.t + (asc_start(path) if fmt == "asc" else 0.0)
    frames.bad = bad
    if len(frames) == 0:
        raise InputError(path, f"no CAN frames in this {fmt} log")
    return frames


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


def ingest_reference(driver_id, log_path, log_name, database, mapped, can, resample):
    """:func:`mad_data.can.ingest.ingest_log` the obvious way: every frame through cantools."""
    frames = read_frames(log_path, can.on_bad_frame)
    order = np.argsort(frames.t, kind="stable")
    start = float(frames.t[order[0]])
    duration = float(frames.t[order[-1]]) - start
    wanted = {m.frame_id for m in mapped}
    # exact: the id and its type (an extended frame 0xB4 is not the standard message 0xB4)
    kinds = {m.frame_id: database.get_message_by_frame_id(m.frame_id).is_extended_frame for m in mapped}
    by_message: dict[int, list[int]] = {}
    unknown: Counter[int] = Counter()
    for position in order:
        frame_id = int(frames.can_id[position])
        if frame_id in wanted and bool(frames.extended[position]) == kinds[frame_id]:
            by_message.setdefault(frame_id, []).append(int(position))
        else:
            unknown[frame_id] += 1
    check_grid(log_path, duration, resample)  # before decoding, so a corrupt timestamp is told first
    decoded, bad = _decode_all(log_path, frames, database, by_message, wanted, can.on_bad_frame)
    series = {}
    tallies = Tallies(mapped, can.bounds, can.database)
    for signal in mapped:
        times, rows = decoded[signal.frame_id]
        present = [i for i, row in enumerate(rows) if signal.signal in row]  # multiplexed signals
        raw = np.asarray([float(rows[i][signal.signal]) for i in present], dtype=np.float64)
        values = signal.convert(raw)
        tallies.add(signal, raw, values)
        series[signal.channel] = (times[present] - start, values)
    table, gaps, samples = telemetry_table(duration, series, resample, driver_id)
    report = IngestReport(
        driver_id=driver_id,
        log=log_name,
        log_format=log_format(log_path),
        reader=NAME,
        start_unix_s=start,
        duration_s=duration,
        frames_read=len(frames),
        frames_decoded=dict(sorted((database.get_message_by_frame_id(i).name, len(decoded[i][1])) for i in decoded)),
        frames_longer_than_database={},
        unknown_ids={f"0x{k:X}": v for k, v in sorted(unknown.items())},
        bad_frames=bad,
        gaps=dict(sorted(gaps.items())),
        samples=samples,
        rate_hz=resample.rate_hz,
        max_gap_s=resample.max_gap_s,
        bus=None,
        id_match="exact",
        **tallies.report_fields(log_name),
    )
    return table, report


def _decode_all(
    log_path: Path, frames: FrameChunk, database, by_message: dict[int, list[int]], wanted: set[int], on_bad_frame: str
) -> tuple[dict[int, tuple[np.ndarray, list[dict]]], int]:
    """``({frame id: (times, decoded rows)}, bad frames)``: each wanted message's frames through
    cantools; the bad count starts from the malformed lines of the log."""
    bad = len(frames.bad)
    decoded: dict[int, tuple[np.ndarray, list[dict]]] = {}
    for frame_id in sorted(wanted):
        message = database.get_message_by_frame_id(frame_id)
        times, rows = [], []
        for position in by_message.get(frame_id, []):
            payload = bytes(frames.data[position, : frames.length[position]])
            try:
                rows.append(message.decode(payload, decode_choices=False))
            except Exception as exc:
                if on_bad_frame == "error":
                    raise InputError(
                        log_path, f"frame {position} (id 0x{frame_id:X}, {message.name}) does not decode: {exc}"
                    ) from None
                bad += 1
                continue
            times.append(frames.t[position])
        decoded[frame_id] = (np.asarray(times, dtype=np.float64), rows)
    return decoded, bad
