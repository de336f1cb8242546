"""Connections (screws) between two lamellas: the common normal, offset by the thickness.

TOG 2020, Section 5, energy E_q. A connection joins the point q_a of rod a and q_b of rod b
(each at a coordinate u on its rod, fixed or sliding). The screw is the common normal:

    E_q = l1 |q_b - q_a - t m_a|^2 + l1 |q_a - q_b + t m_b|^2 + l2 |m_a - m_b|^2

where m is the material normal m1 at the point (a C1 blend of neighbouring edges, see
:func:`end_kinematics`) and t the distance of the two centrelines (the thickness). Rotation about the screw is free. (The paper writes the same
with the angle between the normals; |m_a - m_b|^2 = 2 - 2 cos(angle) ~ angle^2 is smooth.)
Hessian: Gauss-Newton, plus a correction block (used by the solver near equilibrium) with
the second derivatives of q and m through u and theta times the screw forces
(:func:`end_second_derivatives`).
"""

from __future__ import annotations

import numpy as np

from .assembly import gauss_newton
from .sliding import edge_and_beta


def end_kinematics(system, z: np.ndarray, frame: dict, end_ids: np.ndarray) -> dict:
    """Position q, normal m and their Jacobians for the given connection ends.

    q lies on the Catmull-Rom curve through the rod's vertices (between x_j and x_{j+1} for
    u = j + beta; C1 in u, exact at vertices, within the sagitta of the polyline elsewhere).
    The normal blends the material normals m1 of
    edges j-1, j, j+1 with the uniform quadratic B-spline weights (1-beta)^2/2,
    (1 + 2 beta - 2 beta^2)/2, beta^2/2: a C1 function of u, so the energy stays smooth when
    an end passes a vertex (the re-projection onto the neighbouring edge) or mid-edge. At the
    rod's ends the missing edge is replaced by the last one. Returns q (k, 3), m (k, 3),
    idx (k, 22) global DOF ids [x of the 3 edges' end vertices (18), theta of the 3 edges, u],
    Jq and Jm (k, 3, 22). Ends that do not slide get a zero u column and the DOF id -1 there.
    """
    ends = system.ends
    u_dof = ends["u_dof"][end_ids]
    u = np.where(u_dof >= 0, z[np.maximum(u_dof, 0)], ends["u0"][end_ids])
    n_edges = ends["n_edges"][end_ids]
    j, beta = edge_and_beta(u, n_edges)
    edge3 = _edges_around(system, end_ids, j)
    W = np.stack([(1 - beta) ** 2 / 2, (1 + 2 * beta - 2 * beta**2) / 2, beta**2 / 2], 1)
    dW = np.stack([-(1 - beta), 1 - 2 * beta, beta], 1)
    x = z[: 3 * system.n_vertices].reshape(-1, 3)
    # q on the Catmull-Rom curve through x_{j-1}, x_j, x_{j+1}, x_{j+2}: it passes through the
    # vertices and is C1 in u, so sliding past a vertex has no kink (the rod's polyline would)
    vq = np.stack([system.edges[edge3[:, 0], 0], system.edges[edge3[:, 1], 0],
                   system.edges[edge3[:, 1], 1], system.edges[edge3[:, 2], 1]], 1)
    b2, b3 = beta**2, beta**3
    Wq = 0.5 * np.stack([-b3 + 2 * b2 - beta, 3 * b3 - 5 * b2 + 2, -3 * b3 + 4 * b2 + beta, b3 - b2], 1)
    dWq = 0.5 * np.stack([-3 * b2 + 4 * beta - 1, 9 * b2 - 10 * beta, -9 * b2 + 8 * beta + 1, 3 * b2 - 2 * beta], 1)
    q = np.einsum("ks,ksi->ki", Wq, x[vq])
    e = np.einsum("ks,ksi->ki", dWq, x[vq])  # dq/du
    m1, m2, t, length = frame["m1"], frame["m2"], frame["t"], frame["length"]
    m = np.einsum("ks,ksi->ki", W, m1[edge3])
    k = len(end_ids)
    eye = np.eye(3)
    slide = (u_dof >= 0)[:, None]
    Jq = np.zeros((k, 3, 22))
    for sl, col in enumerate((0, 6, 9, 15)):  # slots of x_{j-1}, x_j, x_{j+1}, x_{j+2}
        Jq[:, :, col:col + 3] = Wq[:, sl, None, None] * eye
    Jq[:, :, 21] = np.where(slide, e, 0.0)
    # d m1 / d e = -t m1^T / |e| under time-parallel transport; d m1 / d theta = m2
    Jm = np.zeros((k, 3, 22))
    for sl in range(3):
        ed = edge3[:, sl]
        dm_de = W[:, sl, None, None] * (-np.einsum("ki,kj->kij", t[ed], m1[ed]) / length[ed][:, None, None])
        Jm[:, :, 6 * sl: 6 * sl + 3] = -dm_de
        Jm[:, :, 6 * sl + 3: 6 * sl + 6] = dm_de
        Jm[:, :, 18 + sl] = W[:, sl, None] * m2[ed]
    Jm[:, :, 21] = np.where(slide, np.einsum("ks,ksi->ki", dW, m1[edge3]), 0.0)
    idx = _stencil(system, edge3, u_dof)
    ddWq = 0.5 * np.stack([-6 * beta + 4, 18 * beta - 10, -18 * beta + 8, 6 * beta - 2], 1)
    return {"q": q, "m": m, "idx": idx, "Jq": Jq, "Jm": Jm, "edge": ends["first_edge"][end_ids] + j, "beta": beta, "u": u,
            "second": {"W": W, "dW": dW, "dWq": dWq, "slide": slide[:, 0],
                       "ddq": np.einsum("ks,ksi->ki", ddWq, x[vq]),
                       "ddm": m1[edge3[:, 0]] - 2 * m1[edge3[:, 1]] + m1[edge3[:, 2]],
                       "m1": m1[edge3], "m2": m2[edge3], "t": t[edge3], "length": length[edge3]}}


