"""Units at the edge (the vpype pattern): parse ``"3mm"``, ``"95deg"`` once, use SI inside.

Inside the toolkit lengths are metres and angles radians; a name that carries another unit says
so (``feed_mm_min``, ``angle_deg``).
"""

from __future__ import annotations

import math
import re

from .errors import EggValueError

#: metres per unit
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "um": 1e-6, "in": 0.0254, "ft": 0.3048}
#: radians per unit
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0}

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z°]*)\s*$")


def _split(text: str, kind: str) -> tuple[float, str]:
    match = _NUMBER.match(str(text))
    if not match:
        raise EggValueError(f"cannot read {text!r} as a {kind}; write a number with a unit, e.g. 3mm")
    return float(match.group(1)), match.group(2)


def parse_length(text: str | float, default_unit: str = "m") -> float:
    """Parse a length such as ``"3mm"`` or ``"0.2in"`` and return metres.

    A bare number is read in ``default_unit``.
    """
    value, unit = _split(text, "length")
    unit = unit or default_unit
    if unit not in LENGTH_UNITS:
        raise EggValueError(f"unknown length unit {unit!r} in {text!r}; use one of {', '.join(LENGTH_UNITS)}")
    return value * LENGTH_UNITS[unit]


def parse_angle(text: str | float, default_unit: str = "deg") -> float:
    """Parse an angle such as ``"95deg"`` or ``"1.6rad"`` and return radians.

    A bare number is read in ``default_unit`` (degrees unless told otherwise).
    """
    value, unit = _split(text, "angle")
    unit = unit or default_unit
    if unit not in ANGLE_UNITS:
        raise EggValueError(f"unknown angle unit {unit!r} in {text!r}; use deg or rad")
    return value * ANGLE_UNITS[unit]


def length_scale(unit: str) -> float:
    """Metres per ``unit`` (for ``--units`` of a surface file)."""
    if unit not in LENGTH_UNITS:
        raise EggValueError(f"unknown unit {unit!r}; use one of {', '.join(LENGTH_UNITS)}")
    return LENGTH_UNITS[unit]
