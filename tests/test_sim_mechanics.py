"""Discrete elastic rods against closed-form mechanics (cantilever, elastica, arc, twist)."""

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from egg.sim import Section, SolverOptions, Structure, solve
from egg.sim.energy import evaluate, initial_frames

LIME = Section.from_material(0.01, 0.001, "limewood")


def test_cantilever_under_self_weight_matches_qL4_over_8EI():
    # clamped edge centred on x = 0 (DER clamps an edge), free length L, small deflection
    L, n = 0.2, 81
    h = L / (n - 1.5)
    s = Structure(gravity=(0.0, 0.0, -9.81))
    r = s.add_rod([[-h / 2, 0, 0], [L, 0, 0]], LIME, normal=(0, 0, 1), n=n)
    s.clamp(r, 0)
    res = solve(s.build())
    assert res.converged, res.status
    q = LIME.mass_per_length * 9.81
    expected = q * L**4 / (8 * LIME.B1)
    tip = -res.rod_points(r)[-1, 2]
    assert expected / L < 0.01  # small deflection regime
    assert tip == pytest.approx(expected, rel=0.01)


def test_cantilever_stiff_axis_deflects_w2_over_h2_less():
    # same lamella turned on edge: deflection ratio B1/B2 = (h/w)^2
    L, n = 0.2, 41
    out = []
    for normal in [(0, 0, 1), (0, 1, 0)]:
        s = Structure(gravity=(0.0, 0.0, -9.81))
        r = s.add_rod([[0, 0, 0], [L, 0, 0]], LIME, normal=normal, n=n)
        s.clamp(r, 0)
        res = solve(s.build())
        assert res.converged
        out.append(-res.rod_points(r)[-1, 2])
    assert out[1] / out[0] == pytest.approx((LIME.thickness / LIME.width) ** 2, rel=0.02)


def _elastica_height(D_over_L: float) -> tuple[float, float]:
    """Pinned-pinned elastica, first mode: (k, H/L) for end distance D/L (Love, Sec. 263)."""
    k = brentq(lambda k: 2 * ellipe(k**2) / ellipk(k**2) - 1 - D_over_L, 1e-6, 0.999)
    return k, k / ellipk(k**2)


@pytest.mark.parametrize("D_over_L", [0.9, 0.6])
def test_buckled_lamella_between_two_supports_matches_the_elastica(D_over_L):
    L, n = 0.3, 61
    D = D_over_L * L
    # initial guess: a sine arch of the right length (approximately)
    s_par = np.linspace(0, 1, 400)
    amp = 0.3 * L * np.sqrt(1 - D_over_L)
    pts = np.stack([D * s_par, 0 * s_par, amp * np.sin(np.pi * s_par)], 1)
    s = Structure()
    r = s.add_rod(pts, LIME, normal=(0, 0, 1), n=n)
    sysm = s.build()
    # rescale rest lengths to L exactly and pin the ends at distance D
    sysm.rest[:] = L / (n - 1)
    sysm.voronoi[:] = L / (n - 1)
    s.fix(r, vertices=(0, -1))
    s.fix(r, vertices=range(n), axes=(1,))   # planar problem
    s.fix(r, twists=(0,))
    fixed = s.build().fixed
    sysm.fixed = fixed
    res = solve(sysm, options=SolverOptions(max_iter=200))
    assert res.converged, res.status
    assert all(b <= a + 1e-12 * abs(a) for a, b in zip(res.energies, res.energies[1:]))
    x = res.rod_points(r)
    k, h_over_L = _elastica_height(D_over_L)
    assert x[:, 2].max() / L == pytest.approx(h_over_L, rel=0.01)
    # the load of the elastica P = EI (2 K(k) / L)^2 equals the horizontal pin reaction, the
    # energy gradient on the held vertex
    terms, _, _ = evaluate(sysm, res.z, res.frames)
    reaction = terms.grad[0]
    assert reaction == pytest.approx(LIME.B1 * (2 * ellipk(k**2) / L) ** 2, rel=0.01)


