"""Feasibility of a patch: the diagonal criterion (e - e_bar)(f - f_bar) < 0 (TOG 2020;
SCF 2020, Section 2.2).

e and f are the surface geodesic diagonals (corner 0 to 2 and corner 1 to 3), e_bar and f_bar
the diagonals of the planar quad, which depend on alpha. The criterion is necessary for the
cladding functions to join the corners of the distance-map domains. A developable patch makes
both factors vanish together at its development angle: no layout exists, and we say so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geodesics, planar_patch, polylines
from .geodesic_patch import GeodesicPatch
from .surface import Surface
from .tolerances import tol


@dataclass
class DiagonalCriterion:
    """``e``, ``f`` surface diagonals (m); ``alphas`` (rad) with ``e_bar``, ``f_bar`` and the
    criterion ``value = (e - e_bar)(f - f_bar)`` (m^2, NaN where the planar quad does not exist)."""

    e: float
    f: float
    alphas: np.ndarray
    e_bar: np.ndarray
    f_bar: np.ndarray
    #: the patch's side lengths (m), for the planar quad between the samples
    lengths: np.ndarray

    @property
    def value(self) -> np.ndarray:
        return (self.e - self.e_bar) * (self.f - self.f_bar)

    @property
    def holds(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return self.value < 0

    def development(self) -> tuple[float, float]:
        """How near the patch comes to unrolling flat: the alpha (rad) where the planar quad's
        diagonal e_bar equals e, and |f - f_bar| there (m). A developable patch unrolls with both
        diagonals matched, so the second is 0 up to the mesh's noise; on a doubly curved patch it
        is tens of millimetres per metre (the pavilion: 71 mm, the saddle 51 mm). Where no quad
        of these sides matches e, the alpha of the smallest |e - e_bar| and inf."""
        d = self.e - self.e_bar
        cross = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0)[0]
        if not len(cross):
            return float(self.alphas[np.nanargmin(np.abs(d))]), float("inf")
        from scipy.optimize import brentq

        def bar(a):
            return planar_patch.diagonals(planar_patch.corners(self.lengths, np.array([a])))

        k = int(cross[0])
        a = brentq(lambda a: self.e - bar(a)[0][0], self.alphas[k], self.alphas[k + 1], xtol=1e-12)
        return float(a), float(abs(self.f - bar(a)[1][0]))

    def is_developable(self, total_abs_curvature: float, noise: float = 0.0) -> bool:
        """A patch that unrolls flat makes the criterion degenerate. Flat: its integrated |K|
        (rad) is below ``tol.developable_total_curvature``, or its quad unrolls with both
        diagonals matched (:meth:`development`) within ``tol.developable_noise_factor`` times the
        mesh's ``noise`` (m), so a scanned cylinder is still a cylinder (the noise inflates its
        integrated |K| but not the mismatch of its diagonals: 0.2 mm with 0.2 mm of noise)."""
        return (total_abs_curvature < tol.developable_total_curvature
                or self.development()[1] < tol.developable_noise_factor * noise)


def surface_diagonals(surface: Surface, corner_vertices) -> tuple[np.ndarray, np.ndarray]:
    """Shortest geodesics from corner 0 to 2 (e) and from corner 1 to 3 (f), given the corners'
    mesh vertices (a patch's ``corner_vertices``)."""
    v = corner_vertices
    return geodesics.shortest_path(surface, v[0], v[2]), geodesics.shortest_path(surface, v[1], v[3])


def criterion(patch: GeodesicPatch, e: float, f: float, alphas: np.ndarray) -> DiagonalCriterion:
    quads = planar_patch.corners(patch.lengths, alphas)
    e_bar, f_bar = planar_patch.diagonals(quads)
    return DiagonalCriterion(float(e), float(f), np.asarray(alphas), e_bar, f_bar, np.asarray(patch.lengths, float))


def diagonal_lengths(surface: Surface, corner_vertices) -> tuple[float, float, list[np.ndarray]]:
    """The surface diagonals' lengths e and f (m) and the diagonals (:func:`surface_diagonals`)."""
    paths = surface_diagonals(surface, corner_vertices)
    return polylines.length(paths[0]), polylines.length(paths[1]), list(paths)
