"""Modules (SCF 2020, Section 3.1): a split over a central peak covers what the single patch
leaves uncovered; neighbours share their common lamella exactly; mirror splits give mirror
layouts; every module satisfies conditions (i) and (ii) and the grid topology."""

import json
from types import SimpleNamespace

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


def test_a_split_line_over_the_top_is_named_and_the_fix_it_names_works(peak_modules):
    """A split line by hand through the peak's top leaves the top to family 0 of the module
    beside it, whose members run along the split and around the top (per-family coverage, issue
    12, item 3): the warning names that family, the place and the fix; the fix, a module corner
    at that place, leaves nothing uncovered in any module."""
    (region,) = [r for cov in peak_modules.coverage_modules for r in cov.regions]
    assert region.family == 0 and np.linalg.norm(np.asarray(region.worst[:2])) < 0.03
    (warning,) = [w for w in peak_modules.warnings if "covers" in w]
    assert "family 0" in warning and "--module-grid" in warning and "--split auto" in warning
    x, y, _ = region.worst
    grid = [(-0.45, -0.45, 0), (0, -0.45, 0), (0.45, -0.45, 0), (-0.45, y, 0), tuple(region.worst), (0.45, y, 0),
            (-0.45, 0.45, 0), (x, 0.45, 0), (0.45, 0.45, 0)]
    surf, _ = example_surface("peak", (141, 141))
    fixed = modules.layout_corner_grid(surf, grid, (2, 2), members=(8, 6))
    assert len(fixed.modules) == 4
    for cov in fixed.coverage_modules:
        assert not cov.regions and max(cov.family_shares) < 0.005
    for res in fixed.modules:
        check_module(res)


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
    # the modules are laid out jointly (issue 12, item 5): on all four shared lamellas around the
    # top the connections of both neighbours coincide, measured on the written document alone
    shared = coinciding_lamellas(doc)
    assert len(shared) == 4
    assert sorted((a, b) for a, b, _, _, _ in shared) == [(0, 1), (0, 2), (1, 3), (2, 3)]
    for a, b, ma, mb, gap in shared:
        assert gap < 1e-6, (a, b, gap)
    assert max(s["max_offset"] for s in doc["shared_lamellas"]) < 1e-6
    assert not any("apart" in w for w in doc["warnings"])
    for name, module in zip(doc["module_files"], doc["modules"]):
        design = json.loads((tmp_path / name).read_text())
        assert design["schema"] == "egg.design/1"
        assert len(design["connections"]) == len(module["connections"])


def coinciding_lamellas(doc: dict) -> list:
    """The shared lamellas of a modules document found from its module designs alone: pairs of
    boundary members of two modules with the same polyline (either way round), each with the
    largest distance (m) between a connection on one and the nearest connection on the other.
    Also checks that both carry the same number of connections, at the same arc lengths, equal
    on surface and plane (condition (ii)), and no notch."""
    mods = doc["modules"]
    found = []
    for a in range(len(mods)):
        for b in range(a + 1, len(mods)):
            for ma in (m for m in mods[a]["members"] if m["boundary"]):
                pa = np.array(ma["surface"])
                for mb in (m for m in mods[b]["members"] if m["boundary"]):
                    pb = np.array(mb["surface"])
                    if len(pa) != len(pb) or not (np.allclose(pa, pb, atol=1e-9) or np.allclose(pa, pb[::-1], atol=1e-9)):
                        continue
                    on = []
                    for mod, m in ((mods[a], ma), (mods[b], mb)):
                        cs = [c for c in mod["connections"] if m["id"] in c["members"]]
                        k = [c["members"].index(m["id"]) for c in cs]
                        s = np.array([c["s"][i] for c, i in zip(cs, k)])
                        assert np.allclose(s, [c["s_plane"][i] for c, i in zip(cs, k)], atol=1e-9)
                        assert not any(n["member"] == m["id"] for n in mod["notches"])
                        on.append((np.array([c["point"] for c in cs]), np.sort(s)))
                    (xa, sa), (xb, sb) = on
                    assert len(xa) == len(xb) >= 3
                    same_way = np.allclose(pa, pb, atol=1e-9)
                    assert np.allclose(sa, sb if same_way else np.sort(polyline_length(pb) - sb), atol=1e-6)
                    gap = max(np.linalg.norm(xb - x, axis=1).min() for x in xa)
                    found.append((a, b, ma["id"], mb["id"], float(gap)))
    return found


def polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def test_issue12_hand_given_split_over_the_peak_shares_exact_connections(tmp_path):
    out = tmp_path / "split.json"
    assert main(["layout", "example:peak", "--split", "0.02,-0.45,0", "-0.03,0.45,0", "--members", "8", "6",
                 "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    (shared,) = coinciding_lamellas(doc)
    assert shared[:2] == (0, 1) and shared[4] < 1e-6
    assert doc["shared_lamellas"][0]["members"] == list(shared[2:4])


def test_issue12_a_gap_on_a_shared_lamella_is_measured_and_named(monkeypatch):
    """Where a continued member cannot start where its neighbour ends (here forced: every
    continuation 1 mm further along), the gap is measured and the warning names the lamella."""
    surf, corners = example_surface("saddle", (61, 61))

    def nudged(solvers, u1):
        start = u1
        for k, solver in enumerate(solvers):
            start = solver.solve(start + (1e-3 if k else 0.0)).u2

    monkeypatch.setattr(modules, "_solve_chain", nudged)
    res = modules.layout_modules(surf, corners, [((0.0, -0.4, 0.0), (0.0, 0.4, 0.0))], members=(7, 5))
    (shared,) = res.shared
    assert shared.max_offset == pytest.approx(1e-3, rel=0.05)
    (warning,) = [w for w in res.warnings if "apart" in w]
    assert f"member {shared.members[0]} of module 0" in warning and f"member {shared.members[1]} of module 1" in warning
    assert "1.0" in warning and "--refine" in warning


class _Piece:
    """A stand-in for one module's member solver: from a start u, it offers the members whose
    ends ``ends(u)`` gives, and accepts a fixed start only where ``fits(u)``."""

    def __init__(self, ends, fits=lambda u: True):
        self.ends, self.fits, self.taken, self.solved, self.last = ends, fits, [], [], -1.0

    def candidates(self, u, fixed=False, nudge=True):
        if not nudge and not self.fits(u):
            raise InfeasiblePatchError("no member from this start")
        for end in self.ends(u) if nudge else self.ends(u)[:1]:
            yield SimpleNamespace(u1=u, hit=SimpleNamespace(u2=end))

    def crosses(self, cand):
        return cand.hit.u2 <= self.last

    def take(self, cand):
        self.taken.append((cand.u1, cand.hit.u2))
        self.last = cand.hit.u2
        return SimpleNamespace(u2=cand.hit.u2)

    def solve(self, u, fixed=False):
        self.solved.append((u, fixed))
        return self.take(next(self.candidates(u, fixed)))


def test_issue12_a_chain_takes_the_first_start_whose_continuations_all_fit():
    # the first module offers ends 0.30, 0.31, 0.32 (nudged starts); the second module's member
    # fits only from 0.32, the third from wherever the second ends
    first = _Piece(lambda u: [0.30, 0.31, 0.32])
    second = _Piece(lambda u: [u + 0.1], fits=lambda u: u > 0.315)
    third = _Piece(lambda u: [u + 0.1])
    modules._solve_chain([first, second, third], 0.2)
    assert first.taken == [(0.2, 0.32)]
    assert second.taken == [(0.32, pytest.approx(0.42))] and third.taken[0][0] == pytest.approx(0.42)
    # where no start fits, the first piece a lone member takes is kept and the rest nudged
    first, second = _Piece(lambda u: [0.30, 0.31]), _Piece(lambda u: [u + 0.1], fits=lambda u: False)
    modules._solve_chain([first, second], 0.2)
    assert first.taken == [(0.2, 0.30)] and second.solved == [(0.30, True)]
    assert second.taken == [(0.30, pytest.approx(0.40))]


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
    for s in res.shared:  # laid out jointly: the shared connections coincide (issue 12, item 5)
        assert s.max_offset < 1e-6
    for r in res.modules:
        check_module(r)
