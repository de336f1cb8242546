"""The surface patch: four corners and the four shortest geodesics between them.

Corner k to corner k+1 is side k (docs/formats.md). The sides must form a convex geodesic quad
(SCF 2020, Section 3.2): at every corner the turn from the outgoing side to the incoming side
has the same orientation and an interior angle below 180 degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geodesics, polylines
from .errors import InfeasiblePatchError, MeshError
from .surface import Surface
from .tolerances import tol


@dataclass
class GeodesicPatch:
    """The patch on the surface.

    ``corners (4, 3)`` metres (mesh vertices ``corner_vertices``); ``sides`` four polylines,
    side k from corner k to corner k+1; ``lengths (4,)`` their lengths (m); ``angles (4,)``
    interior angles at the corners (rad); ``orientation`` +1 when the corners run
    counter-clockwise seen from the side the surface normals point to, else -1.
    """

    corners: np.ndarray
    corner_vertices: np.ndarray
    sides: list[np.ndarray]
    lengths: np.ndarray
    angles: np.ndarray
    orientation: int

    def side_curve(self, surface: Surface, k: int) -> polylines.SidedCurve:
        """Side k as a curve whose positive side is the patch interior."""
        pts = self.sides[k]
        return polylines.sided_curve(pts, surface.nearest_vertex_normals(pts), sign=self.orientation)

    def boundary_loop(self) -> np.ndarray:
        """The closed boundary c0 -> c1 -> c2 -> c3 -> c0 as one polyline."""
        return np.vstack([s[:-1] for s in self.sides] + [self.sides[0][:1]])


def _direction(points: np.ndarray, normal: np.ndarray, reach: float) -> np.ndarray:
    """Unit tangent direction of a polyline leaving its first point, measured over ``reach``."""
    cum = polylines.arclength(points)
    far, _ = polylines.point_at(points, min(reach, cum[-1]), cum)
    d = far - points[0]
    d -= normal * (d @ normal)
    return d / np.linalg.norm(d)


def build(surface: Surface, corners) -> GeodesicPatch:
    """Snap the corners to the surface, join them by shortest geodesics and check the quad.

    ``corners`` are four 3D points (metres) or four vertex ids. Raises
    :class:`InfeasiblePatchError` naming the corner that is not convex, and :class:`MeshError`
    when the mesh is too coarse for the patch.
    """
    ids = corner_vertices(surface, corners)
    sides = [geodesics.shortest_path(surface, ids[k], ids[(k + 1) % 4]) for k in range(4)]
    lengths = np.array([polylines.length(s) for s in sides])
    fewest = min(len(s) - 1 for s in sides)
    if fewest < tol.min_edges_per_side:
        k = int(np.argmin([len(s) for s in sides]))
        raise MeshError(
            f"the mesh is too coarse for this patch: side {k} crosses only {fewest} mesh edges; "
            f"re-run with --refine {1000 * lengths.min() / 40:.0f}mm (or remesh finer)")
    normals = surface.vertex_normals[ids]
    reach = 0.05 * lengths.min()
    angles, turns = np.zeros(4), np.zeros(4)
    for k in range(4):
        out = _direction(sides[k], normals[k], reach)
        back = _direction(polylines.reverse(sides[k - 1]), normals[k], reach)
        turns[k] = np.arctan2(np.cross(out, back) @ normals[k], out @ back)
    if np.sum(turns > 0) == 2:  # two turns each way: the sides cross, the corners are out of order
        order = around(surface.vertices[ids], normals.mean(axis=0))
        raise InfeasiblePatchError(
            "the corners are not in order around the patch (its sides cross like a bow-tie); reorder them "
            f"as corners {' '.join(str(k) for k in order)} (give --corners in that order)")
    orientation = 1 if np.sum(turns > 0) > 2 else -1
    angles = np.abs(turns)
    for k in range(4):
        if np.sign(turns[k]) != orientation:
            raise InfeasiblePatchError(
                f"the geodesic quad is not convex at corner {k} (interior angle "
                f"{np.degrees(2 * np.pi - angles[k]):.0f} deg > 180 deg); move corner {k} outwards or pick other corners")
    patch = GeodesicPatch(surface.vertices[ids], ids, sides, lengths, angles, orientation)
    _check_simple(surface, patch)
    return patch


def corner_vertices(surface: Surface, corners) -> np.ndarray:
    """The mesh vertices ``(4,)`` of the corners: four 3D points (metres, snapped to the nearest
    vertex) or four vertex ids. Raises :class:`InfeasiblePatchError` where two are the same."""
    corners = list(corners)
    if len(corners) != 4:
        raise InfeasiblePatchError(f"a patch needs exactly 4 corners, got {len(corners)}; give four X,Y,Z points")
    ids = np.array([int(c) if np.ndim(c) == 0 else surface.snap_to_vertex(c) for c in corners])
    if len(set(ids.tolist())) < 4:
        a, b = next((i, j) for i in range(4) for j in range(i + 1, 4) if ids[i] == ids[j])
        raise InfeasiblePatchError(f"corners {a} and {b} snap to the same mesh vertex {ids[a]}: check --units (the corners "
                                   "are read in the surface file's units), pick corners further apart, or refine the "
                                   "mesh (--refine)")
    return ids


def around(points: np.ndarray, normal: np.ndarray) -> list[int]:
    """Indices of ``points (4, 3)`` in order around their centre, seen along ``normal``,
    starting from point 0 (the order that makes a bow-tie a quad)."""
    n = normal / np.linalg.norm(normal)
    rel = points - points.mean(axis=0)
    rel -= np.outer(rel @ n, n)
    x = rel[0] / np.linalg.norm(rel[0])
    y = np.cross(n, x)
    turn = np.mod(np.arctan2(rel @ y, rel @ x), 2 * np.pi)
    turn[0] = 0.0  # rounding may put point 0 just below 2 pi
    return [int(k) for k in np.argsort(turn, kind="stable")]


def _check_simple(surface: Surface, patch: GeodesicPatch) -> None:
    """Opposite sides must not cross (a self-intersecting quad is not a patch)."""
    for a, b in ((0, 2), (1, 3)):
        curve = polylines.sided_curve(patch.sides[b], surface.nearest_vertex_normals(patch.sides[b]))
        flipped = polylines.sided_curve(patch.sides[b], surface.nearest_vertex_normals(patch.sides[b]), sign=-1)
        if polylines.first_crossings([patch.sides[a]], curve)[0] or polylines.first_crossings([patch.sides[a]], flipped)[0]:
            order = around(patch.corners, surface.vertex_normals[patch.corner_vertices].mean(axis=0))
            raise InfeasiblePatchError(f"sides {a} and {b} of the patch cross each other; reorder the corners around "
                                       f"the patch as corners {' '.join(str(k) for k in order)}")
