"""Sliding in notches: pseudo-friction, re-projection across vertices, notch barrier."""

import numpy as np
import pytest

from egg.errors import EggValueError
from egg.sim import Section, SolverOptions, Structure, solve
from egg.sim.sliding import FRICTION_PRESETS, friction_mu, notch_barrier, pseudo_friction

LIME = Section.from_material(0.01, 0.001, "limewood")


def _hanging(mu):
    """Rod B hangs from a fixed rod A through a screw that may slide in B's notch."""
    n = 21
    s = Structure(gravity=(0, 0, -9.81), friction_mu=mu)
    a = s.add_rod([[-0.1, 0, 0], [0.1, 0, 0]], LIME, normal=(0, 1, 0), n=n)
    b = s.add_rod([[0, 0.001, 0.105], [0, 0.001, -0.095]], LIME, normal=(0, 1, 0), n=n)
    s.fix(a, vertices=range(n), twists=range(n - 1))
    s.add_connection(a, 0.1, b, 0.105, slide_b=(0.05, 0.15), offset=0.001)
    system = s.build()
    return system, solve(system, options=SolverOptions(max_iter=300))


def test_low_friction_lets_the_lamella_slide_across_vertices_to_the_notch_end():
    system, res = _hanging(0.01)
    assert res.converged, res.status
    u0, lo = system.ends["u0"][1], system.ends["lo"][1]
    u = res.z[system.u_offset]
    assert u0 - u > 3.0          # slid across several vertices (edge units)
    assert lo < u < lo + 1.0     # stopped by the notch barrier, inside the notch
    # the screw stays on both lamellas: its point on B is where A holds it
    from egg.sim.connections import connection_gaps
    from egg.sim.energy import frame_at

    assert connection_gaps(system, res.z, frame_at(system, res.z, res.frames)).max() < 1e-5


@pytest.mark.parametrize("mu", [0.1, 1.0])
def test_higher_friction_holds_the_lamella_in_its_edge(mu):
    system, res = _hanging(mu)
    assert res.converged
    u0 = system.ends["u0"][1]
    assert abs(res.z[system.u_offset] - u0) < 0.5


def test_pseudo_friction_derivatives_and_symmetry():
    beta = np.linspace(0.05, 0.95, 19)
    e, d1, d2 = pseudo_friction(beta, 0.1, 1e-4)
    h = 1e-6
    ep, _, _ = pseudo_friction(beta + h, 0.1, 1e-4)
    em, _, _ = pseudo_friction(beta - h, 0.1, 1e-4)
    assert np.allclose(d1, (ep - em) / (2 * h), rtol=1e-6)
    assert np.allclose(e, e[::-1])                   # symmetric about mid-edge
    assert np.argmin(e) == len(beta) // 2           # lowest at mid-edge
    assert np.all(d2 > 0)


def test_notch_barrier_is_C1_at_one_edge_and_infinite_at_the_bound():
    e, d1, _ = notch_barrier(np.array([1.0, 1.5, 0.5, 0.0, -0.1]))
    assert e[0] == 0 and d1[0] == 0 and e[1] == 0
    assert e[2] > 0 and d1[2] < 0
    assert np.isinf(e[3]) and np.isinf(e[4])


def test_friction_presets():
    assert friction_mu("paper") == 0.1
    assert friction_mu("ptfe-ptfe") == FRICTION_PRESETS["ptfe-ptfe"] == 0.091
    assert friction_mu("0.3") == 0.3
    with pytest.raises(EggValueError, match="one of"):
        friction_mu("sandpaper")


def test_smoothed_pseudo_friction_is_C1_and_equals_the_paper_inside_the_edge():
    from egg.sim.sliding import BETA_CLAMP, pseudo_friction_smoothed

    beta = np.linspace(0.001, 0.999, 999)
    e, g, _ = pseudo_friction_smoothed(beta, 0.1, 1e-4)
    e0, _, _ = pseudo_friction(beta, 0.1, 1e-4)
    inside = (beta > BETA_CLAMP) & (beta < 1 - BETA_CLAMP)
    assert np.allclose(e[inside], e0[inside])
    h = 1e-7
    ep, _, _ = pseudo_friction_smoothed(beta + h, 0.1, 1e-4)
    em, _, _ = pseudo_friction_smoothed(beta - h, 0.1, 1e-4)
    assert np.allclose(g, (ep - em) / (2 * h), rtol=1e-5, atol=1e-9)
    # continuous value and zero slope across the vertex (beta -> 1 on one edge, 0 on the next)
    a, ga, _ = pseudo_friction_smoothed(np.array([1 - 1e-12, 1e-12]), 0.1, 1e-4)
    assert abs(a[0] - a[1]) < 1e-9 and np.all(np.abs(ga) < 1e-9)
