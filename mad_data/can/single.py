"""One CAN log decoded on its own (``mad-data ingest``), without writing a study: the channel
map from command-line pairs, the build's decoding path, the telemetry written to one file.

Kept apart from :mod:`mad_data.can.tools` so the command loads only what it runs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING

from mad_data.core.channels import CHANNELS, MessageSignal
from mad_data.core.errors import InputError, input_file

if TYPE_CHECKING:  # pydantic's models: a plain ingest (the command) imports none, see _plain_options
    from mad_data.core.options.can import CanSection, ResampleSection

#: the driver id of a log ingested on its own (the report and telemetry need one)
SINGLE_LOG_DRIVER = "LOG"


def parse_pairs(values: list[str], flag: str) -> dict[str, str]:
    """``["speed_mps=SPEED.SPEED", ...]`` as a dict; a value without ``=`` or a channel named
    twice is an :class:`InputError` naming the flag."""
    pairs: dict[str, str] = {}
    for value in values:
        key, sep, rest = value.partition("=")
        key, rest = key.strip(), rest.strip()
        if not sep or not key or not rest:
            raise InputError(None, f"expected CHANNEL=VALUE, got {value!r}", field=flag)
        if key not in CHANNELS:
            raise InputError(None, f"unknown channel {key!r}; expected one of {list(CHANNELS)}", field=flag)
        if key in pairs:
            raise InputError(None, f"channel {key} given twice", field=flag)
        pairs[key] = rest
    return pairs


def parse_full_scales(values: list[str]) -> dict[str, float]:
    """``["brake_pct=255", ...]`` as ``{"brake_pct": 255.0}``; a value that is not a number > 0
    is an :class:`InputError` naming ``--full-scale``."""
    scales = {}
    for channel, text in parse_pairs(values, "--full-scale").items():
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not value > 0 or value == float("inf"):
            raise InputError(None, f"{channel}: expected a number > 0, got {text!r}", field="--full-scale")
        scales[channel] = value
    return scales


#: the ``ingest`` flags that set what ``[can.channels.<channel>]`` keys set in a study
INGEST_FLAGS = {"unit": "--unit", "full_scale": "--full-scale", "signal": "--channel"}


def single_log_options(
    database: Path,
    channels: dict[str, str],
    units: dict[str, str],
    rate_hz: float,
    bus: int | None,
    full_scales: dict[str, float] | None = None,
) -> tuple[CanSection, ResampleSection]:
    """The ``[can]`` and ``[resample]`` sections the build would have for this channel map. Any
    subset of the channels may be mapped (the rest are NaN columns); at least one must be."""
    from pydantic import ValidationError

    from mad_data.core.options.can import CanSection, ChannelMap, ResampleSection

    full_scales = full_scales or {}
    if not channels:
        raise InputError(None, "map at least one channel, e.g. --channel speed_mps=MESSAGE.SIGNAL", field="--channel")
    for flag, given in (("--unit", units), ("--full-scale", full_scales)):
        stray = sorted(set(given) - set(channels))
        if stray:
            raise InputError(None, f"{flag[2:].replace('-', ' ')} for unmapped channel(s) {stray}", field=flag)
    maps = {}
    for channel, signal in channels.items():
        try:
            maps[channel] = ChannelMap(signal=signal, unit=units.get(channel), full_scale=full_scales.get(channel))
        except ValidationError as exc:
            message = exc.errors()[0]["msg"].removeprefix("Value error, ")
            raise InputError(None, f"{channel}: {message}", field="--channel") from None
    try:
        resample = ResampleSection(rate_hz=rate_hz)
    except ValidationError as exc:
        raise InputError(None, exc.errors()[0]["msg"], field="--rate") from None
    # model_construct: the study-wide rule that speed and throttle be mapped is not one log's
    can = CanSection.model_construct(database=str(database), channels=maps, bus=bus)
    return can, resample


#: what :class:`~mad_data.core.options.can.ChannelMap` and the options' string limit accept (a
#: test holds these to the models: tests/test_cli_single.py)
_SIGNAL = re.compile(r"[A-Za-z_]\w*\.[A-Za-z_]\w*")
_MAX_CHARS = 10_000
#: the defaults of the ``[can]`` and ``[resample]`` fields a single log's decoding reads
CAN_DEFAULTS = {
    "on_bad_frame": "error",
    "reader": "fast",
    "id_match": "auto",
    "max_line_bytes": 64 << 10,
    "max_inflate_ratio": 100.0,
    "max_inflated_bytes": 16 << 30,
}
BOUNDS_DEFAULTS = {
    "speed_mps": (0.0, 100.0),
    "throttle_pct": (0.0, 100.0),
    "brake_pct": (0.0, 100.0),
    "steering_deg": (-1000.0, 1000.0),
}
RESAMPLE_DEFAULTS = {"max_gap_s": 1.0, "max_duration_s": 86400.0, "max_samples": 10_000_000, "max_jump_s": 3600.0}


class _Plain:
    """Validated options as plain attributes (the fields the decoding path reads)."""

    def __init__(self, **values) -> None:
        self.__dict__.update(values)


class _PlainCan(_Plain):
    drivers: dict = {}
    bus: int | None
    channels: dict

    def bus_for(self, driver_id: str) -> int | None:
        return self.bus

    def channels_for(self, driver_id: str) -> dict:
        return dict(self.channels)


class _PlainChannel(_Plain, MessageSignal):
    pass


def _plain_options(database, channels, units, rate_hz, bus, full_scales):
    """:func:`single_log_options`' sections without pydantic (~0.1 s of a command's start) when
    every value is one the models certainly accept; None otherwise, for the models to validate
    (and word the error)."""
    full_scales = full_scales or {}
    if not channels or set(units) - set(channels) or set(full_scales) - set(channels):
        return None
    if not (type(rate_hz) in (int, float) and 0 < rate_hz <= 1000) or not (bus is None or type(bus) is int):
        return None
    texts = [str(database), *channels.values(), *units.values()]
    if any(not isinstance(t, str) or len(t) > _MAX_CHARS for t in texts):
        return None
    if any(not _SIGNAL.fullmatch(signal) for signal in channels.values()):
        return None
    if any(not (type(v) is float and math.isfinite(v) and v > 0) for v in full_scales.values()):
        return None
    maps = {
        channel: _PlainChannel(signal=signal, unit=units.get(channel), full_scale=full_scales.get(channel))
        for channel, signal in channels.items()
    }
    bounds = _Plain(**BOUNDS_DEFAULTS)
    can = _PlainCan(database=str(database), channels=maps, bus=bus, bounds=bounds, **CAN_DEFAULTS)
    return can, _Plain(rate_hz=float(rate_hz), **RESAMPLE_DEFAULTS)


class IngestOutcome:
    """What :func:`ingest_one` did: the telemetry's columns, the report, the file written."""

    def __init__(self, columns: dict, report, out: Path) -> None:
        self.columns = columns  # {column: numpy array}, telemetry_columns() order
        self.report = report  # IngestReport
        self.out = out

    @property
    def rows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def table(self):
        """The tidy telemetry as a pandas table (pandas imported only when asked for)."""
        from mad_data.can.telemetry import columns_frame

        return columns_frame(self.columns)


