"""Analytic gradients of every energy term against central finite differences, and the
Newton solver's monotone energy descent."""

import numpy as np
import pytest

from egg.sim import Section, SolverOptions, Structure, solve
from egg.sim.energy import evaluate, initial_frames

SEC = Section(0.01, 0.002, 7e9, 0.5e9, 500.0)


def _structure(soft: bool):
    t = np.linspace(0, 1, 9)
    s = Structure(gravity=(0, 0, -9.81))
    a = s.add_rod(np.stack([t, 0.1 * np.sin(3 * t), 0.05 * t**2], 1), SEC, normal=(0, 0.3, 1))
    b = s.add_rod(np.stack([0.5 + 0.1 * np.sin(2 * t), t - 0.5, 0.01 + 0.03 * t], 1), SEC, normal=(0.2, 0, 1))
    s.add_connection(a, 0.5, b, 0.52, slide_b=(0.40, 0.70))
    s.add_support(a, 0.1, point=[0.1, 0.05, 0.0], normal=[0, 0, 1])
    system = s.build()
    if soft:  # make bending, twisting and sliding visible next to the stiff springs
        system.EA *= 1e-9
        for d in (system.connections, system.anchors):
            d["lambda1"] *= 1e-7
        system.connections["lambda2"] *= 1e-3
    return system


@pytest.mark.parametrize("soft", [False, True])
def test_gradient_matches_central_differences(soft):
    system = _structure(soft)
    rng = np.random.default_rng(0)
    z = system.z0()
    z[: system.theta_offset] += 1e-3 * rng.standard_normal(system.theta_offset)
    z[system.theta_offset: system.u_offset] = 0.2 * rng.standard_normal(system.u_offset - system.theta_offset)
    z[system.u_offset:] += 0.3  # a sliding end off its vertex
    _, _, state = evaluate(system, z, initial_frames(system))  # frames adapted to z
    terms, _, _ = evaluate(system, z, state)
    g = terms.grad
    h = 1e-6
    fd = np.empty_like(g)
    for i in range(system.ndof):
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        fd[i] = (evaluate(system, zp, state, hessian=False)[0].energy
                 - evaluate(system, zm, state, hessian=False)[0].energy) / (2 * h)
    for part in (slice(0, system.theta_offset), slice(system.theta_offset, system.u_offset),
                 slice(system.u_offset, None)):
        assert np.max(np.abs(fd[part] - g[part])) <= 1e-6 * np.max(np.abs(g)) + 1e-9


def test_hessian_is_symmetric_and_matches_gradient_differences_for_stretching():
    # stretching has an exact Hessian: compare H v with (g(z + h v) - g(z - h v)) / 2h
    s = Structure()
    s.add_rod(np.array([[0, 0, 0], [0.1, 0.02, 0], [0.2, 0.0, 0.03], [0.3, 0.01, 0.0]]), SEC)
    system = s.build()
    system.B1[:] = system.B2[:] = system.GJ[:] = 0.0
    rng = np.random.default_rng(3)
    z = system.z0() + 1e-3 * rng.standard_normal(system.ndof)
    state = initial_frames(system)
    terms, _, st = evaluate(system, z, state)
    terms, _, _ = evaluate(system, z, st)
    H = terms.hessian().toarray()
    assert np.allclose(H, H.T)
    v = rng.standard_normal(system.ndof)
    h = 1e-7
    gp = evaluate(system, z + h * v, st)[0].grad
    gm = evaluate(system, z - h * v, st)[0].grad
    assert np.allclose(H @ v, (gp - gm) / (2 * h), rtol=1e-5, atol=1e-6 * np.abs(H @ v).max())


def test_energy_decreases_at_every_accepted_newton_step():
    # a lamella bent from straight into a vault by pinned ends moved inwards, plus gravity
    sec = Section.from_material(0.01, 0.001, "poplar-plywood")
    s = Structure(gravity=(0, 0, -9.81))
    n = 41
    t = np.linspace(0, 1, n)
    r = s.add_rod(np.stack([0.4 * t, 0 * t, 0.05 * np.sin(np.pi * t)], 1), sec, normal=(0, 0, 1), n=n, length=0.45)
    s.fix(r, vertices=(0, -1))
    s.fix(r, twists=(0,))
    res = solve(s.build(), options=SolverOptions(max_iter=200))
    assert res.converged, res.status
    assert len(res.energies) > 3
    # strictly lower, up to the round-off of the energy (see solver.py)
    assert all(b <= a + 1e-13 * abs(a) for a, b in zip(res.energies, res.energies[1:]))
    assert res.energies[-1] < res.energies[0]


