"""Dense grids (issue 12, item 1): many members on a fine mesh, each one bracketed from its own
predicted angle and never captured by a boundary member. Conditions (i) and (ii) are measured
from the written design with plain numpy (segment lengths, projections onto the boundary
polylines), not with the layout's own helpers."""

import numpy as np
import pytest
from conftest import example_surface

from egg import design, layout


def _arclength_of(polyline: np.ndarray, point: np.ndarray) -> float:
    """Arc length along ``polyline`` of the closest point to ``point`` (independent projection)."""
    a, b = polyline[:-1], polyline[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
    foot = a + t[:, None] * d
    k = int(np.argmin(np.linalg.norm(foot - point, axis=1)))
    seg = np.linalg.norm(d, axis=1)
    return float(seg[:k].sum() + t[k] * seg[k])


@pytest.fixture(scope="module")
def dense():
    # 160 x 110 vertices with 40 + 40 members: before issue 12 the member next to the last
    # boundary member was bracketed onto that boundary member and the layout failed
    surf, corners = example_surface("pavilion", (160, 110))
    result = layout.layout(surf, corners, members=(40, 40))
    return result, design.from_layout(result)


def test_issue12_dense_grid_places_every_member(dense):
    result, doc = dense
    fams = [m.family for m in doc.members]
    assert fams.count(0) == 40 and fams.count(1) == 40
    assert len(doc.connections) == 40 * 40
    for fam in (0, 1):
        inner = [m for m in doc.members if m.family == fam]
        u1 = [m.u[0] for m in inner]
        u2 = [m.u[1] for m in inner]
        # members of a family never cross: both ends advance along their sides
        assert np.all(np.diff(u1) > 0) and np.all(np.diff(u2) > 0)


def test_issue12_condition_i_measured_from_the_design(dense):
    _, doc = dense
    worst = 0.0
    for m in doc.members:
        on_surface = np.linalg.norm(np.diff(m.surface, axis=0), axis=1).sum()
        in_plane = np.linalg.norm(m.plane[1] - m.plane[0])
        worst = max(worst, abs(on_surface - in_plane) / in_plane)
    assert worst < 2e-5


def test_issue12_condition_ii_measured_from_the_design(dense):
    _, doc = dense
    by_id = doc.member_by_id
    checked = 0
    for c in doc.connections:
        for mid in c.members:
            m = by_id[mid]
            if not m.boundary:
                continue
            s_surface = _arclength_of(m.surface, c.point)
            s_plane = np.linalg.norm(c.point_plane - m.plane[0])
            assert s_surface == pytest.approx(s_plane, abs=1e-6)
            checked += 1
    assert checked == 4 * 40 - 4 + 4  # every boundary connection, the four corners on two members each


def test_issue12_members_next_to_the_boundary_are_their_own(dense):
    # the members nearest to each boundary member are distinct geodesics from it: their ends
    # lie inside the sides, separated from the corners by about one member spacing
    result, doc = dense
    for fam in (0, 1):
        inner = [m for m in doc.members if m.family == fam and not m.boundary]
        first, last = inner[0], inner[-1]
        ls = [m for m in doc.members if m.family == fam][-1].u[0]
        spacing = ls / 39
        assert 0.3 * spacing < first.u[0] < 2 * spacing
        assert 0.3 * spacing < ls - last.u[0] < 2 * spacing
