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

    @property
    def value(self) -> np.ndarray:
        return (self.e - self.e_bar) * (self.f - self.f_bar)

    @property
    def holds(self) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return self.value < 0

    def development_angle(self) -> float:
        """The alpha where |e - e_bar| + |f - f_bar| is smallest (rad)."""
        miss = np.abs(self.e - self.e_bar) + np.abs(self.f - self.f_bar)
        return float(self.alphas[np.nanargmin(miss)])

    def is_developable(self, total_abs_curvature: float, noise_curvature: float = 0.0) -> bool:
        """A patch whose integrated |K| (rad) is negligible unrolls flat: the criterion
        degenerates. Negligible: below ``tol.developable_total_curvature``, or on a noisy mesh
        below ``tol.developable_noise_factor`` times the part the noise alone gives
        (``noise_curvature``, rad), so a scanned cylinder is still a cylinder."""
        return total_abs_curvature < max(tol.developable_total_curvature,
                                         tol.developable_noise_factor * noise_curvature)


def surface_diagonals(surface: Surface, patch: GeodesicPatch) -> tuple[np.ndarray, np.ndarray]:
    """Shortest geodesics from corner 0 to 2 (e) and from corner 1 to 3 (f)."""
    v = patch.corner_vertices
    return geodesics.shortest_path(surface, v[0], v[2]), geodesics.shortest_path(surface, v[1], v[3])


def criterion(patch: GeodesicPatch, e: float, f: float, alphas: np.ndarray) -> DiagonalCriterion:
    quads = planar_patch.corners(patch.lengths, alphas)
    e_bar, f_bar = planar_patch.diagonals(quads)
    return DiagonalCriterion(float(e), float(f), np.asarray(alphas), e_bar, f_bar)


def diagonal_lengths(surface: Surface, patch: GeodesicPatch) -> tuple[float, float, list[np.ndarray]]:
    paths = surface_diagonals(surface, patch)
    return polylines.length(paths[0]), polylines.length(paths[1]), list(paths)
