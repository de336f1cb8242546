"""Units at the edge (the vpype pattern): parse ``"3mm"``, ``"95deg"``, ``"1000x500mm"`` and
``"X,Y,Z"`` once, use SI inside.

Inside the toolkit lengths are metres and angles radians; a name that carries another unit says
so (``feed_mm_min``, ``angle_deg``). On the command line one rule holds for every flag: a length
takes a unit (``10mm``, ``0.01m``, ``2.5cm``, ``1in``) and a bare number is millimetres; an angle
takes ``deg`` or ``rad`` and a bare number is degrees. The ``*_arg`` factories make argparse
types that apply it and check the range, so a wrong value is a one-line usage error (they raise
``argparse.ArgumentTypeError``, the one exception whose message argparse shows).
"""

from __future__ import annotations

import argparse
import math
import re
from typing import Callable

from .errors import EggValueError

#: metres per unit
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "um": 1e-6, "in": 0.0254, "ft": 0.3048}
#: radians per unit
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0}
#: what a bare number means on the command line
DEFAULT_LENGTH_UNIT = "mm"
DEFAULT_ANGLE_UNIT = "deg"
#: said in every length flag's --help
LENGTH_HELP = "a length with a unit (mm, cm, m, in); a bare number is mm"

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf|nan)\s*([a-zA-Z°]*)\s*$",
                     re.IGNORECASE)


#: how each kind of value is written, for the messages
_EXAMPLES = {"length": "a number with a unit, e.g. 3mm", "angle": "a number with a unit, e.g. 95deg",
             "feed": "a number with a unit, e.g. 3000mm/min"}


def _split(text, kind: str) -> tuple[float, str]:
    example = _EXAMPLES.get(kind, "a plain number, e.g. 2")
    match = _NUMBER.match(str(text))
    if not match:
        article = "an" if kind[0] in "aeiou" else "a"
        raise EggValueError(f"cannot read {str(text).strip()!r} as {article} {kind}; write {example}")
    value = float(match.group(1))
    if not math.isfinite(value):
        raise EggValueError(f"{str(text).strip()!r} is not a finite {kind}; write {example}")
    return value, match.group(2)


def parse_length(text: str | float, default_unit: str = DEFAULT_LENGTH_UNIT) -> float:
    """Parse a length such as ``"3mm"`` or ``"0.2in"`` and return metres.

    A bare number is read in ``default_unit`` (millimetres unless told otherwise).
    """
    value, unit = _split(text, "length")
    unit = unit or default_unit
    if unit not in LENGTH_UNITS:
        raise EggValueError(f"unknown length unit {unit!r} in {str(text).strip()!r}; use one of {', '.join(LENGTH_UNITS)}")
    return value * LENGTH_UNITS[unit]


def parse_angle(text: str | float, default_unit: str = DEFAULT_ANGLE_UNIT) -> float:
    """Parse an angle such as ``"95deg"`` or ``"1.6rad"`` and return radians.

    A bare number is read in ``default_unit`` (degrees unless told otherwise).
    """
    value, unit = _split(text, "angle")
    unit = unit or default_unit
    if unit not in ANGLE_UNITS:
        raise EggValueError(f"unknown angle unit {unit!r} in {str(text).strip()!r}; use deg or rad")
    return value * ANGLE_UNITS[unit]


def parse_size(text: str, what: str = "size", default_unit: str = DEFAULT_LENGTH_UNIT) -> tuple[float, float]:
    """``"LENGTHxWIDTH"`` such as ``"1000x500mm"``, ``"1x0.5m"`` or ``"1000mmx50cm"`` in metres.

    A unit after the second number applies to both unless the first has its own.
    """
    parts = str(text).strip().lower().split("x")
    if len(parts) != 2 or not all(parts):
        raise EggValueError(f"cannot read {what} {str(text).strip()!r}; write LENGTHxWIDTH, e.g. 1000x500mm")
    first, second = parts
    unit = re.sub(r"^[-+0-9.e]*", "", second) or default_unit
    if re.fullmatch(r"[-+]?[0-9.]+(e[-+]?\d+)?", first):
        first += unit
    return parse_length(first, default_unit), parse_length(second if second[-1].isalpha() else second + unit, default_unit)