def end_second_derivatives(kin: dict, c_q: np.ndarray, c_m: np.ndarray) -> np.ndarray:
    """(k, 22, 22): c_q . d2 q + c_m . d2 m over the stencil of :func:`end_kinematics` (``kin``),
    for force vectors c_q, c_m (k, 3) (a residual times its weight): the terms Gauss-Newton
    leaves out, through u (the curve's and the blend's second derivatives, and their mixed
    derivatives with the positions and the twist angles) and through theta (d2 m1/dtheta2 =
    -m1, d m2/dx under time-parallel transport); the x-x derivatives of m are left out."""
    sd = kin["second"]
    k = len(c_q)
    H = np.zeros((k, 22, 22))
    slide = sd["slide"].astype(float)
    H[:, 21, 21] = slide * (np.einsum("ki,ki->k", c_q, sd["ddq"]) + np.einsum("ki,ki->k", c_m, sd["ddm"]))
    for sl, col in enumerate((0, 6, 9, 15)):  # the curve's points
        H[:, 21, col:col + 3] += slide[:, None] * sd["dWq"][:, sl, None] * c_q
    for sl in range(3):
        m1, m2, t, ln = sd["m1"][:, sl], sd["m2"][:, sl], sd["t"][:, sl], sd["length"][:, sl]
        ct = np.einsum("ki,ki->k", c_m, t) / ln
        first, second = slice(6 * sl, 6 * sl + 3), slice(6 * sl + 3, 6 * sl + 6)
        du_x = slide[:, None] * sd["dW"][:, sl, None] * (-ct[:, None] * m1)  # d2 m / du dx_second
        H[:, 21, second] += du_x
        H[:, 21, first] -= du_x
        H[:, 21, 18 + sl] += slide * sd["dW"][:, sl] * np.einsum("ki,ki->k", c_m, m2)
        H[:, 18 + sl, 18 + sl] -= sd["W"][:, sl] * np.einsum("ki,ki->k", c_m, m1)
        th_x = sd["W"][:, sl, None] * (-ct[:, None] * m2)  # d2 m / dtheta dx_second
        H[:, 18 + sl, second] += th_x
        H[:, 18 + sl, first] -= th_x
    upper = H.copy()
    diag = np.einsum("kii->ki", upper).copy()
    H = upper + upper.transpose(0, 2, 1)
    idx = np.arange(22)
    H[:, idx, idx] = diag
    return H


