"""Collect every problem of a document before raising (the ezdxf ``Auditor`` pattern).

A reader walks the whole document, records each problem with the field it concerns, and raises
one :class:`~egg.errors.EggValueError` at the end whose single line lists them all and names the
fix. Values are checked here once (finite numbers, integer ids, vectors of a given length), so
every contract reports a bad field in the same words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import EggValueError

#: at most this many problems are spelled out in the one-line message
SHOWN = 8


@dataclass
class Audit:
    """Problems found in one document. ``where`` names the document (its path) in the message;
    ``fix`` is what to do about it (e.g. "regenerate it with `egg layout`")."""

    where: str
    fix: str
    problems: list[str] = field(default_factory=list)

    def add(self, problem: str) -> None:
        self.problems.append(problem)

    def require(self, condition: bool, problem: str) -> bool:
        if not condition:
            self.add(problem)
        return bool(condition)

    def require_fields(self, doc: dict, names) -> None:
        """Stop at once (with every problem so far) when ``doc`` lacks any of ``names``: the rest
        of a reader indexes them."""
        missing = [k for k in names if k not in doc]
        if missing:
            self.add(f"lacks {', '.join(missing)}")
            self.raise_if_any()

    def number(self, value, name: str, default: float = math.nan, positive: bool = False,
               nonnegative: bool = False) -> float:
        """``value`` as a finite float; ``default`` (NaN: a problem) when it is not one."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(f"{name} is {_short(value)}, not a number")
            return default
        out = float(value)
        if not math.isfinite(out):
            self.add(f"{name} is {out}, not a finite number")
            return default
        if positive and out <= 0:
            self.add(f"{name} is {out:g}, must be positive")
        if nonnegative and out < 0:
            self.add(f"{name} is {out:g}, must not be negative")
        return out

    def integer(self, value, name: str, default: int = -1) -> int:
        """``value`` as an int id (a JSON integer, not a string, bool or float)."""
        if isinstance(value, bool) or not isinstance(value, int):
            self.add(f"{name} is {_short(value)}, not an integer id")
            return default
        return int(value)

    def flag(self, value, name: str, default: bool = False) -> bool:
        if not isinstance(value, bool):
            self.add(f"{name} is {_short(value)}, not true or false")
            return default
        return value

    def text(self, value, name: str, default: str = "") -> str:
        if not isinstance(value, str):
            self.add(f"{name} is {_short(value)}, not a string")
            return default
        return value

    def array(self, value, shape: tuple, name: str) -> np.ndarray:
        """A float array of ``shape`` (``-1`` for any length, e.g. ``(-1, 3)``), all finite; on a
        problem a NaN array of a fitting shape."""
        fallback = np.full([1 if n == -1 else n for n in shape], np.nan)
        try:
            out = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            self.add(f"{name} is not a list of numbers of shape {_shape(shape)}")
            return fallback
        if out.ndim != len(shape) or any(n != -1 and n != m for n, m in zip(shape, out.shape)):
            self.add(f"{name} has shape {_shape(out.shape)}, expected {_shape(shape)}")
            return fallback
        if not np.all(np.isfinite(out)):
            bad = int(np.count_nonzero(~np.isfinite(out)))
            self.add(f"{name} holds {bad} value(s) that are NaN or infinite")
        return out

    def mapping(self, value, name: str) -> dict:
        if not isinstance(value, dict):
            self.add(f"{name} is {_short(value)}, not an object")
            return {}
        return value

    def listing(self, value, name: str) -> list:
        if not isinstance(value, list):
            self.add(f"{name} is {_short(value)}, not a list")
            return []
        return value

    @property
    def ok(self) -> bool:
        return not self.problems

    def raise_if_any(self) -> None:
        """Raise one one-line error listing every problem (the first :data:`SHOWN` spelled out)."""
        if not self.problems:
            return
        shown = "; ".join(self.problems[:SHOWN])
        more = f"; and {len(self.problems) - SHOWN} more" if len(self.problems) > SHOWN else ""
        count = "1 problem" if len(self.problems) == 1 else f"{len(self.problems)} problems"
        raise EggValueError(f"{self.where}: {count}: {shown}{more}; {self.fix}")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _shape(shape) -> str:
    return "(" + ", ".join("n" if n == -1 else str(n) for n in shape) + ")"
