"""Supports (anchors): boundary connections near extrema of curvature, and the corners.

Each support is a point plus the tangent plane there, given by its unit normal (SCF 2020,
Section 3.2: "supports are placed at connections on the boundary curves close to their extrema
of curvature"). The curvature of a boundary member is that of its geodesic, i.e. the surface's
normal curvature along it, fitted over the radius of the surface's curvature fits
(:func:`egg.curvature.fit_radius`) so that scanning noise does not pick the support.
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


def curvature_along(points: np.ndarray, s: np.ndarray, normals: np.ndarray, radius: float,
                    samples: int = 16) -> np.ndarray:
    """Normal curvature |kappa_n| (1/m) of a polyline on the surface at arc lengths ``s (k,)``:
    a parabola p(t) = c0 + c1 t + c2 t^2 / 2 fitted by least squares to ``2 samples + 1``
    points within ``radius`` (m, the surface's curvature fit radius) of each position, its
    curvature vector c2 taken along the surface ``normals (k, 3)`` there. On a geodesic this is
    the whole curvature; the projection drops the sideways zigzag a traced polyline picks up
    from the mesh, and the fit over the radius averages out the mesh's noise (rather than
    second differences of neighbouring points)."""
    cum = polylines.arclength(points)
    t = np.linspace(-radius, radius, 2 * samples + 1)
    at = np.asarray(s, dtype=float)[:, None] + t[None, :]
    on = (at >= 0) & (at <= cum[-1])
    p, _ = polylines.point_at(points, at, cum)
    basis = np.stack([np.ones_like(t), t, t * t / 2], axis=-1)
    A = basis[None] * on[..., None]
    normal = np.einsum("kmi,kmj->kij", A, A) + 1e-30 * np.eye(3)
    coef = np.linalg.solve(normal, np.einsum("kmi,kmd->kid", A, p * on[..., None]))
    return np.abs(np.einsum("kd,kd->k", coef[:, 2], normals))


def default_supports(members: dict[int, Member], connections: list[Connection], surface: Surface, radius: float,
                     share: float = 0.5) -> list[int]:
    """Connection ids: the four corners plus, on each boundary member, the connection at its
    strongest local maximum of normal curvature (:func:`curvature_along`, fitted over
    ``radius``, m) if that reaches ``share`` of the largest one."""
    chosen = {c.id for c in connections if members[c.g].boundary and members[c.h].boundary}
    best = []
    for m in members.values():
        if not m.boundary:
            continue
        on = sorted((c.s[0] if c.g == m.id else c.s[1], c.id) for c in connections if m.id in (c.g, c.h))
        s = np.array([x for x, _ in on])
        kappa = curvature_along(m.surface, s, surface.normals_at(polylines.point_at(m.surface, s)[0]), radius)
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
