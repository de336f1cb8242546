"""The paper's deployment from flat (TOG 2020 / SCF 2020: two corners anchored and pulled apart,
then the grid fixed on its supports) against the surface start: the same state without
friction, a path-dependent one with friction, each an equilibrium whose support reactions
balance the weight."""

import numpy as np
import pytest

from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts.design import cylinder_grid
from egg.sim.document import sim_document
from egg.sim.flat import pulled_corners
from egg.sim.model import corner_connections
from egg.sim.reactions import support_reactions
from egg.sim.simulate import simulate

PATH = ["deploying: two corners pulled: 100% of the way", "fixing the supports: 100% of the way",
        "anchored, no gravity"]


@pytest.fixture(scope="module")
def pavilion(tmp_path_factory):
    pytest.importorskip("egg.layout")
    path = tmp_path_factory.mktemp("pavilion") / "design.json"
    assert main(["layout", "example:pavilion", "--members", "6", "6", "--out", str(path)]) == 0
    return design_contract.read(path)


@pytest.fixture(scope="module")
def runs(pavilion):
    return {(mu, init): simulate(pavilion, points=20, friction=mu, init=init)
            for mu in (0.0, "stuck") for init in ("surface", "flat")}


def _apart(a, b) -> float:
    return float(np.max(np.linalg.norm(a.result.positions() - b.result.positions(), axis=1)))


def _mean_slide(outcome, where: str) -> float:
    """Mean distance (m) of the sliding ends from their hole (``where="plane"``, the planar
    position where the flat path starts them) or from their place on the design surface."""
    conns = outcome.model.design.connection_by_id
    f = outcome.model.scale
    d = []
    for sl in sim_document(outcome).sliding:
        c = conns[sl.connection]
        k = c.index_of(sl.member)
        d.append(abs(sl.s - f * (c.s_plane[k] if where == "plane" else c.s[k])))
    return float(np.mean(d))


def test_the_path_pulls_two_diagonal_corners_then_fixes_the_supports(pavilion, runs):
    flat = runs[(0.0, "flat")]
    assert flat.init == "flat" and flat.converged and flat.continuation_complete
    assert [s.stage for s in flat.stages] == PATH
    sim = sim_document(flat)
    assert sim.settings.init == "flat" and [s.stage for s in sim.stages] == PATH
    # the two pulled corners are a diagonal: the pair of the four corners farthest apart when flat
    corners = corner_connections(pavilion)
    conns = pavilion.connection_by_id
    plane = {c: np.array(conns[c].point_plane) for c in corners}
    pulled = pulled_corners(flat.model)
    span = np.linalg.norm(plane[pulled[0]] - plane[pulled[1]])
    assert span == pytest.approx(max(np.linalg.norm(plane[a] - plane[b]) for a in corners for b in corners))


def test_without_friction_the_path_ends_in_the_surface_started_state(runs):
    surf, flat = runs[(0.0, "surface")], runs[(0.0, "flat")]
    assert surf.converged and flat.converged
    assert _apart(surf, flat) < 1e-6  # 1e-3 mm (the issue asks for 0.1 mm); measured 1e-5 mm
    assert flat.result.energy == pytest.approx(surf.result.energy, rel=1e-9)
    ra = support_reactions(surf.system, surf.result.z, surf.result.frames)
    rb = support_reactions(flat.system, flat.result.z, flat.result.frames)
    assert np.allclose(ra, rb, atol=1e-5 * np.abs(ra).max())


def test_with_friction_the_state_follows_the_path(runs):
    """Stuck friction holds every sliding end near where its path started it: the deployment
    from flat starts them at their hole, the surface start at their place on the surface. So
    the two states differ, the flat path's ends lie nearer their holes and the surface start's
    nearer the surface, and both are equilibria (the support reactions balance: no gravity,
    zero sum) whose energies differ."""
    surf, flat = runs[("stuck", "surface")], runs[("stuck", "flat")]
    free = runs[(0.0, "flat")]
    assert surf.converged and flat.converged
    assert _apart(surf, flat) > 5e-3  # measured 18 mm: the path matters
    assert _mean_slide(flat, "plane") < _mean_slide(surf, "plane")
    assert _mean_slide(surf, "surface") < _mean_slide(flat, "surface")
    # without friction the ends slide farther from their holes than stuck ones deployed from flat
    assert _mean_slide(flat, "plane") < _mean_slide(free, "plane")
    for o in (surf, flat, free):
        r = support_reactions(o.system, o.result.z, o.result.frames)
        assert np.abs(r.sum(axis=0)).max() < 1e-6 * np.abs(r).max()
    assert abs(flat.result.energy - surf.result.energy) > 1e-2 * surf.result.energy


def test_the_support_reactions_carry_the_weight_after_the_deployment(tmp_path):
    d = cylinder_grid(tmp_path, n_members=4, points=21, radius=0.6)
    o = simulate(d, points=16, gravity=True, friction="stuck")
    assert o.init == "flat" and o.converged
    assert [s.stage for s in o.stages][:3] == PATH
    # the weight from the section and the rest lengths, not from the model's lumped masses
    sec = o.model.section
    weight = sec.density * sec.width * sec.thickness * float(np.sum(o.system.rest)) * 9.80665
    r = support_reactions(o.system, o.result.z, o.result.frames)
    assert r.sum(axis=0) == pytest.approx([0.0, 0.0, weight], abs=1e-6 * weight)
