"""Every feasible alpha interval (issue 12, item 4): reported, accepted, chosen across; the
planar corner angles kept inside [20, 160] deg."""

import numpy as np
import pytest
from conftest import example_surface

from egg import cladding, design, layout


@pytest.fixture(scope="module")
def dome():
    surf, corners = example_surface("dome", (61, 61))
    return surf, corners, layout.check_patch(surf, corners)


def _angles_deg(quad):
    """Interior angles of a planar quad by arccos of its edge vectors (independent of the code)."""
    out = []
    for k in range(4):
        a, b = quad[k - 1] - quad[k], quad[(k + 1) % 4] - quad[k]
        out.append(np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))))
    return np.array(out)


def test_issue12_the_sphere_has_two_mirror_intervals(dome):
    _, _, check = dome
    (lo0, hi0), (lo1, hi1) = check.intervals
    # a square patch on a sphere: the planar rhombus at alpha is the one at pi - alpha turned over
    assert lo0 == pytest.approx(np.pi - hi1, abs=np.radians(0.5))
    assert hi0 == pytest.approx(np.pi - lo1, abs=np.radians(0.5))
    assert hi0 < np.pi / 2 < lo1


def test_issue12_an_alpha_in_the_second_interval_is_accepted(dome):
    surf, corners, check = dome
    (_, _), (lo1, hi1) = check.intervals
    alpha = 0.5 * (lo1 + hi1)
    result = layout.layout(surf, corners, alpha=alpha, members=(5, 5), check=check)
    doc = design.from_layout(result)
    assert doc.alpha == pytest.approx(alpha)
    assert doc.alpha_range == pytest.approx((lo1, hi1))
    assert len(doc.alpha_intervals) == 2
    back = design.contract.from_dict(doc.to_dict())
    assert np.allclose(back.alpha_intervals, doc.alpha_intervals)
    for m in doc.members:  # condition (i) at the other interval too
        assert np.linalg.norm(np.diff(m.surface, axis=0), axis=1).sum() == pytest.approx(
            np.linalg.norm(m.plane[1] - m.plane[0]), rel=2e-5)


def test_issue12_an_alpha_between_the_intervals_is_refused_naming_both(dome):
    surf, corners, check = dome
    from egg.errors import InfeasiblePatchError

    with pytest.raises(InfeasiblePatchError, match=r"\] or \["):
        layout.layout(surf, corners, alpha=np.pi / 2, members=(4, 4), check=check)


def test_issue12_every_feasible_alpha_keeps_planar_corners_within_20_and_160_deg(dome):
    _, _, check = dome
    from egg import planar_patch

    for alpha in check.scan.alphas[check.scan.feasible]:
        angles = _angles_deg(planar_patch.corners(check.patch.lengths, alpha))
        assert angles.min() >= 20 - 1e-6 and angles.max() <= 160 + 1e-6


def _scan(scores_low, scores_high, high_interval=(100, 160)):
    alphas = np.radians(np.linspace(10, 170, 161))
    feasible = ((alphas > np.radians(20)) & (alphas < np.radians(80))) | (
        (alphas > np.radians(high_interval[0])) & (alphas < np.radians(high_interval[1])))
    bump = np.exp(-((np.degrees(alphas) - 50) / 15) ** 2) * scores_low + np.exp(
        -((np.degrees(alphas) - 130) / 15) ** 2) * scores_high
    return cladding.AlphaScan(alphas, feasible, [""] * len(alphas), bump, np.zeros(len(alphas)))


def test_issue12_alpha_auto_chooses_across_intervals():
    # the better interval wins, wherever it lies
    assert np.degrees(cladding.choose_alpha(_scan(0.5, 1.0))) == pytest.approx(130, abs=1)
    assert np.degrees(cladding.choose_alpha(_scan(1.0, 0.5))) == pytest.approx(50, abs=1)
    # scores within mesh noise of each other (mirror intervals): the lower interval, both ways
    assert np.degrees(cladding.choose_alpha(_scan(1.0, 1.01))) == pytest.approx(50, abs=1)
    assert np.degrees(cladding.choose_alpha(_scan(1.01, 1.0))) == pytest.approx(50, abs=1)
    # a tie between intervals of different widths: the widest, which a mirror image keeps
    # (mirrored modules then choose mirrored alphas)
    assert np.degrees(cladding.choose_alpha(_scan(1.0, 1.01, (95, 165)))) == pytest.approx(130, abs=1)


def test_issue12_an_irregular_remesh_of_the_sphere_chooses_as_the_regular_mesh(dome):
    from scipy.spatial import Delaunay

    from egg import examples, surface

    _, corners, check = dome
    ex = examples.get("dome")
    rng = np.random.default_rng(7)
    u, v = rng.uniform(-0.55, 0.55, (2, 3500))
    g = np.linspace(-0.55, 0.55, 25)
    gu, gv = np.meshgrid(g, g)
    rim = (np.abs(gu) > 0.54) | (np.abs(gv) > 0.54)
    u, v = np.concatenate([u, gu[rim]]), np.concatenate([v, gv[rim]])
    irregular = surface.from_arrays(ex.shape(u, v), Delaunay(np.c_[u, v]).simplices)
    other = layout.check_patch(irregular, corners)
    a, b = cladding.choose_alpha(check.scan), cladding.choose_alpha(other.scan)
    assert check.scan.interval_of(a) == check.intervals[0]
    assert other.scan.interval_of(b) == other.intervals[0]
    assert np.degrees(abs(a - b)) < 3