def _column_errors(system, z, columns, h=1e-6):
    """Largest relative error of the Hessian columns ``columns`` against central differences of
    the gradient: (with the correction blocks, Gauss-Newton alone); the Hessian is symmetric."""
    _, _, state = evaluate(system, z, initial_frames(system))
    terms, _, _ = evaluate(system, z, state, project_stretch=True)
    full = terms.hessian().toarray()
    gn = terms.hessian(terms.semidefinite_blocks()).toarray()
    assert np.allclose(full, full.T)
    worst_full = worst_gn = 0.0
    for i in columns:
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        col = (evaluate(system, zp, state)[0].grad - evaluate(system, zm, state)[0].grad) / (2 * h)
        worst_full = max(worst_full, np.abs(full[:, i] - col).max() / np.abs(col).max())
        worst_gn = max(worst_gn, np.abs(gn[:, i] - col).max() / np.abs(col).max())
    return worst_full, worst_gn


def test_completed_hessian_matches_gradient_differences_through_theta_issue_13():
    """The correction blocks make the Hessian exact in every theta column (bending moments
    times d2 kappa / dx dtheta and d2 kappa / dtheta2): H e_theta equals the central difference
    of the analytic gradient (checked against the energy above), where Gauss-Newton alone is
    off by far more."""
    s = Structure()
    t = np.linspace(0, 1, 9)
    s.add_rod(np.stack([0.3 * t, 0.04 * np.sin(4 * t), 0.03 * t**2], 1), SEC, normal=(0, 0.2, 1))
    system = s.build()
    rng = np.random.default_rng(5)
    z = system.z0()
    z[system.theta_offset: system.u_offset] = 0.3 * rng.standard_normal(system.u_offset - system.theta_offset)
    worst_full, worst_gn = _column_errors(system, z, range(system.theta_offset, system.u_offset))
    assert worst_full < 1e-6
    assert worst_gn > 1e3 * worst_full


def test_sliding_hessian_keeps_the_hump_apart_and_exact_with_it_issue_13():
    """Far from equilibrium the sliding Hessian leaves out the negative curvature of the
    friction hump at a vertex (positive semi-definite); with its correction it is the exact
    second derivative (central differences of the gradient)."""
    from egg.sim.assembly import Terms
    from egg.sim.sliding import sliding_terms

    u = np.array([3.02, 3.5, 4.97, 2.2])  # two ends on a hump, one mid-edge, one in the bowl
    dof = np.arange(4)
    lo, hi, n_edges, w = np.full(4, 0.5), np.full(4, 8.0), np.full(4, 10), np.full(4, 2e-3)

    def at(uu):
        terms = Terms(4)
        sliding_terms(terms, uu, dof, lo, hi, n_edges, w, 1.0, 1e-4)
        return terms

    terms = at(u)
    semi = terms.hessian(terms.semidefinite_blocks()).toarray().diagonal()
    full = terms.hessian().toarray().diagonal()
    h = 1e-7
    fd = np.array([(at(u + h * e).grad[i] - at(u - h * e).grad[i]) / (2 * h) for i, e in enumerate(np.eye(4))])
    assert np.allclose(full, fd, rtol=1e-5, atol=1e-9)
    assert np.all(semi >= 0) and fd[0] < 0 and fd[2] < 0
    assert np.allclose(semi[[1, 3]], fd[[1, 3]], rtol=1e-5)


@pytest.mark.parametrize("soft", [False, True])
def test_completed_hessian_is_exact_in_the_theta_and_sliding_columns_with_screws_and_supports_issue_13(soft):
    """With a screw on a sliding end and a support, the correction blocks (bending, screws,
    supports: their second derivatives through theta and u) make every theta and u column of
    the Hessian equal to the central difference of the gradient; Gauss-Newton is off by O(1)."""
    system = _structure(soft)
    rng = np.random.default_rng(0)
    z = system.z0()
    z[: system.theta_offset] += 1e-3 * rng.standard_normal(system.theta_offset)
    z[system.theta_offset: system.u_offset] = 0.2 * rng.standard_normal(system.u_offset - system.theta_offset)
    z[system.u_offset:] += 0.3
    worst_full, worst_gn = _column_errors(system, z, range(system.theta_offset, system.ndof))
    assert worst_full < 1e-5  # measured 1.3e-6 (stiff springs, finite differences)
    assert worst_gn > 0.1