def _edges_around(system, end_ids: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Global ids (k, 3) of the edges j-1, j, j+1 of each end's rod (the last one repeated at
    the rod's ends)."""
    first = system.ends["first_edge"][end_ids]
    n_edges = system.ends["n_edges"][end_ids]
    return first[:, None] + np.clip(j[:, None] + np.array([-1, 0, 1]), 0, (n_edges - 1)[:, None])


def _stencil(system, edge3: np.ndarray, u_dof: np.ndarray) -> np.ndarray:
    """DOF ids (k, 22) of ends on the edges edge3: x of the edges' end vertices (18), theta of
    the edges (3), u (-1 for an end that does not slide)."""
    k = len(edge3)
    vx = system.edges[edge3].reshape(k, 6)
    return np.concatenate([(3 * vx[:, :, None] + np.arange(3)).reshape(k, 18),
                           system.theta_offset + edge3, u_dof[:, None]], 1)


def connection_stencils(system) -> list[np.ndarray]:
    """The DOF ids (k, 44) of every connection for every pair of edges its two ends can reach
    within their notches (a fixed end: its own edge): the couplings E_q can ever have, so that
    the Hessian's sparsity pattern is known before the first step."""
    con = system.connections
    ends = system.ends
    if len(con["ends"]) == 0:
        return []
    reach = []
    for col in range(2):
        e = con["ends"][:, col]
        slide = ends["u_dof"][e] >= 0
        lo = np.where(slide, ends["lo"][e], ends["u0"][e])
        hi = np.where(slide, ends["hi"][e], ends["u0"][e])
        j_lo, _ = edge_and_beta(lo, ends["n_edges"][e])
        j_hi, _ = edge_and_beta(hi, ends["n_edges"][e])
        reach.append((e, j_lo, j_hi - j_lo))
    out = []
    (ea, ja, na), (eb, jb, nb) = reach
    for da in range(int(na.max()) + 1):
        for db in range(int(nb.max()) + 1):
            k = (na >= da) & (nb >= db)
            sa = _stencil(system, _edges_around(system, ea[k], ja[k] + da), ends["u_dof"][ea[k]])
            sb = _stencil(system, _edges_around(system, eb[k], jb[k] + db), ends["u_dof"][eb[k]])
            out.append(np.concatenate([sa, sb], 1))
    return out


def connection_terms(terms, system, z: np.ndarray, frame: dict) -> None:
    """Add E_q of every connection."""
    con = system.connections
    if len(con["ends"]) == 0:
        return
    a = end_kinematics(system, z, frame, con["ends"][:, 0])
    b = end_kinematics(system, z, frame, con["ends"][:, 1])
    t = con["offset"][:, None]
    r1 = b["q"] - a["q"] - t * a["m"]
    r2 = a["q"] - b["q"] + t * b["m"]
    r3 = a["m"] - b["m"]
    tt = t[:, :, None]
    J1 = np.concatenate([-a["Jq"] - tt * a["Jm"], b["Jq"]], 2)
    J2 = np.concatenate([a["Jq"], -b["Jq"] + tt * b["Jm"]], 2)
    J3 = np.concatenate([a["Jm"], -b["Jm"]], 2)
    jac = np.concatenate([J1, J2, J3], 1)  # (k, 9, 16)
    res = np.concatenate([r1, r2, r3], 1)
    l1, l2 = con["lambda1"][:, None], con["lambda2"][:, None]
    w = np.concatenate([np.repeat(2 * l1, 6, 1), np.repeat(2 * l2, 3, 1)], 1)
    energy = 0.5 * np.sum(w * res**2)
    g = np.einsum("kr,kr,kri->ki", w, res, jac)
    h = gauss_newton(jac, w)
    idx = np.concatenate([a["idx"], b["idx"]], 1)
    terms.add("connections", energy, idx, g, h)
    w1, w2 = 2 * l1, 2 * l2
    corr = np.zeros_like(h)
    corr[:, :22, :22] = end_second_derivatives(a, w1 * (r2 - r1), -t * w1 * r1 + w2 * r3)
    corr[:, 22:, 22:] = end_second_derivatives(b, w1 * (r1 - r2), t * w1 * r2 - w2 * r3)
    terms.add_correction("connections", idx, corr)


def connection_gaps(system, z: np.ndarray, frame: dict) -> np.ndarray:
    """Residual gap |q_b - q_a - t m_a| of every connection (m): how well screws hold."""
    con = system.connections
    if len(con["ends"]) == 0:
        return np.zeros(0)
    a = end_kinematics(system, z, frame, con["ends"][:, 0])
    b = end_kinematics(system, z, frame, con["ends"][:, 1])
    return np.linalg.norm(b["q"] - a["q"] - con["offset"][:, None] * a["m"], axis=1)