def test_clamped_circular_arc_is_an_equilibrium_with_bending_energy_B_over_2R2():
    R, phi, n = 0.1, np.pi, 61
    a = np.linspace(0, phi, n)
    pts = np.stack([R * np.sin(a), np.zeros_like(a), R * (1 - np.cos(a))], 1)
    s = Structure()
    radial = np.stack([-np.sin(a), 0 * a, np.cos(a)], 1)  # towards the centre: easy axis
    r = s.add_rod(pts, LIME, normal=radial)  # vertices on the arc, rest lengths = chords
    s.clamp(r, 0)
    s.clamp(r, -1)
    sysm = s.build()
    z0 = sysm.z0()
    rng = np.random.default_rng(1)
    free_pos = ~sysm.fixed[: 3 * sysm.n_vertices]
    z0[: 3 * sysm.n_vertices][free_pos] += 2e-4 * rng.standard_normal(int(free_pos.sum()))
    res = solve(sysm, z0=z0)
    assert res.converged, res.status
    x = res.rod_points(r)
    centre = np.array([0.0, 0.0, R])
    r_in = np.linalg.norm(x - centre, axis=1)
    assert np.ptp(r_in) < 1e-6 * R
    # energy of the interior vertices: B1 / (2 R^2) times their length (discrete: tan)
    length_inner = (n - 2) * phi / (n - 1) * R
    assert res.parts["bend"] == pytest.approx(LIME.B1 * length_inner / (2 * R**2), rel=2e-3)
    assert res.parts["twist"] < 1e-12 * res.parts["bend"]


def test_pure_twist_energy_is_GJ_theta2_over_2L():
    L, n, theta = 0.25, 41, 1.3
    h = L / (n - 2)   # twist acts between the midpoints of the first and last edges
    s = Structure()
    r = s.add_rod([[-h / 2, 0, 0], [L + h / 2, 0, 0]], LIME, normal=(0, 0, 1), n=n)
    s.fix(r, vertices=range(n))
    s.fix(r, twists=(0, -1))
    sysm = s.build()
    z0 = sysm.z0()
    z0[sysm.theta_offset + n - 2] = theta
    res = solve(sysm, z0=z0)
    assert res.converged
    assert res.energy == pytest.approx(LIME.GJ * theta**2 / (2 * L), rel=1e-9)
    th = res.z[sysm.theta_offset: sysm.u_offset]
    assert np.allclose(np.diff(th), theta / (n - 2), rtol=1e-6)  # uniform twist rate


def test_twist_of_a_free_rod_relaxes_rigid_rotation_costs_nothing():
    # rotating every twist angle by the same amount is a rigid motion: zero energy
    s = Structure()
    s.add_rod([[0, 0, 0], [0.3, 0.05, 0.02]], LIME, normal=(0, 0, 1), n=11)
    sysm = s.build()
    z = sysm.z0()
    z[sysm.theta_offset: sysm.u_offset] = 0.7
    terms, _, _ = evaluate(sysm, z, initial_frames(sysm))
    assert terms.energy == pytest.approx(0.0, abs=1e-14)


def test_cantilever_tip_load_matches_PL3_over_3EI_and_twist_can_be_prescribed():
    L, n = 0.2, 81
    h = L / (n - 1.5)
    P = 1e-3  # N, small deflection
    s = Structure()
    r = s.add_rod([[-h / 2, 0, 0], [L, 0, 0]], LIME, normal=(0, 0, 1), n=n)
    s.clamp(r, 0)
    s.add_load(r, -1, (0.0, 0.0, -P))
    res = solve(s.build())
    assert res.converged
    expected = P * L**3 / (3 * LIME.B1)
    assert expected / L < 0.01
    assert -res.rod_points(r)[-1, 2] == pytest.approx(expected, rel=0.01)
    # a prescribed end twist through the API
    s = Structure()
    r = s.add_rod([[0, 0, 0], [0.25, 0, 0]], LIME, n=21)
    s.fix(r, vertices=range(21), twists=(0, -1))
    s.set_twist(r, -1, 0.5)
    res = solve(s.build())
    assert res.converged
    assert res.energy == pytest.approx(LIME.GJ * 0.5**2 / (2 * 0.25 * 19 / 20), rel=1e-9)


