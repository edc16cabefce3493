"""Quantities with units at the file boundary: ``"1050 mm"``, ``"226 kN"``, ``"65 deg"``.

Inside wheelrail everything is SI. Files may give a bare number (taken as SI) or a string
``"<number> <unit>"``; the unit must belong to the field's dimension, otherwise the value is
refused with a message that names the field.
"""

from __future__ import annotations

from .errors import InputError

import math

__all__ = ["UNITS", "normalise_unit", "parse_quantity", "UnitError"]

_DEG = math.pi / 180.0

#: dimension -> {normalised unit: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "km": 1e3},
    "mass": {"kg": 1.0, "t": 1e3},
    "force": {"n": 1.0, "kn": 1e3, "mn": 1e6},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": _DEG},
    "stiffness": {"n/m": 1.0, "kn/m": 1e3, "mn/m": 1e6, "kn/mm": 1e6, "n/mm": 1e3},
    "damping": {"ns/m": 1.0, "kns/m": 1e3, "mns/m": 1e6},
    "rot_stiffness": {"nm/rad": 1.0, "knm/rad": 1e3, "mnm/rad": 1e6},
    "rot_damping": {"nms/rad": 1.0, "knms/rad": 1e3, "mnms/rad": 1e6},
    "inertia": {"kgm2": 1.0, "tm2": 1e3},
    "speed": {"m/s": 1.0, "km/h": 1.0 / 3.6},
    "time": {"s": 1.0, "ms": 1e-3},
    "angular_speed": {"rad/s": 1.0, "mrad/s": 1e-3, "deg/s": _DEG},
    "pressure": {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9, "n/m2": 1.0, "n/mm2": 1e6},
    "dimensionless": {"": 1.0, "-": 1.0},
}


class UnitError(InputError):
    """A quantity that cannot be read: bad number, unknown unit or wrong dimension."""


def normalise_unit(unit: str) -> str:
    """A unit as the tables spell it: lower case, no spaces or multiplication signs, ² as 2."""
    u = unit.strip().lower()
    for ch in (" ", "*", "·", "^", "⋅"):
        u = u.replace(ch, "")
    return u.replace("²", "2")


def parse_quantity(value, dimension: str) -> float:
    """Convert ``value`` (number = SI, or ``"number unit"``) of ``dimension`` to a float in SI."""
    if isinstance(value, bool):
        raise UnitError(f"expected a number, got {value!r}")
    if isinstance(value, (int, float)):
        try:
            return float(value)
        except OverflowError:
            raise UnitError(f"number too large ({str(value)[:20]}...)") from None
    if not isinstance(value, str):
        raise UnitError(f"expected a number or a 'number unit' string, got {value!r}")
    text = value.strip()
    parts = text.split(None, 1)
    try:
        number = float(parts[0])
    except (ValueError, IndexError):
        raise UnitError(f"cannot read a number from {value!r}") from None
    unit = normalise_unit(parts[1]) if len(parts) > 1 else ""
    table = UNITS[dimension]
    if not unit and "" not in table:
        raise UnitError(f"{value!r} has no unit; write a bare number for SI or add a unit "
                        f"({', '.join(table)})")
    if unit in table:
        return number * table[unit]
    for dim, other in UNITS.items():
        if unit in other and dim != dimension:
            raise UnitError(
                f"unit {parts[1]!r} is a {dim.replace('_', ' ')}, expected a "
                f"{dimension.replace('_', ' ')} ({', '.join(k for k in table if k)})"
            )
    raise UnitError(f"unknown unit {parts[1]!r} for a {dimension}")
