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
from .tolerances import tol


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

    The tracer's cost grows with the distance walked, so each shot is first traced only
    ``tol.shot_first_reach`` times as far as the farthest corner of the target's bounding box
    from its start, and again to ``distance`` only if it walked all of that without crossing the
    target: a longer trace begins with the shorter one, so the crossing found is the same.
    """
    if len(starts) == 1:
        starts = starts * len(directions)
    directions = np.asarray(directions, dtype=float)
    if len(directions) == 0:
        return []
    faces = np.array([int(f) for f, _ in starts])
    bary = np.array([b for _, b in starts], dtype=float)
    points = np.einsum("kj,kjd->kd", bary, surface.vertices[surface.faces[faces]])
    box = np.array([target.points.min(axis=0), target.points.max(axis=0)])
    corners = np.stack(np.meshgrid(*box.T, indexing="ij"), axis=-1).reshape(-1, 3)
    farthest = np.linalg.norm(points[:, None, :] - corners[None], axis=2).max(axis=1)
    first = np.minimum(distance, tol.shot_first_reach * farthest)
    traces = _trace(surface, faces, bary, directions, first)
    hits = polylines.first_crossings(traces, target)
    again = [k for k, (pts, hit) in enumerate(zip(traces, hits))
             if hit is None and first[k] < distance and polylines.length(pts) >= (1 - 1e-6) * first[k]]
    if again:
        longer = _trace(surface, faces[again], bary[again], directions[again], np.full(len(again), distance))
        for k, pts, hit in zip(again, longer, polylines.first_crossings(longer, target)):
            traces[k], hits[k] = pts, hit
    shots = []
    for pts, hit in zip(traces, hits):
        if hit is None:
            shots.append(Shot(pts, polylines.length(pts) if len(pts) > 1 else 0.0, None))
            continue
        i, t, s = hit
        path = polylines.truncate(pts, i - 1, pts[i - 1] + t * (pts[i] - pts[i - 1]))
        shots.append(Shot(path, polylines.length(path), s))
    return shots


def _trace(surface: Surface, faces: np.ndarray, bary: np.ndarray, directions: np.ndarray, walk: np.ndarray):
    """The tracer's polylines from ``faces``/``bary`` along ``directions``, each ``walk`` (m) long
    (the directions are projected into their start faces' planes first, as the tracer would,
    so that it walks all of ``walk``)."""
    tracer = surface.tracer
    tri = surface.vertices[surface.faces[faces]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    flat = directions - normal * np.einsum("ij,ij->i", directions, normal)[:, None]
    scaled = flat * (walk / np.linalg.norm(flat, axis=1))[:, None]
    return [np.asarray(tracer.trace_geodesic_from_face(int(f), b, d), dtype=float)
            for f, b, d in zip(faces, bary, scaled)]