@pytest.mark.parametrize("alpha", [1.0, 10.0])
def test_large_deflection_cantilever_matches_the_elastica(alpha):
    # tip load P = alpha EI / L^2; the elastica theta'' = -alpha cos(theta), theta(0) = 0,
    # theta'(1) = 0 solved independently with scipy's solve_bvp (alpha = 1: tip deflection
    # 0.3017 L, Bisshopp and Drucker 1945)
    from scipy.integrate import solve_bvp

    s = np.linspace(0, 1, 400)
    sol = solve_bvp(lambda t, y: np.vstack([y[1], -alpha * np.cos(y[0])]),
                    lambda a, b: np.array([a[0], b[1]]), s, np.vstack([0.5 * s, 0.5 + 0 * s]), tol=1e-10)
    th = sol.sol(s)[0]
    ds = np.diff(s)
    x_tip = np.sum(0.5 * (np.cos(th[1:]) + np.cos(th[:-1])) * ds)
    y_tip = np.sum(0.5 * (np.sin(th[1:]) + np.sin(th[:-1])) * ds)
    L, n = 0.2, 101
    h = L / (n - 1.5)
    st = Structure()
    r = st.add_rod([[-h / 2, 0, 0], [L, 0, 0]], LIME, normal=(0, 0, 1), n=n)
    st.clamp(r, 0)
    st.add_load(r, -1, (0, 0, -alpha * LIME.B1 / L**2))
    res = solve(st.build())
    assert res.converged, res.status
    tip = res.rod_points(r)[-1] / L
    assert -tip[2] == pytest.approx(y_tip, abs=2e-4)
    assert tip[0] == pytest.approx(x_tip, abs=2e-4)


def test_lateral_torsional_buckling_of_a_lamella_loaded_on_edge_at_michells_load():
    # a cantilever lamella loaded in its stiff plane buckles sideways with twist at
    # P_cr = 4.013 sqrt(B1 GJ) / L^2 (Michell 1899; Timoshenko and Gere, Theory of Elastic
    # Stability, Sec. 6.3): the anisotropic bending-twisting coupling of the rod model
    sec = Section(0.01, 0.0005, 7e9, 2.7e9, 500.0)
    L, n = 0.3, 61
    h = L / (n - 1.5)
    p_cr = 4.013 * np.sqrt(sec.B1 * sec.GJ) / L**2
    lateral = {}
    for ratio in (0.9, 1.15):
        st = Structure()
        r = st.add_rod([[-h / 2, 0, 0], [L, 0, 0]], sec, normal=(0, 1, 0), n=n)  # width vertical
        st.clamp(r, 0)
        st.add_load(r, -1, (0.0, 1e-4 * ratio * p_cr, -ratio * p_cr))  # tiny imperfection
        res = solve(st.build(), options=SolverOptions(max_iter=600))
        assert res.converged, res.status
        lateral[ratio] = abs(res.rod_points(r)[-1, 1]) / L
    assert lateral[0.9] < 0.005      # below: stays in its plane
    assert lateral[1.15] > 0.1       # above: has buckled sideways


def test_clamp_acts_at_the_midpoint_of_the_clamped_edge_second_order_measured_so():
    # docs/sim.md "The clamp convention": clamp() holds the first two vertices and the first
    # edge's twist, so the built-in end is the midpoint of that edge. Measured from there the
    # tip deflection under P converges to PL^3/3EI at second order; measured from vertex 0
    # (the same rod read the other way) it seems first-order.
    L, P = 0.2, 1e-3
    expected = P * L**3 / (3 * LIME.B1)
    errors = {True: [], False: []}
    ns = (11, 21, 41)
    for n in ns:
        for midpoint in (True, False):
            h = L / (n - 1.5) if midpoint else L / (n - 1)
            s = Structure()
            r = s.add_rod([[-h / 2 if midpoint else 0.0, 0, 0], [L, 0, 0]], LIME, normal=(0, 0, 1), n=n)
            s.clamp(r, 0)
            s.add_load(r, -1, (0.0, 0.0, -P))
            res = solve(s.build())
            assert res.converged
            errors[midpoint].append(abs(-res.rod_points(r)[-1, 2] - expected) / expected)
    order = {k: np.polyfit(np.log([1 / (n - 1) for n in ns]), np.log(v), 1)[0] for k, v in errors.items()}
    assert order[True] == pytest.approx(2.0, abs=0.1)
    assert order[False] == pytest.approx(1.0, abs=0.1)
    assert errors[True][-1] < 2e-4 < errors[False][-1]
