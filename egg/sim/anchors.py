"""Supports (anchors): a point and a tangent plane held at a connection (TOG 2020, E_a).

    E_a = l1 |q - q_a|^2 + l2 |m - m_a|^2

q is the rod's point at the support, m its material normal m1, q_a and m_a the support's
point and the unit normal of its tangent plane. Gauss-Newton Hessian, plus the correction
through u and theta of :func:`egg.sim.connections.end_second_derivatives`.
"""

from __future__ import annotations

import numpy as np

from .assembly import gauss_newton
from .connections import end_kinematics, end_second_derivatives


def anchor_terms(terms, system, z: np.ndarray, frame: dict, targets: dict | None = None) -> None:
    """Add E_a of every support. ``targets`` may override point/normal (continuation) and
    give ``active`` (one bool per anchor): an inactive anchor holds nothing (weight 0)."""
    anc = system.anchors
    if len(anc["end"]) == 0:
        return
    tg = targets or anc
    k = end_kinematics(system, z, frame, anc["end"])
    hp = anc["has_point"][:, None].astype(float)
    hn = anc["has_normal"][:, None].astype(float)
    r1 = (k["q"] - tg["point"]) * hp
    r2 = (k["m"] - tg["normal"]) * hn
    J1 = k["Jq"] * hp[:, :, None]
    J2 = k["Jm"] * hn[:, :, None]
    jac = np.concatenate([J1, J2], 1)
    res = np.concatenate([r1, r2], 1)
    w = np.concatenate([np.repeat(2 * anc["lambda1"][:, None], 3, 1),
                        np.repeat(2 * anc["lambda2"][:, None], 3, 1)], 1)
    if tg.get("active") is not None:
        w = w * np.asarray(tg["active"], float)[:, None]
    energy = 0.5 * np.sum(w * res**2)
    g = np.einsum("kr,kr,kri->ki", w, res, jac)
    terms.add("supports", energy, k["idx"], g, gauss_newton(jac, w))
    terms.add_correction("supports", k["idx"], end_second_derivatives(k, w[:, :3] * r1, w[:, 3:] * r2))
