"""Unit conversion into the canonical channels, once, at the reader."""

from __future__ import annotations

import math

import numpy as np

from mad_data.core.errors import ConfigError

_SPEED = {"km/h": 1 / 3.6, "kph": 1 / 3.6, "kmh": 1 / 3.6, "km/hr": 1 / 3.6, "mph": 0.44704, "m/s": 1.0, "mps": 1.0}
_ANGLE = {"deg": 1.0, "degree": 1.0, "degrees": 1.0, "°": 1.0, "rad": 180 / math.pi}
_PRESSURE = {"bar", "kpa", "mpa", "pa", "psi"}


def converter(channel: str, unit: str | None, full_scale: float | None, where: str):
    """A function turning raw signal values in ``unit`` into ``channel``'s unit.

    ``where`` names the config field for the error message."""
    key = (unit or "").strip().lower().replace(" ", "")
    if channel == "speed_mps":
        if key in _SPEED:
            return _scale(_SPEED[key])
    elif channel == "steering_deg":
        if key in _ANGLE:
            return _scale(_ANGLE[key])
    elif channel in ("throttle_pct", "brake_pct"):
        if key in ("%", "pct", "percent"):
            return _scale(1.0)
        if key in ("fraction", "1", "0-1"):
            return _scale(100.0)
        if key in ("switch", "bool", "on/off"):
            return lambda v: np.where(np.asarray(v, dtype=np.float64) > 0, 100.0, 0.0)
        if key in _PRESSURE:
            if full_scale is None:
                raise ConfigError(
                    None, f"unit {unit!r} is a pressure: set full_scale (the value that counts as 100 %)", field=where
                )
            return _scale(100.0 / full_scale)
    raise ConfigError(
        None, f"cannot convert unit {unit!r} into {channel}; set `unit` to one the channel accepts", field=where
    )


def _scale(factor: float):
    def apply(values):
        return np.asarray(values, dtype=np.float64) * factor

    return apply
