"""The Newton step's linear algebra (egg.sim.linear): the fixed-pattern Hessian equals the one
assembled from scratch, the pattern is known before the first step (one symbolic analysis per
model, sliding ends included), the Cholesky step solves the system, the inertia fallback shifts
an indefinite matrix until it is positive definite, and CHOLMOD and the previous solver
(SuperLU) reach the same equilibrium."""

import numpy as np
import pytest
import scipy.sparse as sp

from egg.contracts.design import cylinder_grid
from egg.sim import SolverOptions, solve
from egg.sim.connections import connection_stencils
from egg.sim.energy import evaluate, initial_frames
from egg.sim.linear import HessianPattern, cholmod_solve, newton_direction
from egg.sim.model import from_design


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    design = cylinder_grid(tmp_path_factory.mktemp("cyl"), n_members=4, points=21, notch_slack=0.05)
    return from_design(design, points=12, gravity=True).structure.build()


def _free_hessian(terms, system):
    free = ~system.fixed
    return terms.hessian()[free][:, free].toarray()


def test_pattern_values_equal_the_assembled_hessian_wherever_the_sliding_ends_are(system):
    pattern = HessianPattern(system, connection_stencils(system))
    z = system.z0()
    frames = initial_frames(system)
    ends = system.ends
    slide = ends["u_dof"] >= 0
    assert slide.any()
    rng = np.random.default_rng(1)
    before = len(pattern.keys)
    for trial in range(4):  # the sliding ends anywhere in their notches
        zz = z.copy()
        zz[ends["u_dof"][slide]] = rng.uniform(ends["lo"][slide] + 1e-3, ends["hi"][slide] - 1e-3)
        terms, _, _ = evaluate(system, zz, frames, load=1.0)
        full = pattern.csc(pattern.values(terms.blocks)).toarray()
        H = _free_hessian(terms, system)
        assert np.allclose(full, H, rtol=0, atol=1e-9 * np.abs(H).max())
        assert np.allclose(full, full.T)
    # the stencils of every edge a sliding end can reach were in the pattern from the start:
    # it only took in the fixed terms (rods, supports) on the first call, never grew after
    first = HessianPattern(system, connection_stencils(system))
    terms, _, _ = evaluate(system, z, frames, load=1.0)
    first.values(terms.blocks)
    assert len(first.keys) == len(pattern.keys) >= before


def test_cholesky_step_solves_the_system_and_one_analysis_serves_every_stage(system):
    res = solve(system, load=0.0)
    assert res.converged
    analyses = system.linear.analyses
    assert analyses == 1
    res2 = solve(system, z0=res.z, frames=res.frames, load=1.0)  # a gravity stage, warm-started
    assert res2.converged and system.linear.analyses == analyses
    terms, _, _ = evaluate(system, res2.z, res2.frames, load=1.0)
    pattern = system.linear
    vals = pattern.values(terms.blocks)
    g = np.random.default_rng(2).standard_normal(pattern.n)
    d, damping = newton_direction(pattern, vals, g, 0.0)
    assert damping == 0.0  # positive definite at a stable equilibrium
    A = pattern.csc(vals)
    assert np.linalg.norm(A @ d + g) <= 1e-8 * np.linalg.norm(g)


def test_inertia_fallback_shifts_an_indefinite_matrix_until_it_is_positive_definite(system):
    pattern = HessianPattern(system, connection_stencils(system))
    terms, _, _ = evaluate(system, system.z0(), initial_frames(system), load=1.0)
    vals = pattern.values(terms.blocks).copy()
    vals[pattern.diag_pos[:3]] = -np.abs(vals[pattern.diag_pos[:3]])  # three negative pivots
    assert pattern.factor(vals) is None  # not positive definite
    g = np.ones(pattern.n)
    d, damping = newton_direction(pattern, vals, g, 0.0)
    assert damping > 0 and float(g @ d) < 0  # a descent direction of the shifted system
    shifted = vals.copy()
    dscale = np.abs(vals[pattern.diag_pos])
    shifted[pattern.diag_pos] += damping * dscale
    A = pattern.csc(shifted)
    assert np.linalg.norm(A @ d + g) <= 1e-8 * np.linalg.norm(g)
    assert np.linalg.eigvalsh(A.toarray()).min() > 0
    x = cholmod_solve(pattern.factor(shifted), g)
    assert np.allclose(x, -d)


def test_cholmod_and_the_previous_solver_reach_the_same_equilibrium(tmp_path):
    design = cylinder_grid(tmp_path, n_members=4, points=21, notch_slack=0.02)
    results = []
    for opts in (SolverOptions(), SolverOptions(factorization="superlu", project_stretch=False)):
        system = from_design(design, points=12).structure.build()
        results.append(solve(system, load=0.0, options=opts))
    a, b = results
    assert a.converged and b.converged
    assert np.max(np.abs(a.positions() - b.positions())) < 1e-7
    assert a.energy == pytest.approx(b.energy, rel=1e-9)


def test_csc_of_the_pattern_is_the_symmetric_matrix():
    class Tiny:
        ndof = 3
        fixed = np.zeros(3, bool)
    p = HessianPattern(Tiny())
    idx = np.array([[0, 2]])
    h = np.array([[[4.0, 1.0], [1.0, 3.0]]])
    empty = ("none", np.zeros((0, 2), int), np.zeros((0, 2, 2)))  # a term with no stencil
    vals = p.values([("t", idx, h), empty])
    dense = np.zeros((3, 3))
    dense[np.ix_([0, 2], [0, 2])] = h[0]
    assert np.array_equal(p.csc(vals).toarray(), dense)
    assert isinstance(p.csc(vals), sp.csc_matrix)


def test_a_solved_system_pickles_and_solves_again(system):
    import pickle

    res = solve(system, load=0.0)
    back = pickle.loads(pickle.dumps(system))
    again = solve(back, z0=res.z, frames=res.frames, load=0.0)
    assert again.converged and again.iterations == 0
