"""Conditions (i) and (ii), grid topology, notches and supports, checked from the design itself
with independent computations (edge-flip shortest paths, closest points on the mesh)."""

import numpy as np
import pytest

from egg import design, geodesics, polylines


@pytest.fixture(params=["saddle_layout", "dome_layout"])
def result(request):
    return request.getfixturevalue(request.param)


def test_condition_i_lengths_match_on_surface_and_plane(result):
    for m in result.members:
        assert m.length == pytest.approx(m.plane_length, rel=1e-6)


def test_condition_ii_boundary_partial_lengths_match(result):
    boundary = {m.id for m in result.members if m.boundary}
    for c in result.connections:
        for k, mid in enumerate((c.g, c.h)):
            if mid in boundary:
                assert c.s[k] == pytest.approx(c.s_plane[k], abs=1e-9)


def test_members_lie_on_the_surface(result):
    pts = np.vstack([m.surface for m in result.members])
    _, _, closest = result.surface.locate(pts)
    assert np.linalg.norm(pts - closest, axis=1).max() < 1e-7


def test_members_are_shortest_geodesics(result):
    surf = result.surface
    for m in result.members:
        a, b = m.surface[0], m.surface[-1]
        va, vb = surf.snap_to_vertex(a), surf.snap_to_vertex(b)
        slack = np.linalg.norm(a - surf.vertices[va]) + np.linalg.norm(b - surf.vertices[vb])
        ref = polylines.length(geodesics.shortest_path(surf, va, vb))
        assert abs(m.length - ref) <= slack + 1e-3 * ref


def test_grid_topology_and_order(result):
    n0 = sum(m.family == 0 for m in result.members)
    n1 = len(result.members) - n0
    assert len(result.connections) == n0 * n1
    pairs = {(c.g, c.h) for c in result.connections}
    assert len(pairs) == n0 * n1
    for m in result.members:
        k = 0 if m.family == 0 else 1
        mine = [c for c in result.connections if (c.g, c.h)[k] == m.id]
        on_surface = [c.id for c in sorted(mine, key=lambda c: c.s[k])]
        in_plane = [c.id for c in sorted(mine, key=lambda c: c.s_plane[k])]
        assert on_surface == in_plane
        s = sorted(c.s[k] for c in mine)
        assert s[0] == pytest.approx(0, abs=1e-9) and s[-1] == pytest.approx(m.length, rel=1e-6)


def test_connections_are_crossings_in_both_states(result):
    by_id = {m.id: m for m in result.members}
    for c in result.connections:
        for k, mid in enumerate((c.g, c.h)):
            m = by_id[mid]
            p, _ = polylines.point_at(m.surface, c.s[k])
            assert np.linalg.norm(p - c.point) < 1e-6
            d = (m.plane[1] - m.plane[0]) / m.plane_length
            assert np.linalg.norm(m.plane[0] + c.s_plane[k] * d - c.point_plane) < 1e-9


def test_notches_cover_every_sliding_mismatch(result):
    by_id = {m.id: m for m in result.members}
    notched = {(n.connection, n.member): n for n in result.notches}
    for c in result.connections:
        for k, mid in enumerate((c.g, c.h)):
            slide = abs(c.s[k] - c.s_plane[k])
            if by_id[mid].boundary:
                assert (c.id, mid) not in notched
            elif slide > result.notch_tolerance:
                n = notched[(c.id, mid)]
                assert n.start == pytest.approx(c.s_plane[k]) and n.end == pytest.approx(c.s[k])


def test_supports_are_unit_normals_at_boundary_connections(result):
    boundary = {c.id for c in result.connections if c.boundary}
    assert len(result.supports) >= 4
    for s in result.supports:
        assert s.connection in boundary
        assert np.linalg.norm(s.normal) == pytest.approx(1.0)
    corners = {c.id for c in result.connections
               if all(m.boundary for m in result.members if m.id in (c.g, c.h))}
    assert corners <= {s.connection for s in result.supports}


def test_design_document_follows_the_contract(result, tmp_path):
    import json

    from egg.contracts import design as contract

    path = contract.write(tmp_path / "design.json", design.from_layout(result))
    raw = json.loads(path.read_text())
    assert raw["schema"] == "egg.design/1" and raw["units"] == "m"
    back = contract.read(path)
    lo, hi = back.alpha_range
    assert lo <= back.alpha <= hi
    fams = [m.family for m in back.members]
    assert fams.count(0) * fams.count(1) == len(back.connections)
    assert len(back.notches) == len(result.notches)
    assert back.members[0].boundary and back.members[0].plane.shape == (2, 2)
    # what was written is what the contract writes back: nothing lost on the way
    assert contract.write(tmp_path / "again.json", back).read_text() == path.read_text()
    # the members list their connections in order along them, by arc length on the surface
    for m in back.members:
        s = [back.connection_by_id[c].s[back.connection_by_id[c].index_of(m.id)] for c in m.connections]
        assert s == sorted(s)


def test_great_circle_members_on_the_dome(dome_layout):
    # sphere of radius 1 centred at (0, 0, -0.6): every member is an arc of a great circle
    centre = np.array([0.0, 0.0, -0.6])
    for m in dome_layout.members:
        p = m.surface - centre
        a, b = p[0] / np.linalg.norm(p[0]), p[-1] / np.linalg.norm(p[-1])
        assert m.length == pytest.approx(np.arccos(a @ b), rel=2e-3)
        n = np.cross(a, b)
        n /= np.linalg.norm(n)
        assert np.abs(p @ n).max() < 2e-3