def ingest_one(
    log: Path,
    database_path: Path,
    channels: dict[str, str],
    out: Path,
    *,
    units: dict[str, str] | None = None,
    rate_hz: float = 10.0,
    bus: int | None = None,
    full_scales: dict[str, float] | None = None,
    force: bool = False,
    plain: bool = False,
) -> IngestOutcome:
    """Decode ``log`` through :func:`mad_data.can.ingest.ingest_log` (the build's path) and write
    its tidy telemetry to ``out`` (``.parquet`` or ``.csv``, written atomically). ``out`` is
    refused before any work when it is the log or the database, lies inside a command's output
    folder, has no folder, or exists (unless ``force``): see :func:`mad_data.engine.guard.check_out_file`.
    The database comes compiled from the cache when it holds the file (:mod:`mad_data.can.compiled`:
    no cantools import), and a Parquet output is written with pyarrow alone (no pandas). ``plain``
    (the command): the options and the report as plain attributes when the values allow
    (:func:`_plain_options`, :mod:`mad_data.can.plain`): the same values, no pydantic import."""
    from mad_data.can.compiled import load_compiled
    from mad_data.can.ingest import decode_log, map_channels
    from mad_data.engine.guard import check_out_file, write_file_atomic

    suffix = Path(out).suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise InputError(out, f"expected a .parquet or .csv output file, got {suffix or 'no suffix'!r}", field="--out")
    input_file(log, "CAN log not found", "a CAN log file")
    check_out_file(Path(out), {"CAN log": Path(log), "database": Path(database_path)}, force, "telemetry")
    options = (database_path, channels, units or {}, rate_hz, bus, full_scales)
    sections = _plain_options(*options) if plain else None
    can, resample = sections or single_log_options(*options)
    database, warnings = load_compiled(database_path)
    mapped = map_channels(database, can, database_path, flags=INGEST_FLAGS)
    log_name = Path(log).name
    columns, report = decode_log(SINGLE_LOG_DRIVER, Path(log), log_name, database, mapped, can, resample, plain=plain)
    report = report.model_copy(update={"warnings": warnings + report.warnings})
    out = Path(out)
    write_file_atomic(out, lambda tmp: write_telemetry(columns, tmp, parquet=suffix == ".parquet"))
    return IngestOutcome(columns, report, out)


