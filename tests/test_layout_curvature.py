"""Curvature of surfaces as scanned (issue 12, item 2): the fitted estimate on sliver
triangulations and noisy meshes against closed forms, the noise level, the developable test."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from egg import curvature, examples, layout, surface
from egg.tolerances import tol


def _irregular(name, points=6000, seed=3):
    """Example ``name`` triangulated over random parameter points (many sliver triangles)."""
    ex = examples.get(name)
    u0, u1, v0, v1 = ex.domain
    rng = np.random.default_rng(seed)
    u, v = rng.uniform(u0, u1, points), rng.uniform(v0, v1, points)
    return surface.from_arrays(ex.shape(u, v), Delaunay(np.c_[u, v]).simplices)


def _noisy(name, sigma, resolution, seed=0):
    v, f = examples.mesh(name, resolution)
    clean = surface.from_arrays(v, f)
    rng = np.random.default_rng(seed)
    return surface.from_arrays(v + rng.normal(0, sigma, len(v))[:, None] * clean.vertex_normals, f)


def _interior(surf, margin):
    lo, hi = surf.vertices.min(axis=0), surf.vertices.max(axis=0)
    return np.all((surf.vertices[:, :2] > lo[:2] + margin) & (surf.vertices[:, :2] < hi[:2] - margin), axis=1)


def test_issue12_fitted_curvature_of_a_sphere_on_slivers():
    surf = _irregular("dome")  # unit sphere: K = 1, k1 = k2 = 1 (normals outward)
    inside = _interior(surf, 0.15)
    fit = curvature.fitted(surf, curvature.sample(inside, 400), 0.08)
    assert np.median(fit.K) == pytest.approx(1.0, rel=0.03)
    assert np.percentile(np.abs(fit.K - 1), 95) < 0.15
    defect = curvature.gaussian_curvature(surf)[fit.index]
    assert np.percentile(np.abs(defect - 1), 95) > np.percentile(np.abs(fit.K - 1), 95)


def test_issue12_fitted_curvature_of_the_saddle_centre():
    surf = _irregular("saddle")
    centre = np.array([surf.snap_to_vertex([0.0, 0.0, 0.0])])
    fit = curvature.fitted(surf, centre, 0.06)
    # z = (x^2 - y^2) / 2: k1 = 1, k2 = -1, K = -1 at the origin
    assert fit.K[0] == pytest.approx(-1.0, rel=0.05)
    assert fit.k1[0] == pytest.approx(1.0, rel=0.05) and fit.k2[0] == pytest.approx(-1.0, rel=0.05)


def test_issue12_noise_level_is_measured():
    surf = _noisy("cylinder", 2e-4, (161, 81))
    inside = _interior(surf, 0.1)
    fit = curvature.fitted(surf, curvature.sample(inside, 500), 0.04)
    # the residual of a 6-parameter fit to ~60 points of noise sigma is sigma sqrt(1 - 6/60)
    assert fit.noise == pytest.approx(2e-4, rel=0.15)


@pytest.mark.parametrize("sigma", [0.0, 2e-4])
def test_issue12_a_noisy_cylinder_is_developable_a_noisy_sphere_is_not(sigma):
    """A developable patch unrolls: at the alpha where the planar diagonal e_bar equals e, f_bar
    equals f too. Noise inflates a scanned cylinder's integrated |K| far above
    ``tol.developable_total_curvature`` but leaves that mismatch at the noise level; the sphere's
    is tens of millimetres."""
    for name, resolution, developable in (("cylinder", (161, 81), True), ("dome", (101, 101), False)):
        surf = _noisy(name, sigma, resolution)
        check = layout.check_patch(surf, list(examples.get(name).corners))
        inj = check.injectivity
        alpha, miss = check.criterion.development()
        assert check.developable == developable, (name, sigma, miss)
        assert inj.noise == pytest.approx(sigma, rel=0.2, abs=2e-5)
        if developable:
            assert miss < max(1e-6, 3 * sigma) and np.degrees(alpha) == pytest.approx(90, abs=0.5)
            assert (inj.total_abs_curvature > tol.developable_total_curvature) == (sigma > 0)
            assert "developable" in check.problem()
        else:
            assert miss > 0.01 and check.problem() is None
