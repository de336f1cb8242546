"""Supports (anchors): boundary connections near extrema of curvature, and the corners.

Each support is a point plus the tangent plane there, given by its unit normal (SCF 2020,
Section 3.2: "supports are placed at connections on the boundary curves close to their extrema
of curvature"). The curvature of a boundary member is that of its geodesic, i.e. the surface's
normal curvature along it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import polylines
from .connections import Connection
from .errors import EggValueError
from .members import Member
from .surface import Surface


@dataclass
class Support:
    connection: int
    point: np.ndarray
    normal: np.ndarray


def curvature_along(points: np.ndarray, s: np.ndarray, samples: int = 200) -> np.ndarray:
    """Curvature kappa (1/m) of a polyline at arc lengths ``s``, smoothed over 5% of its length."""
    cum = polylines.arclength(points)
    grid = np.linspace(0, cum[-1], samples)
    p, _ = polylines.point_at(points, grid, cum)
    h = grid[1] - grid[0]
    second = (p[2:] - 2 * p[1:-1] + p[:-2]) / h**2
    kappa = np.linalg.norm(second, axis=1)
    window = max(3, samples // 20) | 1
    kappa = np.convolve(np.pad(kappa, window // 2, mode="edge"), np.ones(window) / window, mode="valid")
    return np.interp(s, grid[1:-1], kappa)


def default_supports(members: dict[int, Member], connections: list[Connection], share: float = 0.5) -> list[int]:
    """Connection ids: the four corners plus, on each boundary member, the connection at its
    strongest local maximum of curvature if that reaches ``share`` of the largest one."""
    chosen = {c.id for c in connections if members[c.g].boundary and members[c.h].boundary}
    best = []
    for m in members.values():
        if not m.boundary:
            continue
        on = sorted((c.s[0] if c.g == m.id else c.s[1], c.id) for c in connections if m.id in (c.g, c.h))
        kappa = curvature_along(m.surface, np.array([s for s, _ in on]))
        peaks = [k for k in range(1, len(on) - 1) if kappa[k] >= kappa[k - 1] and kappa[k] >= kappa[k + 1]]
        if peaks:
            k = max(peaks, key=lambda k: kappa[k])
            best.append((kappa[k], on[k][1]))
    if best:
        top = max(k for k, _ in best)
        chosen |= {cid for k, cid in best if k >= share * top}
    return sorted(chosen)


def supports(surface: Surface, connections: list[Connection], ids: list[int]) -> list[Support]:
    by_id = {c.id: c for c in connections}
    unknown = [i for i in ids if i not in by_id]
    if unknown:
        raise EggValueError(f"no connection with id {unknown[0]} for a support; ids run from 0 to {len(connections) - 1}")
    points = np.array([by_id[i].point for i in ids]).reshape(-1, 3)
    normals = surface.normals_at(points) if len(ids) else np.zeros((0, 3))
    return [Support(i, p, n) for i, p, n in zip(ids, points, normals)]
