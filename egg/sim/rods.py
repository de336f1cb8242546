"""Discrete elastic rod energies with gradients and Hessians (Bergou 2008/2010).

Stretching (per edge), bending about both cross-section axes and twisting (per interior vertex).
The formulas are those of Bergou et al. 2010 (Discrete Viscous Threads, Section 4 and the
appendix), in the vertex-averaged material-curvature form used by the reference
implementations (Jawed, Novelia and O'Reilly, "A primer on the kinematics of discrete elastic
rods", 2018, Section 7):

    kb_i   = 2 t^e x t^f / (1 + t^e . t^f)                        curvature binormal
    kappa1 = 1/2 kb . (m2^e + m2^f),  kappa2 = -1/2 kb . (m1^e + m1^f)
    E_b    = sum_i 1/(2 l_i) [B1 (kappa1 - kappa1_bar)^2 + B2 (kappa2 - kappa2_bar)^2]
    E_t    = sum_i GJ/(2 l_i) (theta^f - theta^e + m_ref_i - m_bar_i)^2
    E_s    = sum_j 1/2 EA |e_bar_j| (|e_j| / |e_bar_j| - 1)^2

with l_i the rest Voronoi length. kappa1 bends the lamella out of its plane (towards m1, the
easy axis, B1 = E w h^3 / 12), kappa2 in its plane (B2 = E h w^3 / 12).

Hessians: stretching is exact; with ``project=True`` the negative geometric stiffness of
compressed edges goes into a separate correction block (:meth:`egg.sim.assembly.Terms.add_correction`)
that the solver adds only in its Newton regime. Bending and twisting are Gauss-Newton
(``J^T W J`` of the residuals kappa - kappa_bar and m - m_bar) plus a correction block with the
terms through theta that Gauss-Newton leaves out: the moments B/l (kappa - kappa_bar) times
d2 kappa / dx dtheta and d2 kappa / dtheta^2 (from dm1/dtheta = m2, dm2/dtheta = -m1). Those
set the stiffness of the soft twist modes of a deployed grid; the remaining x-x terms
(d2 kappa / dx2, the reference twist's second derivative) are left out.
"""

from __future__ import annotations

import numpy as np

from .assembly import Terms, gauss_newton


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def stretch_terms(terms: Terms, x: np.ndarray, edges: np.ndarray, rest: np.ndarray,
                  EA: np.ndarray, project: bool = False) -> None:
    """Add the stretching energy of every edge.

    x (n, 3) m; edges (m, 2); rest (m,) rest lengths m; EA (m,) axial stiffness N.
    ``project=True`` drops the negative geometric stiffness of compressed edges.
    """
    e = x[edges[:, 1]] - x[edges[:, 0]]
    length = np.linalg.norm(e, axis=1)
    t = e / length[:, None]
    k = EA / rest
    energy = 0.5 * np.sum(k * (length - rest) ** 2)
    ge = (k * (length - rest))[:, None] * t
    tt = np.einsum("ki,kj->kij", t, t)
    geo = 1.0 - rest / length
    kept = np.maximum(geo, 0.0) if project else geo

    def block(c):  # the edge block of the 6 x 6 vertex stencil
        return np.concatenate([np.concatenate([c, -c], 2), np.concatenate([-c, c], 2)], 1)

    perp = np.eye(3) - tt
    idx = np.concatenate([3 * edges[:, :1] + np.arange(3), 3 * edges[:, 1:] + np.arange(3)], 1)
    g_loc = np.concatenate([-ge, ge], 1)
    terms.add("stretch", energy, idx, g_loc, block(k[:, None, None] * (tt + kept[:, None, None] * perp)))
    dropped = geo < kept
    if np.any(dropped):  # the projected part, used near equilibrium
        kd = (k * (geo - kept))[dropped, None, None]
        terms.add_correction("stretch", idx[dropped], block(kd * perp[dropped]))


