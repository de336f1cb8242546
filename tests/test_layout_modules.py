"""Modules (SCF 2020, Section 3.1): a split over a central peak covers what the single patch
leaves uncovered; neighbours share their common lamella exactly; mirror splits give mirror
layouts; every module satisfies conditions (i) and (ii) and the grid topology."""

import json

import numpy as np
import pytest
from conftest import example_surface

from egg import modules
from egg.cli import main
from egg.errors import InfeasiblePatchError

PEAK_SPLIT = [((0.02, -0.45, 0.0), (-0.03, 0.45, 0.0))]


@pytest.fixture(scope="module")
def peak_modules():
    surf, corners = example_surface("peak", (141, 141))
    return modules.layout_modules(surf, corners, PEAK_SPLIT, members=(8, 6))


def check_module(res):
    n0 = sum(m.family == 0 for m in res.members)
    assert len(res.connections) == n0 * (len(res.members) - n0)
    by_id = {m.id: m for m in res.members}
    for m in res.members:
        assert m.length == pytest.approx(m.plane_length, rel=2e-5)
    for c in res.connections:
        for k, mid in enumerate((c.g, c.h)):
            if by_id[mid].boundary:
                assert c.s[k] == pytest.approx(c.s_plane[k], abs=1e-9)
    for k in (0, 1):
        for m in (m for m in res.members if m.family == k):
            mine = [c for c in res.connections if (c.g, c.h)[k] == m.id]
            assert [c.id for c in sorted(mine, key=lambda c: c.s[k])] == [c.id for c in sorted(mine, key=lambda c: c.s_plane[k])]


def test_split_modules_satisfy_the_conditions(peak_modules):
    single = peak_modules.coverage_single
    assert single.regions and np.linalg.norm(single.regions[0].worst[:2]) < 0.03
    assert len(peak_modules.modules) == 2
    for res in peak_modules.modules:
        check_module(res)
    # the members crossing the split (family 1) cover the peak in both modules
    for cov in peak_modules.coverage_modules:
        assert cov.family_shares[1] < 0.005


@pytest.mark.xfail(strict=True, reason="issue 12: coverage per family shows that family 0 of the module holding the "
                   "peak top (running beside the split) still leaves it uncovered; a split whose boundary runs over the "
                   "top needs a module corner there: --split auto ranks that star (4 modules) by per-family coverage "
                   "and takes it, but this test gives one split line by hand")
def test_split_covers_what_the_single_patch_leaves_uncovered(peak_modules):
    for cov in peak_modules.coverage_modules:
        assert not cov.regions
        assert cov.uncovered_share < 0.005


def test_neighbours_share_their_lamella_and_supports(peak_modules):
    (shared,) = peak_modules.shared
    a, b = peak_modules.modules
    ma = next(m for m in a.members if m.id == shared.members[0])
    mb = next(m for m in b.members if m.id == shared.members[1])
    assert ma.boundary and mb.boundary
    assert np.allclose(ma.surface, mb.surface)  # one lamella, point for point
    ca = {c.id: c for c in a.connections}
    cb = {c.id: c for c in b.connections}
    for ia, ib in shared.connections:
        assert np.linalg.norm(ca[ia].point - cb[ib].point) < 1e-6
    assert shared.max_offset < 1e-6
    # the split's two ends are corners of both modules, hence supports of both
    assert len(peak_modules.shared_supports) >= 2
    assert not any(n.member == ma.id for n in a.notches) and not any(n.member == mb.id for n in b.notches)


def test_mirror_split_gives_mirror_modules():
    surf, corners = example_surface("saddle", (101, 101))
    res = modules.layout_modules(surf, corners, [((0.0, -0.4, 0.0), (0.0, 0.4, 0.0))], members=(7, 6))
    left, right = res.modules
    assert np.allclose(sorted(left.check.patch.lengths), sorted(right.check.patch.lengths), rtol=2e-3)
    la, lb = sorted(m.length for m in left.members), sorted(m.length for m in right.members)
    assert np.allclose(la, lb, rtol=5e-3)
    assert abs(len(left.notches) - len(right.notches)) <= 2
    for r in res.modules:
        check_module(r)


def test_split_points_must_lie_on_opposite_sides():
    surf, corners = example_surface("saddle", (61, 61))
    with pytest.raises(InfeasiblePatchError, match="opposite sides"):
        modules.layout_modules(surf, corners, [((0.0, -0.4, 0.0), (0.4, 0.0, 0.0))], members=(5, 5))


def test_auto_split_needs_an_uncovered_region():
    surf, corners = example_surface("saddle", (61, 61))
    with pytest.raises(InfeasiblePatchError, match="no uncovered region"):
        modules.layout_modules(surf, corners, "auto", members=(5, 5))


