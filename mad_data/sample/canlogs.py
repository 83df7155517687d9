"""The sample's CAN logs: frames of one drive on the sample vehicle's bus, calibrated so the
tidy telemetry the build derives has the driver's target means, written as BLF, ASC or candump.

Calibration works on the values the build will see: the raw integers in the frames, decoded with
the DBC's scale and resampled on the build's grid (:mod:`mad_data.can.resample`), then nudged by
one least significant bit at a time until the resampled mean is on target.
"""

from __future__ import annotations

import gzip
import io
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from mad_data.can.bits import pack, to_raw
from mad_data.can.resample import hold, make_grid
from mad_data.sample.blf import write_blf
from mad_data.sample.drive import Trace, pedals, simulate
from mad_data.sample.roster import SampleDriver

RATE_HZ = 10.0
MAX_GAP_S = 1.0
IDLE_BEFORE_S = 3.0
IDLE_AFTER_S = 2.0
SPEED_LSB_MPS = 0.01 / 3.6
THROTTLE_LSB_PCT = 0.1

#: (name, id, period s, phase s, extended) of every message on the sample bus. The build's grid
#: starts at the log's first frame; the phases keep every mapped frame at least half a millisecond
#: away from a grid point, so that no value depends on how a reader rounds its timestamps.
SCHEDULE = (
    ("STEERING", 0x025, 0.04, 0.001, False),
    ("VEHICLE_SPEED", 0x0B4, 0.1, 0.003, False),
    ("PEDALS", 0x2C1, 0.1, 0.006, False),
    ("ENGINE", 0x1A0, 0.1, 0.008, False),
    ("BODY_STATUS", 0x3F1, 0.2, 0.0, False),  # not in the DBC; opens the log
    ("CLUSTER_INFO", 0x3E1, 1.0, 0.05, False),  # multiplexed: odometer, fuel, temperature
    ("TRAILER", 0x18FEF100, 1.0, 0.5, True),  # an extended id the map does not use
)


@dataclass
class BusLog:
    timestamp: np.ndarray  # absolute seconds, whole microseconds
    arbitration_id: np.ndarray
    is_extended: np.ndarray
    data: np.ndarray  # (n, 8) uint8


