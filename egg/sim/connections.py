"""Connections (screws) between two lamellas: the common normal, offset by the thickness.

TOG 2020, Section 5, energy E_q. A connection joins the point q_a of rod a and q_b of rod b
(each at a coordinate u on its rod, fixed or sliding). The screw is the common normal:

    E_q = l1 |q_b - q_a - t m_a|^2 + l1 |q_a - q_b + t m_b|^2 + l2 |m_a - m_b|^2

where m is the material normal m1 at the point (blended between edge midpoints, see
:func:`end_kinematics`) and t the distance of the two centrelines (the thickness). Rotation about the screw is free. (The paper writes the same
with the angle between the normals; |m_a - m_b|^2 = 2 - 2 cos(angle) ~ angle^2 is smooth.)
Hessian: Gauss-Newton, exact at a satisfied connection.
"""

from __future__ import annotations

import numpy as np

from .assembly import gauss_newton
from .sliding import edge_and_beta


def end_kinematics(system, z: np.ndarray, frame: dict, end_ids: np.ndarray) -> dict:
    """Position q, normal m and their Jacobians for the given connection ends.

    q = (1 - beta) x_j + beta x_{j+1} on edge j. The normal blends the material normals m1 of
    the two edges whose midpoints enclose the end, linearly in u (the edge's own m1 at its
    midpoint), so that it does not jump when the end passes a vertex (a jump would make the
    energy discontinuous for the line search). Returns q (k, 3), m (k, 3), idx (k, 12) global
    DOF ids [x_v, x_v+1, x_v+2 (9), theta_k0, theta_k1, u], Jq and Jm (k, 3, 12). Ends that do
    not slide get a zero u column.
    """
    ends = system.ends
    u_dof = ends["u_dof"][end_ids]
    u = np.where(u_dof >= 0, z[np.maximum(u_dof, 0)], ends["u0"][end_ids])
    n_edges = ends["n_edges"][end_ids]
    j, beta = edge_and_beta(u, n_edges)
    first = ends["first_edge"][end_ids]
    # the pair of edges (k0, k1 = k0 + 1) and blend weights of the normal
    low = beta < 0.5
    k0 = np.where(low, j - 1, j)
    w1 = np.where(low, 0.5 + beta, beta - 0.5)
    dw = np.ones_like(beta)  # d w1 / d u
    at_start, at_end = k0 < 0, k0 > n_edges - 2
    k0 = np.clip(k0, 0, n_edges - 2)
    w1 = np.where(at_start, 0.0, np.where(at_end, 1.0, w1))
    dw = np.where(at_start | at_end, 0.0, dw)
    w0 = 1.0 - w1
    e0, e1 = first + k0, first + k0 + 1
    v0 = system.edges[e0, 0]
    own = j - k0  # 0: q lies on edge k0, 1: on edge k1
    x = z[: 3 * system.n_vertices].reshape(-1, 3)
    va, vb = v0 + own, v0 + own + 1
    e = x[vb] - x[va]
    q = (1 - beta)[:, None] * x[va] + beta[:, None] * x[vb]
    m1, m2, t, length = frame["m1"], frame["m2"], frame["t"], frame["length"]
    m = w0[:, None] * m1[e0] + w1[:, None] * m1[e1]
    k = len(end_ids)
    eye = np.eye(3)
    Jq = np.zeros((k, 3, 12))
    # q: vertex (own) gets 1 - beta, vertex (own + 1) gets beta
    for which in (0, 1):
        m_sel = own == which
        Jq[m_sel, :, 3 * which: 3 * which + 3] = (1 - beta[m_sel])[:, None, None] * eye
        Jq[m_sel, :, 3 * which + 3: 3 * which + 6] = beta[m_sel][:, None, None] * eye
    Jq[:, :, 11] = np.where(u_dof[:, None] >= 0, e, 0.0)
    # d m1 / d e = -t m1^T / |e| under time-parallel transport; d m1 / d theta = m2
    Jm = np.zeros((k, 3, 12))
    for slot, (edge, w) in enumerate(((e0, w0), (e1, w1))):
        dm_de = -np.einsum("ki,kj->kij", t[edge], m1[edge]) / length[edge][:, None, None]
        Jm[:, :, 3 * slot: 3 * slot + 3] -= w[:, None, None] * dm_de
        Jm[:, :, 3 * slot + 3: 3 * slot + 6] += w[:, None, None] * dm_de
        Jm[:, :, 9 + slot] = w[:, None] * m2[edge]
    Jm[:, :, 11] = np.where(u_dof[:, None] >= 0, dw[:, None] * (m1[e1] - m1[e0]), 0.0)
    idx = np.concatenate([3 * v0[:, None] + np.arange(9), (system.theta_offset + e0)[:, None],
                          (system.theta_offset + e1)[:, None], np.maximum(u_dof, 0)[:, None]], 1)
    return {"q": q, "m": m, "idx": idx, "Jq": Jq, "Jm": Jm, "edge": first + j, "beta": beta, "u": u}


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


def connection_gaps(system, z: np.ndarray, frame: dict) -> np.ndarray:
    """Residual gap |q_b - q_a - t m_a| of every connection (m): how well screws hold."""
    con = system.connections
    if len(con["ends"]) == 0:
        return np.zeros(0)
    a = end_kinematics(system, z, frame, con["ends"][:, 0])
    b = end_kinematics(system, z, frame, con["ends"][:, 1])
    return np.linalg.norm(b["q"] - a["q"] - con["offset"][:, None] * a["m"], axis=1)
