"""Unit conversion into the canonical channels, once, at the reader.

The tables below are the one list of accepted units: the error for any other unit quotes them,
and ``docs/config.md`` prints them (:func:`units_note`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

from mad_data.core.errors import ConfigError

_SPEED = {"km/h": 1 / 3.6, "kph": 1 / 3.6, "kmh": 1 / 3.6, "km/hr": 1 / 3.6, "mph": 0.44704, "m/s": 1.0, "mps": 1.0}
_ANGLE = {"deg": 1.0, "degree": 1.0, "degrees": 1.0, "°": 1.0, "rad": 180 / math.pi}
_PERCENT = ("%", "pct", "percent")
_FRACTION = ("fraction", "1", "0-1")
_SWITCH = ("switch", "bool", "on/off")
_PRESSURE = ("bar", "kpa", "mpa", "pa", "psi")
#: the unit of a raw count (an 8-bit pedal position, 0-255): only with ``full_scale``
_COUNT = ("count", "counts", "raw")
PEDALS = ("throttle_pct", "brake_pct")


def accepted_units(channel: str, code: bool = False) -> str:
    """The units ``channel`` accepts, as the error message (and, ``code``: the docs) list them."""

    def names(units: Iterable[str]) -> str:
        return ", ".join(f"`{u}`" if code else u for u in units)

    if channel == "speed_mps":
        return names(_SPEED)
    if channel == "steering_deg":
        return names(_ANGLE)
    return (
        f"{names(_PERCENT)}; {names(_FRACTION)} (0-1, times 100); {names(_SWITCH)} (any value > 0 is 100 %, "
        f"else 0); with full_scale (the value that counts as 100 %): any unit but a switch, such as the "
        f"pressures {names(_PRESSURE)}, a raw {names(_COUNT)}, or none"
    )


def units_note() -> str:
    """The Markdown table of accepted units under ``[can.channels.<channel>]`` in docs/config.md."""
    rows = [
        ("`speed_mps`", "speed_mps"),
        ("`throttle_pct`, `brake_pct`", "throttle_pct"),
        ("`steering_deg`", "steering_deg"),
    ]
    table = ["| channel | units |", "| --- | --- |"]
    table += [f"| {label} | {accepted_units(channel, code=True)} |" for label, channel in rows]
    return "\n".join(
        [
            "Units understood (case and spaces ignored):",
            "",
            *table,
            "",
            "With `full_scale`, a pedal's value is taken as `value / full_scale x 100` whatever its unit says",
            "(a DBC's `%` on a 0-255 count, a pressure, a count without a unit). `full_scale` on speed or",
            "steering, or with `switch`, is an error. Any other unit is an error naming the field and listing",
            "these: no channel is ever taken in a unit it was not converted from. How log ids match database",
            "messages is in [can.md](can.md).",
        ]
    )


def converter(channel: str, unit: str | None, full_scale: float | None, where: str) -> Callable[[Any], Any]:
    """A function turning raw signal values in ``unit`` into ``channel``'s unit.

    ``where`` names the config field of the unit for the error message (the ``full_scale`` next to
    it for an error about that)."""
    key = (unit or "").strip().lower().replace(" ", "")
    if full_scale is not None and channel not in PEDALS:
        raise ConfigError(
            None,
            f"full_scale applies to throttle_pct and brake_pct only, not {channel} (its unit: {unit or 'none'})",
            field=where.removesuffix(".unit") + ".full_scale",
        )
    if channel == "speed_mps":
        if key in _SPEED:
            return _scale(_SPEED[key])
    elif channel == "steering_deg":
        if key in _ANGLE:
            return _scale(_ANGLE[key])
    elif channel in PEDALS:
        if key in _SWITCH:
            if full_scale is not None:
                raise ConfigError(
                    None, f"unit {unit!r} is a switch (0 or 100 %): full_scale does not apply", field=where
                )
            return _switch
        if full_scale is not None:  # whatever the unit says, full_scale is what counts as 100 %
            return _scale(100.0 / full_scale)
        if key in _PERCENT:
            return _scale(1.0)
        if key in _FRACTION:
            return _scale(100.0)
        if key in _PRESSURE or key in _COUNT:
            raise ConfigError(
                None,
                f"unit {unit!r} is a pressure or a count: set full_scale (the value that counts as 100 %)",
                field=where,
            )
    shown = repr(unit) if unit else "none (the database states no unit)"
    raise ConfigError(
        None, f"cannot convert unit {shown} into {channel}; accepted: {accepted_units(channel)}", field=where
    )


# numpy on first use: the options module imports this one to document the units
def _switch(values: Any) -> Any:
    import numpy as np

    return np.where(np.asarray(values, dtype=np.float64) > 0, 100.0, 0.0)


def _scale(factor: float) -> Callable[[Any], Any]:
    def apply(values: Any) -> Any:
        import numpy as np

        return np.asarray(values, dtype=np.float64) * factor

    return apply
