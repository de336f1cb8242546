"""`egg check` that predicts `egg layout` (issue 12, item 3): holes named with their position,
coverage per family, the coverage picture's colour scale."""

import numpy as np
import pytest
from conftest import example_surface

from egg import boundary, coverage, examples, layout, pictures, surface
from egg.errors import InfeasiblePatchError


def _holed_pavilion(centre=(0.40, 0.30), radius=0.04):
    v, f = examples.mesh("pavilion", (96, 68))
    keep = np.linalg.norm(v[f].mean(axis=1)[:, :2] - centre, axis=1) > radius
    return surface.from_arrays(v, f[keep]), list(examples.get("pavilion").corners)


def test_issue12_a_hole_inside_the_patch_is_named_with_its_position():
    surf, corners = _holed_pavilion()
    check = layout.check_patch(surf, corners)
    assert len(check.holes) == 1
    hole = check.holes[0]
    assert np.linalg.norm(np.array(hole.centre[:2]) - [0.40, 0.30]) < 0.01
    # the rim of the removed disc: between its radius and that plus two grid steps, across
    assert 2 * 0.04 <= hole.diameter <= 2 * (0.04 + 2 * 0.95 / 95)
    problem = check.problem()
    assert "hole inside the patch around (0.400, 0.300" in problem and "fill the hole" in problem
    with pytest.raises(InfeasiblePatchError, match="hole inside the patch"):
        layout.layout(surf, corners, members=(6, 6), check=check)


def test_issue12_a_hole_outside_the_patch_and_the_outer_rim_do_not_count():
    surf, corners = _holed_pavilion(centre=(0.875, 0.30), radius=0.015)  # beyond side 1 (x = 0.85)
    check = layout.check_patch(surf, corners)
    assert check.holes == [] and check.problem() is None


def test_boundary_edges_of_two_triangles():
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    got = {tuple(e) for e in boundary.boundary_edges(faces)}
    assert got == {(0, 1), (1, 2), (2, 3), (0, 3)}


@pytest.fixture(scope="module")
def peak():
    surf, corners = example_surface("peak", (101, 101))
    check = layout.check_patch(surf, corners)
    return surf, check, coverage.diagnose(surf, check.patch, layout.inside_patch(surf, check.patch), check.maps)


def test_issue12_coverage_is_reported_per_family(peak):
    _, _, cov = peak
    s0, s1 = cov.family_shares
    # either family alone leaves the top of the peak; together at least the larger share
    assert s0 > 0 and s1 > 0
    assert cov.uncovered_share >= max(s0, s1) - 1e-12
    assert cov.uncovered_share <= s0 + s1 + 1e-12
    assert {r.family for r in cov.regions} == {0, 1}
    assert all(f"family {r.family}" in m for r, m in zip(cov.regions, cov.messages()))


def test_issue12_coverage_picture_colours_by_gap_not_by_height(peak):
    surf, check, cov = peak
    fig = pictures.coverage_figure(surf, check.patch, cov)
    coll = fig.axes[0].collections[0]
    face_gap_mm = np.mean(cov.gap[surf.faces], axis=1) * 1000
    lo, hi = coll.get_clim()
    assert lo == 0.0
    assert hi == pytest.approx(np.nanmax(face_gap_mm))
    assert hi > 1.0 and hi != pytest.approx(1000 * np.ptp(surf.vertices[:, 2]), rel=0.05)
    import matplotlib.pyplot as plt

    plt.close(fig)


@pytest.mark.parametrize("order", [[0, 1, 3, 2], [1, 0, 2, 3]])
def test_issue12_a_bow_tie_asks_to_reorder_and_the_order_it_names_works(order):
    import re

    from egg import geodesic_patch

    v, f = examples.mesh("pavilion", (72, 52))
    surf = surface.from_arrays(v, f)
    given = [examples.get("pavilion").corners[k] for k in order]
    with pytest.raises(InfeasiblePatchError, match="reorder them as corners") as err:
        geodesic_patch.build(surf, given)
    named = [int(k) for k in re.search(r"as corners ([0-3 ]+)", str(err.value)).group(1).split()]
    patch = geodesic_patch.build(surf, [given[k] for k in named])
    assert np.all(patch.angles < np.pi)


def test_issue12_egg_check_runs_the_cheap_part_of_the_layout(monkeypatch):
    from egg import members, pipeline

    surf, corners = example_surface("dome", (61, 61))
    assert pipeline.run_check(surf, corners).feasible
    layout.layout(surf, corners, members=(5, 5))  # and egg layout agrees

    def no_member(*args, **kwargs):
        raise InfeasiblePatchError("member of family 0 at 0.100 m: surface and plane lengths differ; refine the mesh")

    monkeypatch.setattr(members, "member_candidates", no_member)  # a patch whose members cannot be solved
    report = pipeline.run_check(surf, corners)
    assert not report.feasible
    assert "no layout exists at alpha auto" in report.problem and "refine the mesh" in report.problem
