"""Drawing primitives of the fabrication files (millimetres) and their polyline discretisation.

Three primitives cover every part: :class:`Circle` (holes), :class:`Slot` (obround notch slots,
two half circles joined by straight sides) and :class:`Poly` (outlines, labels, marks). DXF keeps
circles and slot arcs exact (CIRCLE, LWPOLYLINE with bulge = tan(angle/4) = 1 for a half circle);
machine vector jobs get polylines whose chord error is at most :data:`CHORD_TOL_MM`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: maximum distance between an arc and its polyline (mm)
CHORD_TOL_MM = 0.01
#: geometric tolerance for comparisons (mm)
EPS_MM = 1e-6


def _arc_steps(r: float, sweep: float) -> int:
    if r <= 0:
        return 1
    dtheta = 2.0 * math.acos(max(-1.0, 1.0 - CHORD_TOL_MM / r))
    return max(8, int(math.ceil(abs(sweep) / max(dtheta, 1e-3))))


@dataclass(frozen=True)
class Transform:
    """Rigid motion p -> R(theta) p + (tx, ty); ``theta`` in radians."""

    theta: float = 0.0
    tx: float = 0.0
    ty: float = 0.0

    def apply(self, pts: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.theta), math.sin(self.theta)
        pts = np.asarray(pts, float).reshape(-1, 2)
        return np.column_stack([c * pts[:, 0] - s * pts[:, 1] + self.tx, s * pts[:, 0] + c * pts[:, 1] + self.ty])


@dataclass(frozen=True)
class Circle:
    cx: float
    cy: float
    r: float

    def moved(self, t: Transform) -> "Circle":
        (x, y), = t.apply([[self.cx, self.cy]])
        return Circle(float(x), float(y), self.r)

    def polyline(self) -> np.ndarray:
        n = _arc_steps(self.r, 2 * math.pi)
        a = np.linspace(0.0, 2 * math.pi, n + 1)
        pts = np.column_stack([self.cx + self.r * np.cos(a), self.cy + self.r * np.sin(a)])
        pts[-1] = pts[0]
        return pts

    def bounds(self) -> tuple[float, float, float, float]:
        return (self.cx - self.r, self.cy - self.r, self.cx + self.r, self.cy + self.r)

    closed = True


@dataclass(frozen=True)
class Slot:
    """Obround of half-width ``r`` around the segment (x0, y0)-(x1, y1)."""

    x0: float
    y0: float
    x1: float
    y1: float
    r: float

    def moved(self, t: Transform) -> "Slot":
        (a, b), (c, d) = t.apply([[self.x0, self.y0], [self.x1, self.y1]])
        return Slot(float(a), float(b), float(c), float(d), self.r)

    @property
    def axis(self) -> float:
        return math.atan2(self.y1 - self.y0, self.x1 - self.x0)

    def bulge_vertices(self) -> list[tuple[float, float, float]]:
        """(x, y, bulge) of a closed LWPOLYLINE: side, half circle, side, half circle."""
        a = self.axis
        nx, ny = -math.sin(a) * self.r, math.cos(a) * self.r
        return [(self.x0 - nx, self.y0 - ny, 0.0), (self.x1 - nx, self.y1 - ny, 1.0),
                (self.x1 + nx, self.y1 + ny, 0.0), (self.x0 + nx, self.y0 + ny, 1.0)]

    def polyline(self) -> np.ndarray:
        a = self.axis
        n = _arc_steps(self.r, math.pi)
        t1 = np.linspace(a - math.pi / 2, a + math.pi / 2, n + 1)
        t0 = np.linspace(a + math.pi / 2, a + 3 * math.pi / 2, n + 1)
        arc1 = np.column_stack([self.x1 + self.r * np.cos(t1), self.y1 + self.r * np.sin(t1)])
        arc0 = np.column_stack([self.x0 + self.r * np.cos(t0), self.y0 + self.r * np.sin(t0)])
        pts = np.vstack([arc1, arc0, arc1[:1]])
        return pts

    def bounds(self) -> tuple[float, float, float, float]:
        xs, ys = (self.x0, self.x1), (self.y0, self.y1)
        return (min(xs) - self.r, min(ys) - self.r, max(xs) + self.r, max(ys) + self.r)

    closed = True


@dataclass(frozen=True)
class Poly:
    """A polyline; ``closed`` polylines do NOT repeat their first point here."""

    points: tuple
    closed: bool = True

    @staticmethod
    def of(pts, closed: bool = True) -> "Poly":
        arr = np.asarray(pts, float).reshape(-1, 2)
        if closed and len(arr) > 1 and np.allclose(arr[0], arr[-1]):
            arr = arr[:-1]
        return Poly(tuple(map(tuple, arr.tolist())), closed)

    def moved(self, t: Transform) -> "Poly":
        return Poly.of(t.apply(np.asarray(self.points)), self.closed)

    def polyline(self) -> np.ndarray:
        pts = np.asarray(self.points, float)
        return np.vstack([pts, pts[:1]]) if self.closed else pts

    def bounds(self) -> tuple[float, float, float, float]:
        pts = np.asarray(self.points, float)
        return (*pts.min(0), *pts.max(0))


@dataclass(frozen=True)
class Feature:
    """One path of a drawing on a layer (CUT, HOLES, ENGRAVE, MARKS) with what it belongs to."""

    layer: str
    shape: object
    meta: dict = field(default_factory=dict, hash=False, compare=False)

    def moved(self, t: Transform) -> "Feature":
        return Feature(self.layer, self.shape.moved(t), dict(self.meta))


def path_length(pts: np.ndarray) -> float:
    pts = np.asarray(pts, float)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
