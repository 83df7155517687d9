"""A synthetic drive of the sample route: speed, pedals and steering over time.

The route is a 5.7 km urban loop: traffic lights, turns, a U-turn, lane changes to overtake,
a stretch of steady speed and a stretch of hard acceleration. A simple longitudinal controller
drives it: it accelerates towards the cruise speed of the stretch, brakes in time for slower
zones and stops, and waits at red lights. Pedals follow from the acceleration the controller
asks for. The driver's style sets cruise speed, acceleration, braking and waiting.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np

from mad_data.sample.roster import SampleDriver

SIM_DT_S = 0.05


@dataclass(frozen=True)
class Zone:
    start_m: float
    end_m: float
    cruise_mps: float  # cruise speed of the stretch before the driver's factor
    cap_mps: float | None = None  # absolute cap (turns, U-turn) that no driver exceeds
    stop_s: float | None = None  # a stop at the end of the zone lasting this long (base)
    steer: str = "straight"  # straight, left, right, uturn, lane_left, lane_right


def route() -> list[Zone]:
    """The sample route: (length m, cruise m/s, cap, stop, steering) stretches, 5.7 km in all."""
    legs = [
        (120, 7.0, None, None, "straight"),
        (25, 7.0, 4.2, None, "right"),  # turning onto the side street
        (380, 9.0, None, 40.0, "straight"),  # red light
        (30, 6.0, 3.8, None, "left"),
        (150, 8.0, None, 10.0, "straight"),  # entering the main road: yield and wait
        (40, 10.0, None, None, "right"),  # merge
        (900, 11.5, None, None, "straight"),  # steady speed straight
        (60, 11.5, None, None, "lane_left"),  # lane change to overtake
        (300, 12.0, None, None, "straight"),
        (60, 12.0, None, None, "lane_right"),
        (420, 11.0, None, 50.0, "straight"),  # red light
        (35, 8.0, None, None, "straight"),  # crossing the intersection
        (500, 13.0, None, None, "straight"),  # straight accelerating
        (35, 6.0, 2.6, 4.0, "uturn"),  # U-turn after a short stop
        (650, 11.0, None, 35.0, "straight"),  # red light
        (30, 6.0, 4.0, None, "left"),
        (450, 9.5, None, None, "straight"),
        (60, 9.5, None, None, "lane_left"),
        (380, 10.0, None, 45.0, "straight"),  # red light
        (30, 6.0, 4.2, None, "right"),
        (420, 10.5, None, None, "straight"),
        (35, 8.0, None, 8.0, "straight"),  # stop sign before crossing
        (590, 10.0, None, 0.0, "straight"),  # arrive and stop
    ]
    zones, position = [], 0.0
    for length, cruise, cap, stop, steer in legs:
        zones.append(Zone(position, position + length, cruise, cap, stop, steer))
        position += length
    return zones


@dataclass(frozen=True)
class Style:
    accel_mps2: float
    decel_mps2: float
    wait_factor: float  # how long the driver waits where waiting is their choice


STYLES = {
    "risky": Style(accel_mps2=2.6, decel_mps2=3.0, wait_factor=0.5),
    "none": Style(accel_mps2=1.8, decel_mps2=2.2, wait_factor=1.0),
    "cautious": Style(accel_mps2=1.2, decel_mps2=1.6, wait_factor=1.6),
}


@dataclass
class Trace:
    """The simulated drive at ``SIM_DT_S``: time, distance, speed, acceleration, steering."""

    t_s: np.ndarray
    s_m: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    steer_deg: np.ndarray
    stopped: np.ndarray  # waiting at a stop


def simulate(driver: SampleDriver, cruise_factor: float, seed: int) -> Trace:
    rng = random.Random(f"{seed}:{driver.driver_id}:drive")
    style = STYLES[driver.drives]
    zones = route()
    # waits: red lights are not the driver's choice, yields and stop signs are
    waits = []
    for zone in zones:
        if zone.stop_s is None:
            waits.append(None)
        elif zone.stop_s >= 15:
            waits.append(zone.stop_s * rng.uniform(0.6, 1.2))
        else:
            waits.append(zone.stop_s * style.wait_factor * rng.uniform(0.8, 1.2))
    t = s = v = 0.0
    zone_index = 0
    waiting_left = None
    out_t, out_s, out_v, out_a, out_steer, out_stop = [], [], [], [], [], []
    steer_noise = 0.0
    while zone_index < len(zones):
        zone = zones[zone_index]
        target = _zone_speed(zone, cruise_factor)
        accel = style.accel_mps2 * float(np.clip((target - v) / 2.0, -1.0, 1.0))
        # look ahead for slower zones and stops
        for ahead in range(zone_index, min(zone_index + 3, len(zones))):
            upcoming = zones[ahead]
            if upcoming.stop_s is not None:
                limit, at = 0.0, upcoming.end_m - 1.0
            elif ahead > zone_index:
                limit, at = _zone_speed(upcoming, cruise_factor), upcoming.start_m
            else:
                continue
            distance = max(at - s, 0.05)
            if v > limit and (v * v - limit * limit) >= 2 * style.decel_mps2 * 0.85 * distance:
                accel = min(accel, -min((v * v - limit * limit) / (2 * distance), 6.0))
        stopped = False
        if waiting_left is not None:
            accel, v, stopped = 0.0, 0.0, True
            waiting_left -= SIM_DT_S
            if waiting_left <= 0:
                waiting_left = None
                zone_index += 1
        else:
            v = max(v + accel * SIM_DT_S, 0.0)
            s += v * SIM_DT_S
            if zone.stop_s is not None and s >= zone.end_m - 1.5 and v < 0.4:
                v, accel = 0.0, 0.0
                waiting_left = waits[zone_index] if zone.stop_s > 0 else 3.0
                if zone_index == len(zones) - 1:
                    waiting_left = 3.0
            elif s >= zone.end_m:
                zone_index += 1
        steer_noise = 0.97 * steer_noise + rng.gauss(0.0, 0.35)
        out_t.append(t)
        out_s.append(s)
        out_v.append(v)
        out_a.append(accel)
        out_steer.append(_steer(zone, s) + steer_noise)
        out_stop.append(stopped)
        t += SIM_DT_S
        if t > 4000:  # a controller bug, not a long drive
            raise RuntimeError(f"sample drive of {driver.driver_id} did not finish")
    return Trace(
        *(np.asarray(x, dtype=np.float64) for x in (out_t, out_s, out_v, out_a, out_steer)),
        np.asarray(out_stop, dtype=bool),
    )


def _zone_speed(zone: Zone, factor: float) -> float:
    speed = zone.cruise_mps * factor
    return min(speed, zone.cap_mps) if zone.cap_mps is not None else speed


def _steer(zone: Zone, s: float) -> float:
    if zone.steer == "straight":
        return 0.0
    phase = (s - zone.start_m) / max(zone.end_m - zone.start_m, 1.0)
    phase = min(max(phase, 0.0), 1.0)
    bump = np.sin(np.pi * phase)
    if zone.steer == "left":
        return 340.0 * bump
    if zone.steer == "right":
        return -330.0 * bump
    if zone.steer == "uturn":
        return 470.0 * bump
    wave = np.sin(2 * np.pi * phase)
    return 28.0 * wave if zone.steer == "lane_left" else -28.0 * wave


def pedals(trace: Trace, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """Throttle and brake (%) from the controller's acceleration; ``gain`` scales the throttle."""
    a, v = trace.a_mps2, trace.v_mps
    driving = (a > -0.15) & ~trace.stopped & (v > 0.05)
    throttle = np.where(driving, gain * (6.0 + 1.1 * v + 10.0 * np.clip(a, 0, None)), 0.0)
    brake = np.where(a < -0.15, np.clip(6.0 + 14.0 * -a, 0, 100), 0.0)
    brake = np.where(trace.stopped, 18.0, brake)
    return np.clip(throttle, 0, 100), brake
