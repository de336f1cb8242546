"""Pointwise Gaussian curvature and the injectivity bound for unique shortest geodesics.

K at a vertex is the angle defect divided by the vertex (Voronoi) area (libigl). Shortest
geodesics are unique when every geodesic of the patch is shorter than pi / sqrt(K_max)
(SCF 2020, Eq. 1, after do Carmo 1992): a sufficient, not a necessary, condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .surface import Surface


def gaussian_curvature(surface: Surface) -> np.ndarray:
    """Pointwise Gaussian curvature ``(n,)`` in 1/m^2; NaN on the mesh boundary."""
    import igl

    defect = igl.gaussian_curvature(surface.vertices, surface.faces)
    mass = igl.massmatrix(surface.vertices, surface.faces, igl.MASSMATRIX_TYPE_VORONOI)
    k = defect / np.maximum(mass.diagonal(), 1e-300)
    boundary = np.unique(igl.boundary_facets(surface.faces)[0]) if _has_boundary(surface) else []
    k[np.asarray(boundary, dtype=int)] = np.nan
    return k


def _has_boundary(surface: Surface) -> bool:
    return not surface.mesh.is_watertight


@dataclass
class InjectivityCheck:
    """``k_max`` (1/m^2) at ``where`` (m); ``bound`` = pi/sqrt(K_max) (m, inf if K_max <= 0);
    ``longest`` the longest geodesic checked (m); ``unique`` whether longest < bound."""

    k_max: float
    where: list[float]
    bound: float
    longest: float
    unique: bool
    total_abs_curvature: float

    def message(self) -> str:
        if self.unique:
            return (f"shortest geodesics are unique: the longest geodesic ({self.longest:.3f} m) is shorter "
                    f"than pi/sqrt(K_max) = {self.bound:.3f} m")
        x, y, z = self.where
        return (f"shortest geodesics may be non-unique: K_max = {self.k_max:.3g} 1/m^2 at "
                f"({x:.3f}, {y:.3f}, {z:.3f}) m gives pi/sqrt(K_max) = {self.bound:.3f} m, shorter than the "
                f"longest geodesic ({self.longest:.3f} m); members near that point may leave gaps "
                f"(use smaller patches whose boundary runs over the peak, or smooth it)")


def injectivity(surface: Surface, inside: np.ndarray, longest: float, k: np.ndarray | None = None) -> InjectivityCheck:
    """Check the bound over the patch vertices ``inside`` (bool mask) for the ``longest`` geodesic."""
    import igl

    k = gaussian_curvature(surface) if k is None else k
    ks = np.where(inside & np.isfinite(k), k, np.nan)
    if not np.isfinite(ks).any():
        return InjectivityCheck(0.0, [0.0, 0.0, 0.0], np.inf, longest, True, 0.0)
    j = int(np.nanargmax(ks))
    k_max = float(ks[j])
    bound = np.pi / np.sqrt(k_max) if k_max > 0 else np.inf
    area = igl.massmatrix(surface.vertices, surface.faces, igl.MASSMATRIX_TYPE_VORONOI).diagonal()
    total = float(np.nansum(np.abs(ks) * area))
    return InjectivityCheck(k_max, surface.vertices[j].tolist(), float(bound), float(longest),
                            bool(longest < bound), total)