def start_time(index: int) -> float:
    """Start of driver ``index``'s drive: four drives a morning from 3 June 2024, UTC."""
    day = datetime(2024, 6, 3 + index // 4, 9, 0, tzinfo=timezone.utc).timestamp()
    return day + 3000.0 * (index % 4) + 0.250


def _calibrated_trace(driver: SampleDriver, seed: int) -> Trace:
    """Secant search on the cruise factor until the simulated mean speed is near the target."""

    def mean_speed(factor: float) -> float:
        trace = simulate(driver, factor, seed)
        total = trace.t_s[-1] + IDLE_BEFORE_S + IDLE_AFTER_S
        return float(np.sum(trace.v_mps) * (trace.t_s[1] - trace.t_s[0]) / total)

    x0, x1 = 0.8, 1.0
    f0, f1 = mean_speed(x0) - driver.speed_mps, mean_speed(x1) - driver.speed_mps
    for _ in range(12):
        if abs(f1) < 0.002 or f1 == f0:
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
        f1 = mean_speed(x1) - driver.speed_mps
    return simulate(driver, x1, seed)


def _times(rng: np.random.Generator, period: float, phase: float, duration: float) -> np.ndarray:
    count = int(np.floor((duration - phase) / period)) + 1
    jitter = rng.uniform(0.0, 0.0005, size=count)
    return phase + np.arange(count) * period + jitter


def _nudge(
    raw: np.ndarray, times: np.ndarray, lsb: float, grid: np.ndarray, target: float, eligible: np.ndarray
) -> np.ndarray:
    """Change single raw values by one LSB until the resampled mean equals ``target`` to within
    half an LSB over the sample count."""
    held, _ = hold(times, raw * lsb, grid, MAX_GAP_S)
    valid = ~np.isnan(held)
    index = np.searchsorted(times, grid[valid], side="right") - 1
    uses = np.bincount(index, minlength=times.size)
    steps = int(np.rint((target * valid.sum() - np.nansum(held)) / lsb))
    candidates = np.flatnonzero((uses == 1) & eligible)
    if abs(steps) > candidates.size:
        raise RuntimeError("sample calibration: not enough frames to nudge")
    if steps:
        chosen = candidates[np.linspace(0, candidates.size - 1, abs(steps)).astype(np.int64)]
        chosen = np.unique(chosen)
        while chosen.size < abs(steps):  # linspace collided on a short list: fill from the rest
            rest = np.setdiff1d(candidates, chosen)
            chosen = np.union1d(chosen, rest[: abs(steps) - chosen.size])
        raw = raw.copy()
        raw[chosen] += np.sign(steps)
    return raw


def bus_log(driver: SampleDriver, index: int, seed: int) -> BusLog:
    trace = _calibrated_trace(driver, seed)
    rng = np.random.default_rng(abs(hash_seed(seed, driver.driver_id)))
    duration = trace.t_s[-1] + IDLE_BEFORE_S + IDLE_AFTER_S
    times = {name: _times(rng, period, phase, duration) for name, _, period, phase, _ in SCHEDULE}
    first = min(t[0] for t in times.values())
    grid = make_grid(max(t[-1] for t in times.values()) - first, RATE_HZ)

    def at(name: str, values: np.ndarray) -> np.ndarray:
        return np.interp(times[name] - IDLE_BEFORE_S, trace.t_s, values, left=values[0], right=values[-1])

    # speed: raw 0.01 km/h steps, calibrated on the resampled grid
    speed_t = times["VEHICLE_SPEED"] - first
    speed = at("VEHICLE_SPEED", trace.v_mps)
    held, _ = hold(speed_t, speed, grid, MAX_GAP_S)
    speed = speed * (driver.speed_mps / np.nanmean(held))  # the last few tenths of a per cent
    speed_raw = np.rint(speed / SPEED_LSB_MPS).astype(np.int64)
    speed_raw = _nudge(speed_raw, speed_t, SPEED_LSB_MPS, grid, driver.speed_mps, speed_raw > 300)
    # throttle: scale the pedal model's gain, then nudge in 0.1 % steps
    throttle1, brake_full = pedals(trace, 1.0)
    throttle1 = at("PEDALS", throttle1)
    pedal_t = times["PEDALS"] - first
    held, _ = hold(pedal_t, throttle1, grid, MAX_GAP_S)
    gain = driver.throttle_pct / np.nanmean(held)
    throttle_raw = np.rint(np.clip(throttle1 * gain, 0, 100) / THROTTLE_LSB_PCT).astype(np.int64)
    throttle_raw = _nudge(
        throttle_raw, pedal_t, THROTTLE_LSB_PCT, grid, driver.throttle_pct, (throttle_raw > 20) & (throttle_raw < 990)
    )
    brake = at("PEDALS", brake_full)
    accel = at("PEDALS", trace.a_mps2)

    payloads = {
        "STEERING": _steering(times["STEERING"], at("STEERING", trace.steer_deg)),
        "VEHICLE_SPEED": _speed(speed_raw, rng),
        "PEDALS": pack(
            [
                (throttle_raw.astype(np.uint64), 0, 10, False),
                (to_raw(brake, 0.1, 0, 10, False), 16, 10, False),
                ((brake > 0.5).astype(np.uint64), 32, 1, False),
                (to_raw(accel, 0.001, 0, 16, True), 40, 16, False),
            ],
            throttle_raw.size,
        ),
        "ENGINE": _engine(at("ENGINE", trace.v_mps), rng),
        "BODY_STATUS": _counter_payload(times["BODY_STATUS"].size, 0x5A),
        "CLUSTER_INFO": _cluster(at("CLUSTER_INFO", trace.s_m), index),
        "TRAILER": _counter_payload(times["TRAILER"].size, 0xC3),
    }
    all_t, all_id, all_ext, all_data = [], [], [], []
    for name, frame_id, _, _, extended in SCHEDULE:
        count = times[name].size
        all_t.append(times[name])
        all_id.append(np.full(count, frame_id, dtype=np.uint32))
        all_ext.append(np.full(count, extended))
        all_data.append(payloads[name])
    t = np.concatenate(all_t)
    order = np.argsort(t, kind="stable")
    start = start_time(index)
    absolute = np.round((start + np.concatenate(all_t)[order]) * 1e6) / 1e6
    return BusLog(
        absolute, np.concatenate(all_id)[order], np.concatenate(all_ext)[order], np.concatenate(all_data)[order]
    )


def hash_seed(seed: int, text: str) -> int:
    value = seed
    for char in text:
        value = (value * 1_000_003 + ord(char)) % (2**61 - 1)
    return value


def _steering(times: np.ndarray, angle: np.ndarray) -> np.ndarray:
    rate = np.gradient(angle, times)
    counter = (np.arange(times.size) % 16).astype(np.uint64)
    return pack(
        [
            (to_raw(angle, 0.1, 0, 16, True), 7, 16, True),
            (to_raw(rate, 1, 0, 12, True), 23, 12, True),
            (counter, 59, 4, True),
        ],
        times.size,
    )


def _speed(speed_raw: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    wheel = np.clip(speed_raw + rng.integers(-3, 4, size=speed_raw.size), 0, None)
    counter = (np.arange(speed_raw.size) % 256).astype(np.uint64)
    return pack(
        [
            (speed_raw.astype(np.uint64), 7, 16, True),
            (wheel.astype(np.uint64), 23, 16, True),
            (counter, 55, 8, True),
        ],
        speed_raw.size,
    )


def _engine(speed: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    gear = np.clip(1 + (speed / 4.0).astype(np.int64), 1, 5)  # for the engine speed only
    rpm = 800 + speed * 3.6 * 42 / gear + rng.normal(0, 15, size=speed.size)
    return pack(
        [
            (to_raw(rpm, 0.25, 0, 16, False), 0, 16, False),
            (to_raw(np.full(speed.size, 88.0), 1, -40, 8, False), 16, 8, False),
            (np.full(speed.size, 3, dtype=np.uint64), 24, 4, False),  # gear D
        ],
        speed.size,
    )


def _cluster(distance: np.ndarray, index: int) -> np.ndarray:
    page = (np.arange(distance.size) % 3).astype(np.uint64)
    odometer = to_raw(12000.0 + 850.0 * index + distance / 1000.0, 0.1, 0, 24, False)
    fuel = to_raw(np.full(distance.size, 62.5 - index), 0.5, 0, 8, False)
    temperature = to_raw(np.full(distance.size, 24.5), 0.5, -40, 8, False)
    value = np.where(page == 0, odometer, np.where(page == 1, fuel, temperature))
    return pack([(page, 0, 2, False), (value, 8, 24, False)], distance.size)


def _counter_payload(count: int, salt: int) -> np.ndarray:
    counter = np.arange(count, dtype=np.uint64)
    return pack([(counter % 65536, 0, 16, False), (np.full(count, salt, dtype=np.uint64), 16, 8, False)], count)


# --- writers -------------------------------------------------------------------------------------


def write_log(log: BusLog, path: Path) -> None:
    suffix = "".join(path.suffixes)
    if suffix == ".blf":
        _write_blf(log, path)
    elif suffix == ".asc.gz":
        _write_gz(_asc_text(log), path)
    elif suffix == ".log.gz":
        _write_gz(_candump_text(log), path)
    else:
        raise ValueError(f"the sample writes no {suffix} logs")


def _write_gz(text: str, path: Path) -> None:
    with open(path, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=9) as gz:
        gz.write(text.encode("ascii"))


def _write_blf(log: BusLog, path: Path) -> None:
    # our own writer, not python-can's: its bytes changed between releases (4.3's timestamps)
    write_blf(path, log.timestamp, log.arbitration_id, log.is_extended, log.data)


def _hex_bytes(data: np.ndarray) -> list[str]:
    return [" ".join(f"{b:02X}" for b in row) for row in data.tolist()]


def _asc_text(log: BusLog) -> str:
    start = np.floor(float(log.timestamp[0]) * 1000) / 1000  # the header holds milliseconds
    stamp = datetime.fromtimestamp(start, tz=timezone.utc)
    header_date = (
        stamp.strftime("%a %b %d %I:%M:%S") + f".{stamp.microsecond // 1000:03d} " + stamp.strftime("%p %Y").lower()
    )
    out = io.StringIO()
    out.write(f"date {header_date}\nbase hex  timestamps absolute\ninternal events logged\n")
    out.write("// version 9.0.0\n")
    out.write(f"Begin Triggerblock {header_date}\n")
    out.write("   0.000000 Start of measurement\n")
    relative = log.timestamp - start
    for t, frame_id, extended, data in zip(
        relative.tolist(), log.arbitration_id.tolist(), log.is_extended.tolist(), _hex_bytes(log.data), strict=True
    ):
        ident = f"{frame_id:X}x" if extended else f"{frame_id:X}"
        out.write(f"{t:11.6f} 1  {ident:<15} Rx   d 8 {data}\n")
    out.write("End TriggerBlock\n")
    return out.getvalue()


def _candump_text(log: BusLog) -> str:
    out = io.StringIO()
    for t, frame_id, extended, data in zip(
        log.timestamp.tolist(), log.arbitration_id.tolist(), log.is_extended.tolist(), log.data.tolist(), strict=True
    ):
        ident = f"{frame_id:08X}" if extended else f"{frame_id:03X}"
        out.write(f"({t:.6f}) can0 {ident}#{bytes(data).hex().upper()}\n")
    return out.getvalue()