def parse_point(text: str, scale: float = 1.0, what: str = "point") -> tuple[float, float, float]:
    """``"X,Y,Z"`` (three finite numbers) times ``scale`` (e.g. metres per unit of a surface file)."""
    parts = str(text).strip().split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3:
        raise EggValueError(f"cannot read {what} {str(text).strip()!r}; write X,Y,Z (three numbers)")
    if not all(math.isfinite(v) for v in values):
        raise EggValueError(f"{what} {str(text).strip()!r} is not finite; write X,Y,Z with real numbers")
    return tuple(v * scale for v in values)


def parse_feed(text: str | float) -> float:
    """A feed (speed) such as ``"3000"``, ``"3000mm/min"``, ``"50mm/s"`` or ``"0.05m/s"``, in mm/min
    (GRBL's F unit; a bare number is mm/min, the length part is read by :func:`parse_length`)."""
    raw = str(text).strip()
    length, _, per = raw.partition("/")
    if per not in ("", "min", "s"):
        raise EggValueError(f"feed {raw!r}: write mm/min or mm/s, e.g. 3000mm/min")
    if not per and not re.search(r"[a-zA-Z]", length):
        length += "mm"
    return parse_length(length) * 1000.0 * (60.0 if per == "s" else 1.0)


FEED_HELP = "a speed with a unit (mm/min, mm/s); a bare number is mm/min"


def length_scale(unit: str) -> float:
    """Metres per ``unit`` (for ``--units`` of a surface file)."""
    if unit not in LENGTH_UNITS:
        raise EggValueError(f"unknown unit {unit!r}; use one of {', '.join(LENGTH_UNITS)}")
    return LENGTH_UNITS[unit]


def _ranged(parse: Callable[[str], float], kind: str, show: Callable[[float], str], lo: float | None,
            hi: float | None, lo_open: bool) -> Callable[[str], float]:
    def convert(text: str) -> float:
        try:
            value = parse(text)
        except EggValueError as exc:  # argparse keeps the message of ArgumentTypeError only
            raise argparse.ArgumentTypeError(str(exc)) from None
        if lo is not None and (value < lo or (lo_open and value == lo)):
            raise argparse.ArgumentTypeError(f"{kind} {str(text).strip()!r} must be {'more than' if lo_open else 'at least'} "
                                f"{show(lo)}")
        if hi is not None and value > hi:
            raise argparse.ArgumentTypeError(f"{kind} {str(text).strip()!r} must be at most {show(hi)}")
        return value

    convert.__name__ = kind  # argparse names the type in its messages
    return convert


def length_arg(lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    """An argparse type: a length (bare number mm) in metres within [lo, hi] metres."""
    return _ranged(parse_length, "length", lambda v: f"{v * 1000:g} mm", lo, hi, lo_open)


def positive_length(hi: float | None = None):
    """An argparse type: a length > 0 (bare number mm), in metres."""
    return length_arg(0.0, hi, lo_open=True)


def angle_arg(lo: float | None = None, hi: float | None = None, lo_open: bool = False):
    """An argparse type: an angle (bare number degrees) in radians within [lo, hi] radians."""
    return _ranged(parse_angle, "angle", lambda v: f"{math.degrees(v):g} deg", lo, hi, lo_open)


def feed_arg(lo: float = 0.0, hi: float = 1e6):
    """An argparse type: a feed in mm/min (:func:`parse_feed`) in (lo, hi] mm/min."""
    return _ranged(parse_feed, "feed", lambda v: f"{v:g} mm/min", lo, hi, lo_open=True)


def number_arg(lo: float | None = None, hi: float | None = None, lo_open: bool = False, kind: str = "number"):
    """An argparse type: a finite plain number within [lo, hi]."""
    def parse(text):
        value, unit = _split(text, kind)
        if unit:
            raise EggValueError(f"{kind} {str(text).strip()!r} takes no unit")
        return value
    return _ranged(parse, kind, lambda v: f"{v:g}", lo, hi, lo_open)


def count_arg(lo: int = 1, hi: int | None = None, kind: str = "count"):
    """An argparse type: an integer within [lo, hi] (limits that cannot be meant are named)."""
    def convert(text: str) -> int:
        try:
            value = int(str(text).strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {str(text).strip()!r} is not a whole number") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"{kind} {value} is out of range; give {lo}..{hi}" if hi is not None
                                else f"{kind} {value} must be at least {lo}")
        return value

    convert.__name__ = kind
    return convert