def test_egg_layout_split_auto_writes_modules_and_module_designs(tmp_path, capsys):
    out = tmp_path / "design.json"
    assert main(["layout", "example:peak", "--split", "auto", "--members", "8", "6", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "egg.modules/1"
    assert doc["coverage"]["single_patch"]["regions"]
    # the split search ranks by per-family coverage (issue 12, item 5): a line past the top leaves
    # it to one family of one module (family 0: 3.8% of it), four modules meeting at the top leave nothing
    assert len(doc["modules"]) == 4
    for m in doc["coverage"]["modules"]:
        assert not m["regions"] and m["uncovered_share"] == 0.0
    # the modules are laid out jointly: the members crossing a shared lamella start where they end;
    # around the top the four lamellas close a loop, so the last one cannot match both neighbours
    offsets = sorted(s["max_offset"] for s in doc["shared_lamellas"])
    assert len(offsets) == 4 and offsets[2] < 1e-6 and offsets[3] < 2e-3
    for name, module in zip(doc["module_files"], doc["modules"]):
        design = json.loads((tmp_path / name).read_text())
        assert design["schema"] == "egg.design/1"
        assert len(design["connections"]) == len(module["connections"])


def test_corner_grid_of_two_by_two_modules():
    surf, _ = example_surface("saddle", (101, 101))
    xs = ys = (-0.4, 0.0, 0.4)
    points = [(x, y, (x * x - y * y) / 2) for y in ys for x in xs]  # row by row, along side 0 first
    res = modules.layout_corner_grid(surf, points, (2, 2), members=(7, 7))
    assert len(res.modules) == 4
    assert sorted(s.modules for s in res.shared) == [(0, 1), (0, 2), (1, 3), (2, 3)]
    for s in res.shared:
        assert s.max_offset < 1e-6 and len(s.connections) >= 3
    for r in res.modules:
        check_module(r)
    centre = surf.vertices[surf.snap_to_vertex((0, 0, 0))]
    at_centre = {tuple(m) for s in res.shared_supports if np.linalg.norm(np.array(s["point"]) - centre) < 1e-6
                 for m in [s["modules"]]}
    assert {k for pair in at_centre for k in pair} == {0, 1, 2, 3}  # the middle node is shared by all four


def test_corner_grid_needs_the_right_number_of_points():
    surf, _ = example_surface("saddle", (61, 61))
    with pytest.raises(InfeasiblePatchError, match="needs 9 corner points"):
        modules.layout_corner_grid(surf, [(0, 0, 0)] * 8, (2, 2))


def test_egg_layout_module_grid(tmp_path, capsys):
    out = tmp_path / "grid.json"
    pts = ["-0.4,-0.4,0", "0,-0.4,-0.08", "0.4,-0.4,0", "-0.4,0.4,0", "0,0.4,-0.08", "0.4,0.4,0"]
    assert main(["layout", "example:saddle", "--module-grid", "2", "1", *pts, "--members", "9", "7",
                 "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["modules"]) == 2 and len(doc["shared_lamellas"]) == 1
    assert doc["shared_lamellas"][0]["max_offset"] < 1e-6


def test_split_across_sides_3_and_1_gives_a_column_of_modules():
    surf, corners = example_surface("saddle", (101, 101))
    res = modules.layout_modules(surf, corners, [((0.4, 0.0, 0.08), (-0.4, 0.0, 0.08))], members=(6, 7))
    lower, upper = res.modules
    assert lower.check.patch.corners[0] == pytest.approx(res.parent.corners[0])
    assert upper.check.patch.corners[3] == pytest.approx(res.parent.corners[3])
    (shared,) = res.shared
    assert shared.modules == (0, 1) and shared.max_offset < 1e-6
    for r in res.modules:
        check_module(r)


def test_auto_split_of_a_steep_peak_meets_at_its_top():
    from egg import examples, surface

    vertices, faces = examples.grid_mesh(
        lambda u, v: np.stack([u, v, 0.3 * np.exp(-(u**2 + v**2) / (2 * 0.15**2))], -1), (-0.5, 0.5, -0.5, 0.5), (141, 141))
    surf = surface.from_arrays(vertices, faces)
    corners = [(-0.45, -0.45, 0), (0.45, -0.45, 0), (0.45, 0.45, 0), (-0.45, 0.45, 0)]
    res = modules.layout_modules(surf, corners, "auto", members=(9, 9))
    assert res.coverage_single.regions  # the single patch leaves the top uncovered
    assert len(res.modules) == 4
    top = surf.vertices[res.nodes[1][1]]
    assert np.linalg.norm(top[:2]) < 0.02 and top[2] > 0.29  # the modules meet at the top
    for cov in res.coverage_modules:
        assert not cov.regions
    for s in res.shared:
        assert s.max_offset < 2e-3
    for r in res.modules:
        check_module(r)
