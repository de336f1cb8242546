"""Gaussian curvature and the injectivity bound for unique shortest geodesics.

Two estimates of K:

- :func:`gaussian_curvature`, the angle defect divided by the vertex (Voronoi) area (libigl):
  exact in the limit on clean, regular meshes, but sliver triangles and scanning noise inflate
  it by orders of magnitude;
- :func:`fitted`, a local quadric z = a x^2 + b x y + c y^2 + d x + e y + f fitted by least
  squares to the vertices within a ball of radius r around sample points (the quadric fitting
  of Panozzo et al. 2010, which libigl's ``principal_curvature`` implements; here on a sample of
  the patch, vectorised, with r tied to the patch size). It gives K, the principal curvatures,
  the RMS residual of the fit, the standard deviation of K that this noise causes (from the
  covariance of the fitted coefficients), and the mesh's noise level: the spread of the heights
  about a cubic fitted over the same ball, which the shape's misfit hardly reaches.

Shortest geodesics are unique when every geodesic of the patch is shorter than pi / sqrt(K_max)
(SCF 2020, Eq. 1, after do Carmo 1992): a sufficient, not a necessary, condition. K_max and the
developable test use the fitted estimate.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from . import mesh_arrays
from .surface import Surface
from .tolerances import tol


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
class FittedCurvature:
    """Quadric fits at sample vertices ``index (k,)``: principal curvatures ``k1 >= k2`` (1/m),
    ``K = k1 k2`` and its standard deviation ``K_sigma`` from the fit's noise (1/m^2),
    ``residual`` RMS distance of the neighbours from the quadric (m), all ``(k,)``; ``radius``
    of the fitting ball (m)."""

    index: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    K: np.ndarray
    K_sigma: np.ndarray
    residual: np.ndarray
    radius: float
    #: ``(k,)`` standard deviation (m) of the neighbours about a cubic fit (NaN: too few)
    cubic_sigma: np.ndarray | None = None

    @property
    def noise(self) -> float:
        """The mesh's noise level (m): the median standard deviation about cubic fits over the
        same balls (the quadric's residual also holds the shape's misfit: 49 um on a clean
        10 mm grid of the pavilion, where the cubic's is 3 um); where there are too few
        neighbours for cubics, the median RMS residual of the quadric fits."""
        if self.cubic_sigma is not None and np.any(np.isfinite(self.cubic_sigma)):
            return float(np.nanmedian(self.cubic_sigma))
        return float(np.median(self.residual)) if len(self.residual) else 0.0


def fit_radius(surface: Surface, size: float) -> float:
    """Radius (m) of the quadric fits for a patch of mean side length ``size`` (m):
    ``tol.curvature_fit_rel`` of it, and at least ``tol.curvature_fit_edges`` mean edges."""
    return max(tol.curvature_fit_rel * size, tol.curvature_fit_edges * surface.mean_edge_length)


def fitted(surface: Surface, index: np.ndarray, radius: float, neighbours: int = 64) -> FittedCurvature:
    """Fit a quadric height function around each vertex of ``index`` to the vertices within
    ``radius`` (m; at most ``neighbours`` of them, spread over the ball), in the frame of the
    vertex normal, and take its curvature at the vertex (the first and second fundamental
    forms of the graph; do Carmo 1976, Section 3.3). All fits are solved together through
    their normal equations."""
    index = np.asarray(index, dtype=int)
    v, normals = surface.vertices, surface.vertex_normals
    near, used = _spread(surface.vertex_tree.query_ball_point(v[index], radius), neighbours)
    n = normals[index] / np.linalg.norm(normals[index], axis=1, keepdims=True)
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(n, e1)
    rel = v[near] - v[index][:, None]
    x, y, z = (np.einsum("mkj,mj->mk", rel, e) for e in (e1, e2, n))
    A = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=-1) * used[..., None]
    z = z * used
    count = used.sum(axis=1)
    normal_matrix = np.swapaxes(A, 1, 2) @ A  # (k, 6, 6); matmul, as einsum would loop
    ok = (count >= 12) & (np.linalg.cond(normal_matrix) < 1e12)
    A, z, normal_matrix, count = A[ok], z[ok], normal_matrix[ok], count[ok]
    inverse = np.linalg.inv(normal_matrix)
    coef = (inverse @ (np.swapaxes(A, 1, 2) @ z[..., None]))[..., 0]
    res = z - (A @ coef[..., None])[..., 0]
    sigma2 = np.einsum("mk,mk->m", res, res) / np.maximum(count - 6, 1)
    a, b, c, d, e = coef[:, :5].T
    w = 1 + d * d + e * e
    # shape operator I^-1 II of the graph at the vertex
    first = np.stack([np.stack([1 + d * d, d * e], -1), np.stack([d * e, 1 + e * e], -1)], -2)
    second = np.stack([np.stack([2 * a, b], -1), np.stack([b, 2 * c], -1)], -2) / np.sqrt(w)[:, None, None]
    k = np.sort(np.linalg.eigvals(np.linalg.solve(first, second)).real, axis=1)[:, ::-1]
    grad = np.stack([4 * c, -2 * b, 4 * a], -1) / (w * w)[:, None]  # dK / d(a, b, c)
    var = sigma2 * np.einsum("mi,mij,mj->m", grad, inverse[:, :3, :3], grad)
    rms = np.sqrt(np.einsum("mk,mk->m", res, res) / count)
    return FittedCurvature(index[ok], k[:, 0], k[:, 1], k[:, 0] * k[:, 1], np.sqrt(np.maximum(var, 0.0)), rms,
                           float(radius), _cubic_sigma(x[ok] / radius, y[ok] / radius, z, used[ok]))


def _cubic_sigma(x: np.ndarray, y: np.ndarray, z: np.ndarray, used: np.ndarray) -> np.ndarray:
    """Standard deviation (m) of the heights ``z (m, k)`` about a cubic height function of the
    in-plane coordinates ``x, y`` (scaled to the ball), with the fit's 10 degrees of freedom
    taken off: the mesh's noise. The shape's own misfit falls with a higher power of the radius
    than for the quadric, while white noise does not fall; NaN where fewer than 16 neighbours."""
    A = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y, x**3, x * x * y, x * y * y, y**3], axis=-1)
    A = A * used[..., None]
    count = used.sum(axis=1)
    normal_matrix = np.swapaxes(A, 1, 2) @ A
    good = (count >= 16) & (np.linalg.cond(normal_matrix) < 1e12)
    sigma = np.full(len(z), np.nan)
    coef = np.linalg.solve(normal_matrix[good], np.swapaxes(A[good], 1, 2) @ z[good][..., None])[..., 0]
    res = z[good] - (A[good] @ coef[..., None])[..., 0]
    sigma[good] = np.sqrt(np.einsum("mk,mk->m", res, res) / (count[good] - 10))
    return sigma


def _spread(balls, neighbours: int) -> tuple[np.ndarray, np.ndarray]:
    """``(near (k, neighbours) int, used (k, neighbours) bool)``: the vertex ids of each ball (a
    list of ids), all of them when there are at most ``neighbours``, else ``neighbours`` of them
    spread evenly over the list (at ``np.linspace(0, len - 1, neighbours)``, truncated)."""
    sizes = np.array([len(b) for b in balls], dtype=int)
    flat = np.fromiter(itertools.chain.from_iterable(balls), dtype=int, count=int(sizes.sum()))
    cols = np.arange(neighbours)
    spread = cols[None, :] * ((sizes - 1) / max(neighbours - 1, 1))[:, None]  # np.linspace's own arithmetic
    if neighbours > 1:
        spread[:, -1] = sizes - 1
    pos = np.where((sizes > neighbours)[:, None], spread.astype(int), cols[None, :])
    used = cols[None, :] < np.minimum(sizes, neighbours)[:, None]
    first = np.cumsum(sizes) - sizes
    near = np.where(used, flat[np.minimum(first[:, None] + pos, max(len(flat) - 1, 0))] if len(flat) else 0, 0)
    return near, used


def sample(inside: np.ndarray, count: int) -> np.ndarray:
    """At most ``count`` vertex indices spread evenly over the vertices ``inside`` (bool mask)."""
    idx = np.nonzero(inside)[0]
    return idx if len(idx) <= count else idx[np.linspace(0, len(idx) - 1, count).astype(int)]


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
    #: the part of ``total_abs_curvature`` (rad) the mesh's noise alone would give
    noise_curvature: float = 0.0
    #: the mesh's noise level (m, the spread about cubic fits: :attr:`FittedCurvature.noise`) and the fits' radius (m)
    noise: float = 0.0
    fit_radius: float = 0.0

    def with_longest(self, longest: float) -> "InjectivityCheck":
        """The same check for the ``longest`` geodesic (m)."""
        return dataclasses.replace(self, longest=float(longest), unique=bool(longest < self.bound))

    def message(self) -> str:
        if self.unique:
            return (f"shortest geodesics are unique: the longest geodesic ({self.longest:.3f} m) is shorter "
                    f"than pi/sqrt(K_max) = {self.bound:.3f} m")
        x, y, z = self.where
        return (f"shortest geodesics may be non-unique: K_max = {self.k_max:.3g} 1/m^2 at "
                f"({x:.3f}, {y:.3f}, {z:.3f}) m gives pi/sqrt(K_max) = {self.bound:.3f} m, shorter than the "
                f"longest geodesic ({self.longest:.3f} m); members near that point may leave gaps "
                f"(use smaller patches whose boundary runs over the peak, or smooth it)")


def injectivity(surface: Surface, inside: np.ndarray, longest: float, size: float,
                 samples: int | None = None) -> InjectivityCheck:
    """Check the bound over the patch vertices ``inside`` (bool mask) for the ``longest``
    geodesic (m), with K fitted (:func:`fitted`) at up to ``samples`` vertices over a ball tied
    to the patch's mean side length ``size`` (m). The integral of |K| over the patch is the
    mean over the samples times the patch area; the noise's part of it is the same integral of
    sqrt(2/pi) K_sigma (the mean of |K| when K is pure noise)."""
    idx = sample(inside, tol.curvature_samples if samples is None else samples)
    if len(idx) == 0:
        return InjectivityCheck(0.0, [0.0, 0.0, 0.0], np.inf, longest, True, 0.0)
    fit = fitted(surface, idx, fit_radius(surface, size))
    if len(fit.index) == 0:
        return InjectivityCheck(0.0, [0.0, 0.0, 0.0], np.inf, longest, True, 0.0, fit_radius=fit.radius)
    j = int(np.argmax(fit.K))
    k_max = float(fit.K[j])
    bound = np.pi / np.sqrt(k_max) if k_max > 0 else np.inf
    face_area = mesh_arrays.face_areas(surface.vertices, surface.faces)
    area = float(face_area[inside[surface.faces].all(axis=1)].sum())
    total = float(np.mean(np.abs(fit.K)) * area)
    noise = float(np.sqrt(2 / np.pi) * np.mean(fit.K_sigma) * area)
    return InjectivityCheck(k_max, surface.vertices[fit.index[j]].tolist(), float(bound), float(longest),
                            bool(longest < bound), total, noise, fit.noise, fit.radius)
