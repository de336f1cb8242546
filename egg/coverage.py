"""Coverage diagnosis: where no shortest geodesic between opposite sides passes (SCF 2020,
Section 3.1 and Figure 4).

A surface point x lies on a shortest geodesic from A (start side) to B (end side) exactly when
d(A, x) + d(x, B) = d(A, B). With distance fields from sample points of both sides (the heat
method, one factorisation and one solve per sample, geometry-central), the *gap*
min over (A, B) of d(A, x) + d(x, B) - d(A, B) is ~0 where members can pass and grows over a
peak that shortest geodesics avoid. Two separate corridors of near-shortest paths between one
The second sign of non-uniqueness, two distinct near-equal shortest geodesics between one pair
of boundary points, comes from the distance maps, where a fan of shots folds over.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import distance_maps, mesh_arrays, polylines
from .geodesic_patch import GeodesicPatch
from .progress import Progress, report
from .surface import Surface
from .tolerances import tol


@dataclass
class Region:
    """A connected region the shortest geodesics of ``family`` do not cross: ``vertices``
    count, ``area`` (m^2), the point of largest gap."""

    vertices: int
    area: float
    worst: list
    gap: float
    family: int | None = None


@dataclass
class DoublePath:
    """Boundary points of ``family`` at arc lengths (u1, u2) joined by two near-equal shortest paths."""

    family: int
    u1: float
    u2: float


@dataclass
class Coverage:
    """Per-vertex ``gap`` (m, NaN outside the patch: the larger of the two families' gaps, as
    a grid needs the members of both), the ``uncovered`` mask (gap above ``threshold``), the
    connected ``regions`` of each family, ``double_paths``; ``uncovered_share`` of the patch
    area left by either family and ``family_shares`` left by each family alone."""

    gap: np.ndarray
    threshold: float
    uncovered: np.ndarray
    regions: list[Region] = field(default_factory=list)
    double_paths: list[DoublePath] = field(default_factory=list)
    uncovered_share: float = 0.0
    family_shares: tuple[float, float] = (0.0, 0.0)

    def messages(self, fix: str = "lay the patch out as modules whose boundaries meet there: --split auto") -> list[str]:
        """One line per uncovered region and one for the double paths; each region's line ends
        with ``fix``."""
        out = []
        for r in self.regions:
            x, y, z = r.worst
            out.append(f"no shortest geodesic of family {r.family} between its sides covers {r.area * 1e4:.0f} cm^2 around "
                       f"({x:.3f}, {y:.3f}, {z:.3f}) m (gap {1000 * r.gap:.0f} mm): {fix}")
        if self.double_paths:
            d = self.double_paths[0]
            out.append(f"{len(self.double_paths)} pairs of boundary points have two near-equal shortest geodesics "
                       f"(e.g. family {d.family} at u1 = {d.u1:.3f} m, u2 = {d.u2:.3f} m)")
        return out


def _components(mask: np.ndarray, edges: np.ndarray):
    idx = np.nonzero(mask)[0]
    if len(idx) == 0:
        return []
    local = -np.ones(len(mask), dtype=int)
    local[idx] = np.arange(len(idx))
    e = edges[mask[edges[:, 0]] & mask[edges[:, 1]]]
    labels = mesh_arrays.components(local[e[:, 0]], local[e[:, 1]], len(idx))
    return [idx[labels == k] for k in range(labels.max() + 1)]


def diagnose(surface: Surface, patch: GeodesicPatch, inside: np.ndarray, maps: dict, samples: int = 16,
             threshold: float = tol.coverage_gap_rel, progress: Progress | None = None) -> Coverage:
    """Coverage of the patch by shortest geodesics of both families.

    A vertex is uncovered when its gap exceeds ``threshold`` of the mean side length; regions
    smaller than 25 vertex areas are sampling noise and dropped. ``maps`` are the two distance
    maps (:func:`egg.distance_maps.surface_map`), whose folds give the double paths.
    """
    import potpourri3d as pp3d

    solver = pp3d.MeshHeatMethodDistanceSolver(surface.vertices, surface.faces)
    scale = float(patch.lengths.mean())
    edges = np.asarray(surface.mesh.edges_unique)
    vertex_area = np.zeros(len(surface.vertices))
    np.add.at(vertex_area, surface.faces.ravel(), np.repeat(np.asarray(surface.mesh.area_faces) / 3, 3))
    gaps = {}
    for family in (0, 1):
        frame = distance_maps.family_frame(surface, patch, family)
        va = [surface.snap_to_vertex(p) for p in polylines.point_at(frame.start, np.linspace(0, frame.start_length, samples))[0]]
        vb = [surface.snap_to_vertex(p) for p in polylines.point_at(frame.end, np.linspace(0, frame.end_length, samples))[0]]
        report(progress, f"coverage, family {family}", 0, 1)
        da = np.array([solver.compute_distance(v) for v in va])
        db = np.array([solver.compute_distance(v) for v in vb])
        report(progress, f"coverage, family {family}", 1, 1)
        excess = da[:, None, :] + db[None, :, :] - da[:, vb][:, :, None]
        gaps[family] = np.where(inside, np.maximum(excess.min(axis=(0, 1)), 0.0), np.nan)
    regions, shares, uncovered = [], [], np.zeros(len(surface.vertices), dtype=bool)
    inside_area = max(float(vertex_area[inside].sum()), 1e-300)
    for family, gap in gaps.items():
        with np.errstate(invalid="ignore"):
            mine = inside & (gap > threshold * scale)
        uncovered |= mine
        shares.append(float(vertex_area[mine].sum() / inside_area))
        for comp in _components(mine, edges):
            a = float(vertex_area[comp].sum())
            if a < 25 * np.median(vertex_area):
                continue
            k = comp[np.argmax(gap[comp])]
            regions.append(Region(len(comp), a, surface.vertices[k].tolist(), float(gap[k]), family))
    regions.sort(key=lambda r: -r.area)
    doubles = [DoublePath(fam, u1, u2) for fam, m in maps.items() for u1, u2 in m.doubles]
    share = float(vertex_area[uncovered].sum() / inside_area)
    return Coverage(np.fmax(gaps[0], gaps[1]), threshold * scale, uncovered, regions, doubles, share, tuple(shares))
