"""Gaussian curvature against its closed form, and the coverage diagnosis on a central peak."""

import numpy as np
import pytest
from conftest import example_surface

from egg import coverage, curvature, layout


def test_gaussian_curvature_of_the_peak_and_the_saddle():
    surf, _ = example_surface("peak", (141, 141))
    k = curvature.gaussian_curvature(surf)
    top = surf.snap_to_vertex([0, 0, 0.15])
    # z = h exp(-r^2 / 2 s^2): K at the top = (h / s^2)^2
    assert k[top] == pytest.approx((0.15 / 0.1**2) ** 2, rel=0.03)
    saddle, _ = example_surface("saddle", (101, 101))
    ks = curvature.gaussian_curvature(saddle)
    # z = (x^2 - y^2) / 2R, R = 1: K at the centre = -1 / R^2
    assert ks[saddle.snap_to_vertex([0, 0, 0])] == pytest.approx(-1.0, rel=0.03)


def _diagnose(name):
    surf, corners = example_surface(name, (141, 141))
    check = layout.check_patch(surf, corners)
    return coverage.diagnose(surf, check.patch, layout.inside_patch(surf, check.patch), check.maps), check


def test_the_peak_leaves_an_uncovered_region_at_its_top():
    cov, check = _diagnose("peak")
    assert cov.regions, "the top of the peak should be uncovered"
    top = np.array(cov.regions[0].worst)
    assert np.linalg.norm(top[:2]) < 0.03 and top[2] > 0.14
    assert cov.double_paths
    assert not check.injectivity.unique


def test_the_saddle_is_covered():
    cov, check = _diagnose("saddle")
    assert not cov.regions and not cov.double_paths
    assert cov.uncovered_share < 0.005
    assert check.injectivity.unique  # K <= 0: pi / sqrt(K_max) is infinite