def bend_twist_state(t, length, m1, m2, bend_edges):
    """Curvatures and their first derivatives at every interior vertex.

    t, length, m1, m2: per-edge tangents, lengths (m), material directors; bend_edges (b, 2)
    the edge ids (e, f) meeting at each interior vertex. Returns a dict with kb (b, 3),
    kappa (b, 2) (integrated, dimensionless) and the Jacobians dk1, dk2, dtw of kappa1, kappa2
    and of the reference twist with respect to the 9 positions of the stencil (b, 9), plus
    dk1_dth, dk2_dth (b, 2) with respect to (theta^e, theta^f).
    """
    e_id, f_id = bend_edges[:, 0], bend_edges[:, 1]
    te, tf = t[e_id], t[f_id]
    le, lf = length[e_id][:, None], length[f_id][:, None]
    m1e, m1f, m2e, m2f = m1[e_id], m1[f_id], m2[e_id], m2[f_id]
    chi = (1.0 + _dot(te, tf))[:, None]
    kb = 2.0 * np.cross(te, tf) / chi
    k1 = 0.5 * _dot(kb, m2e + m2f)
    k2 = -0.5 * _dot(kb, m1e + m1f)
    tt = (te + tf) / chi
    d1t = (m1e + m1f) / chi
    d2t = (m2e + m2f) / chi
    # derivatives with respect to the edge vectors e and f (Bergou 2010, eqs. in Section 7)
    dk1_de = (-k1[:, None] * tt + np.cross(tf, d2t)) / le
    dk1_df = (-k1[:, None] * tt - np.cross(te, d2t)) / lf
    dk2_de = (-k2[:, None] * tt - np.cross(tf, d1t)) / le
    dk2_df = (-k2[:, None] * tt + np.cross(te, d1t)) / lf
    dtw_de = 0.5 * kb / le
    dtw_df = 0.5 * kb / lf

    def to_x(de, df):  # e = x_b - x_a, f = x_c - x_b
        return np.concatenate([-de, de - df, df], 1)

    # second derivatives through theta (dm1/dtheta = m2, dm2/dtheta = -m1): the x-theta columns
    # are the theta derivatives of dk/de, dk/df above, the theta-theta entries diagonal
    def x_theta(kb_m, m):  # kb_m = kb . m (b,), m (b, 3): d/dtheta of (-k tt +- t x m / chi)
        return to_x((0.5 * kb_m[:, None] * tt - np.cross(tf, m) / chi) / le,
                    (0.5 * kb_m[:, None] * tt + np.cross(te, m) / chi) / lf)

    kb_m1 = np.stack([_dot(kb, m1e), _dot(kb, m1f)], 1)
    kb_m2 = np.stack([_dot(kb, m2e), _dot(kb, m2f)], 1)
    return {
        "kb": kb,
        "kappa": np.stack([k1, k2], 1),
        "dk1": to_x(dk1_de, dk1_df),
        "dk2": to_x(dk2_de, dk2_df),
        "dtw": to_x(dtw_de, dtw_df),
        "dk1_dth": -0.5 * kb_m1,
        "dk2_dth": -0.5 * kb_m2,
        # (b, 9, 2): d2 kappa / dx dtheta^(e, f); (b, 2): d2 kappa / dtheta^2 (theta^e, theta^f)
        "d2k1_dxdth": np.stack([x_theta(kb_m1[:, 0], m1e), x_theta(kb_m1[:, 1], m1f)], 2),
        "d2k2_dxdth": np.stack([x_theta(kb_m2[:, 0], m2e), x_theta(kb_m2[:, 1], m2f)], 2),
        "d2k1_dth2": -0.5 * kb_m2,
        "d2k2_dth2": 0.5 * kb_m1,
    }


def bend_twist_terms(terms: Terms, state: dict, twist: np.ndarray, bends: np.ndarray,
                     bend_edges: np.ndarray, theta_offset: int, voronoi: np.ndarray,
                     B1: np.ndarray, B2: np.ndarray, GJ: np.ndarray,
                     kappa_bar: np.ndarray, twist_bar: np.ndarray) -> None:
    """Add bending and twisting energies of every interior vertex.

    state: from :func:`bend_twist_state`; twist (b,) total twist m_i = theta^f - theta^e +
    m_ref_i (radians); bends (b, 3) vertex ids; voronoi (b,) rest Voronoi lengths m; B1, B2
    (b,) bending stiffnesses N m^2; GJ (b,) torsional stiffness N m^2; kappa_bar (b, 2),
    twist_bar (b,) rest values. theta DOF of edge j is ``theta_offset + j``.
    """
    kappa = state["kappa"]
    r1 = kappa[:, 0] - kappa_bar[:, 0]
    r2 = kappa[:, 1] - kappa_bar[:, 1]
    rt = twist - twist_bar
    w1, w2, wt = B1 / voronoi, B2 / voronoi, GJ / voronoi
    energy_b = 0.5 * np.sum(w1 * r1**2 + w2 * r2**2)
    energy_t = 0.5 * np.sum(wt * rt**2)
    nb = len(bends)
    j1 = np.concatenate([state["dk1"], state["dk1_dth"]], 1)
    j2 = np.concatenate([state["dk2"], state["dk2_dth"]], 1)
    jt = np.concatenate([state["dtw"], np.tile([-1.0, 1.0], (nb, 1))], 1)
    jac = np.stack([j1, j2, jt], 1)  # (b, 3, 11)
    res = np.stack([r1, r2, rt], 1)
    w = np.stack([w1, w2, wt], 1)
    g_loc = np.einsum("kr,kr,kri->ki", w, res, jac)
    h_loc = gauss_newton(jac, w)
    idx = np.concatenate(
        [(3 * bends[:, :, None] + np.arange(3)).reshape(nb, 9), theta_offset + bend_edges], 1)
    terms.add("bend", energy_b)
    terms.add("twist", energy_t, idx, g_loc, h_loc)
    # the terms Gauss-Newton leaves out that involve theta: the bending moments times the
    # second derivatives of the curvatures through the material frame
    mom1, mom2 = (w1 * r1)[:, None], (w2 * r2)[:, None]  # N m
    curv = np.zeros_like(h_loc)
    xth = mom1[:, :, None] * state["d2k1_dxdth"] + mom2[:, :, None] * state["d2k2_dxdth"]
    curv[:, :9, 9:] = xth
    curv[:, 9:, :9] = xth.transpose(0, 2, 1)
    thth = mom1 * state["d2k1_dth2"] + mom2 * state["d2k2_dth2"]
    curv[:, 9, 9], curv[:, 10, 10] = thth[:, 0], thth[:, 1]
    terms.add_correction("bend", idx, curv)
