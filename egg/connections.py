"""Connections: where every member of family 0 crosses every member of family 1, once, on the
surface and in the plane, with the arc-length position on both members in both states.

A connection on a boundary member lies at the other member's end, so its positions are the
boundary coordinates themselves, equal on surface and plane (condition (ii)). Inner crossings
are found on the surface polylines (sign change of the in-surface offset) and in the plane by
intersecting the straight segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import polylines
from .errors import InfeasiblePatchError
from .members import Member
from .surface import Surface


@dataclass
class Connection:
    """Crossing of members ``g`` (family 0) and ``h`` (family 1). ``point`` (m) on the surface,
    ``point_plane`` (m) in the plane; ``s``/``s_plane`` = (s_g, s_h) arc lengths from the
    members' starts (m)."""

    id: int
    g: int
    h: int
    point: np.ndarray
    point_plane: np.ndarray
    s: tuple[float, float]
    s_plane: tuple[float, float]
    boundary: bool


def _on_boundary(g: Member, h: Member, last_g: bool, last_h: bool):
    """Positions of a connection that involves a boundary member B: it sits at the start of the
    other member A (B is a family's first member) or at its end (B is the last), and on B at
    A's boundary coordinate u1 or u2, the same on surface and plane (condition (ii))."""
    a, last_b, a_is_g = (g, last_h, True) if h.boundary else (h, last_g, False)
    end = -1 if last_b else 0
    s_a = a.length if last_b else 0.0
    s_a_plane = a.plane_length if last_b else 0.0
    s_b = a.u2 if last_b else a.u1
    s, s_plane = ((s_a, s_b), (s_a_plane, s_b)) if a_is_g else ((s_b, s_a), (s_b, s_a_plane))
    return a.surface[end], a.plane[end], s, s_plane


def _plane_crossing(a: np.ndarray, b: np.ndarray):
    """Intersection of planar segments a (2, 2) and b (2, 2): (point, t_a, t_b)."""
    da, db = a[1] - a[0], b[1] - b[0]
    m = np.array([da, -db]).T
    t = np.linalg.solve(m, b[0] - a[0])
    return a[0] + t[0] * da, float(t[0]), float(t[1])


def connect(surface: Surface, family0: list[Member], family1: list[Member]) -> list[Connection]:
    """All n_g x n_h connections, ids in row-major order (g first)."""
    n0, n1 = len(family0), len(family1)
    crossing = {}
    inner_g = [g for g in family0 if not g.boundary]
    for h in family1:
        if h.boundary:
            continue
        curve = polylines.sided_curve(h.surface, surface.nearest_vertex_normals(h.surface))
        for g, hit in zip(inner_g, polylines.first_crossings([g.surface for g in inner_g], curve)):
            crossing[g.id, h.id] = hit
    result = []
    for i, g in enumerate(family0):
        for j, h in enumerate(family1):
            cid = i * n1 + j
            if g.boundary or h.boundary:
                point, point_plane, s, s_plane = _on_boundary(g, h, i == n0 - 1, j == n1 - 1)
                result.append(Connection(cid, g.id, h.id, np.asarray(point), np.asarray(point_plane),
                                         s, s_plane, True))
                continue
            hit = crossing.get((g.id, h.id))
            if hit is None:
                raise InfeasiblePatchError(
                    f"members {g.id} and {h.id} do not cross on the surface; the grid topology is broken, "
                    "which means non-unique shortest geodesics: split the patch or choose another alpha")
            k, t, s_h = hit
            point = g.surface[k - 1] + t * (g.surface[k] - g.surface[k - 1])
            s_g = polylines.arclength(g.surface)[k - 1] + t * np.linalg.norm(g.surface[k] - g.surface[k - 1])
            pp, ta, tb = _plane_crossing(g.plane, h.plane)
            if not (0 < ta < 1 and 0 < tb < 1):
                raise InfeasiblePatchError(
                    f"members {g.id} and {h.id} do not cross in the plane; choose another alpha inside the domain")
            result.append(Connection(cid, g.id, h.id, point, pp, (float(s_g), float(s_h)),
                                     (ta * g.plane_length, tb * h.plane_length), False))
    _check_order(result, family0, family1)
    return result


def _check_order(connections: list[Connection], family0: list[Member], family1: list[Member]) -> None:
    """Along every member the connections come in the same order on surface and plane."""
    for k, family in enumerate((family0, family1)):
        for m in family:
            mine = [c for c in connections if (c.g, c.h)[k] == m.id]
            for state, key in (("surface", "s"), ("plane", "s_plane")):
                if np.any(np.diff([getattr(c, key)[k] for c in mine]) <= 0):
                    raise InfeasiblePatchError(
                        f"connections along member {m.id} are out of order on the {state}; members cross "
                        "twice: choose another alpha or split the patch")