def write_telemetry(columns: dict, path: Path, *, parquet: bool = True) -> None:
    """The telemetry's columns as :func:`mad_data.core.writers.write_parquet` writes its pandas
    table (the same bytes), from pyarrow alone; CSV (``parquet=False``) through pandas, as
    :func:`mad_data.core.writers.write_csv` writes it."""
    if not parquet or not all(len(v) for v in columns.values()):  # CSV, or no rows: pandas' own way
        from mad_data.can.telemetry import columns_frame
        from mad_data.core.writers import write_csv, write_parquet

        (write_parquet if parquet else write_csv)(columns_frame(columns), path)
        return
    import pyarrow as pa

    from mad_data.core.writers import write_table

    arrays = [_arrow_column(pa, values) for values in columns.values()]
    write_table(pa.Table.from_arrays(arrays, names=list(columns)), path)


def _arrow_column(pa, values):
    """One column as pandas' conversion makes it (NaN → null, text → large string), from its
    buffers: ``pa.array`` of anything imports pandas (about 0.4 s) to ask whether it is a pandas
    object."""
    import numpy as np

    if values.dtype == object:  # the driver id, the same on every row
        text = {str(v) for v in values.tolist()}
        if len(text) != 1:
            return pa.array(values.tolist(), type=pa.large_string())
        word = next(iter(text)).encode()
        offsets = np.arange(values.size + 1, dtype=np.int64) * len(word)
        buffers = [None, pa.py_buffer(offsets), pa.py_buffer(word * values.size)]
        return pa.Array.from_buffers(pa.large_string(), values.size, buffers)
    values = np.ascontiguousarray(values, dtype=np.float64)
    missing = np.isnan(values)
    nulls = int(missing.sum())
    valid = pa.py_buffer(np.packbits(~missing, bitorder="little")) if nulls else None
    return pa.Array.from_buffers(pa.float64(), values.size, [valid, pa.py_buffer(values)], null_count=nulls)


def report_lines(report) -> list[str]:
    """A short human summary of an :class:`~mad_data.core.records.IngestReport`."""
    lines = [
        f"{report.log}: {report.log_format} log read by {report.reader}, {report.duration_s:.3f} s, "
        f"{report.frames_read} frame(s) read" + (f" on bus {report.bus}" if report.bus is not None else ""),
        f"telemetry: {report.samples} sample(s) at {report.rate_hz:g} Hz (gaps over {report.max_gap_s:g} s left empty)",
    ]
    for name, count in report.frames_decoded.items():
        lines.append(f"  {name}: {count} frame(s) decoded")
    for channel, gaps in report.gaps.items():
        if gaps:
            lines.append(f"  {channel}: {gaps} gap(s) longer than {report.max_gap_s:g} s")
    if report.bad_frames:
        lines.append(f"  {report.bad_frames} malformed frame(s) skipped")
    lines.extend(f"warning: {w}" for w in report.warnings)
    return lines
