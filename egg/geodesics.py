"""Geodesics on the design surface, through geometry-central (potpourri3d).

- :func:`shortest_path`: the shortest geodesic between two mesh vertices (edge-flip solver,
  started from the Dijkstra path, so it is the global shortest path in practice; run on a band
  of faces around that path, :mod:`egg.geodesic_band`).
- :func:`shoot`: the straightest geodesic from a surface point in a tangent direction (the
  geodesic tracer, ~0.1 ms), cut where it first crosses a target curve. Shooting is how the
  distance maps and the exact members are computed (TOG 2020, Section 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geodesic_band, polylines
from .surface import Surface


def shortest_path(surface: Surface, v0: int, v1: int) -> np.ndarray:
    """The shortest geodesic from vertex ``v0`` to ``v1`` as a polyline ``(n, 3)``, metres.

    Always solved from the lower vertex id, so the path from v1 to v0 is exactly this one
    reversed (neighbouring modules share their common side point for point)."""
    a, b = sorted((int(v0), int(v1)))
    path = geodesic_band.shortest_path(surface, a, b)
    return path if a == int(v0) else path[::-1].copy()


@dataclass
class Shot:
    """A geodesic shot from ``origin``; ``hit`` is None when it missed the target curve.

    ``points`` runs from the origin to the crossing; ``length`` is its arc length (m);
    ``s_target`` the arc length of the crossing on the target curve.
    """

    points: np.ndarray
    length: float
    s_target: float | None


def shoot(surface: Surface, starts: list[tuple[int, np.ndarray]], directions: np.ndarray, distance: float,
          target: polylines.SidedCurve) -> list[Shot]:
    """Trace geodesics and cut each where it first crosses ``target`` (positive to negative side).

    ``starts`` are ``(face, bary)`` surface points, ``directions (k, 3)`` tangent directions,
    ``distance`` (m) the longest walk. One start may serve all directions.
    """
    if len(starts) == 1:
        starts = starts * len(directions)
    traces = []
    for (face, bary), d in zip(starts, np.asarray(directions, dtype=float)):
        d = d * (distance / np.linalg.norm(d))
        traces.append(np.asarray(surface.tracer.trace_geodesic_from_face(int(face), bary, d), dtype=float))
    shots = []
    for pts, hit in zip(traces, polylines.first_crossings(traces, target)):
        if hit is None:
            shots.append(Shot(pts, polylines.length(pts) if len(pts) > 1 else 0.0, None))
            continue
        i, t, s = hit
        path = polylines.truncate(pts, i - 1, pts[i - 1] + t * (pts[i] - pts[i - 1]))
        shots.append(Shot(path, polylines.length(path), s))
    return shots
