"""Sliding of a connection along a lamella in its notch (TOG 2020, Section 5).

A sliding connection end sits at the coordinate ``u = j + beta`` of its rod (edge j, barycentric
beta in [0, 1)); when u crosses a vertex the end is re-projected onto the neighbouring edge,
which here is simply ``j = floor(u)``. Two energies act on u, both with exact first and second
derivatives (functions of one variable):

    E_p = w [(mu log(eps + beta))^2 + (mu log(eps + 1 - beta))^2]      pseudo-friction
    E_n = w [(0.1 log(u - u_lo))^2 + (0.1 log(u_hi - u))^2]            notch barrier,
          each term active only within one edge of its bound (u in edge units)

with mu = 0.1 and eps = 1e-4 (the paper's values). The paper does not state the units of its
weights; ours is ``w = B1 l / (0.848 L^2)`` per rod (B1 easy bending stiffness, l edge length,
L rod length): with mu = 0.1 the energy barrier at a vertex (0.848 w) equals the work of the
rod's bending force scale B1 / L^2 over one edge, so sliding past a vertex needs a driving force
of that order; the barrier grows with mu^2 (mu = 0.01: slides freely, mu = 1: nearly stuck).
"""

from __future__ import annotations

import numpy as np

from .limits import MAX_FRICTION_MU

FRICTION_MU = 0.1
FRICTION_EPS = 1e-4
NOTCH_WEIGHT = 0.1

#: physical friction coefficients (static, sliding) measured in SCF 2020, Table 1 (poplar plywood)
FRICTION_COEFFICIENTS = {
    "plywood-plywood": (0.436, 0.273),
    "ptfe-ptfe": (0.163, 0.091),
    "plywood-steel": (0.252, 0.203),
}

#: pseudo-friction presets: mu of E_p. "paper" is the TOG 2020 value; the contact presets use
#: the sliding coefficient of the contact as mu (a heuristic calibration: the paper gives none).
FRICTION_PRESETS = {
    "free": 0.01,
    "paper": FRICTION_MU,
    **{name: sliding for name, (_, sliding) in FRICTION_COEFFICIENTS.items()},
    "stuck": 1.0,
}


def friction_mu(preset_or_value) -> float:
    """mu (dimensionless, 0..10) from a preset name or a number; anything else is a one-line error."""
    import math

    from ..errors import EggValueError

    if isinstance(preset_or_value, bool):
        mu = math.nan
    elif isinstance(preset_or_value, (int, float)):
        mu = float(preset_or_value)
    else:
        key = str(preset_or_value).strip().lower()
        if key in FRICTION_PRESETS:
            return FRICTION_PRESETS[key]
        try:
            mu = float(key)
        except ValueError:
            raise EggValueError(
                f"unknown friction {preset_or_value!r}; use a number or one of {', '.join(FRICTION_PRESETS)}"
            ) from None
    if not (math.isfinite(mu) and 0.0 <= mu <= MAX_FRICTION_MU):
        raise EggValueError(f"friction {preset_or_value!r} must be a number from 0 to {MAX_FRICTION_MU:g} or one "
                            f"of {', '.join(FRICTION_PRESETS)}; e.g. --friction paper")
    return mu


def edge_and_beta(u: np.ndarray, n_edges: np.ndarray):
    """Edge index (local to the rod) and barycentric coordinate of coordinates u."""
    j = np.clip(np.floor(u).astype(int), 0, n_edges - 1)
    return j, u - j


def pseudo_friction(beta: np.ndarray, mu: float, eps: float):
    """E_p / w and its first and second derivatives with respect to beta."""
    a, b = eps + beta, eps + 1.0 - beta
    la, lb = np.log(a), np.log(b)
    m2 = mu * mu
    e = m2 * (la**2 + lb**2)
    d1 = 2 * m2 * (la / a - lb / b)
    d2 = 2 * m2 * ((1 - la) / a**2 + (1 - lb) / b**2)
    return e, d1, d2


def notch_barrier(d: np.ndarray):
    """One side of E_n / w as a function of the distance d > 0 to the bound (edge units).

    (0.1 log d)^2 for d < 1, zero beyond (C1 at d = 1); +inf for d <= 0.
    """
    c2 = NOTCH_WEIGHT**2
    active = d < 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ld = np.log(np.where(d > 0, d, 1.0))
        e = np.where(active, c2 * ld**2, 0.0)
        d1 = np.where(active, 2 * c2 * ld / d, 0.0)
        d2 = np.where(active, 2 * c2 * (1 - ld) / d**2, 0.0)
    e = np.where(d > 0, e, np.inf)
    return e, d1, d2


#: Within BETA_CLAMP of a vertex E_p is replaced by the parabola that matches its value and
#: slope at BETA_CLAMP and has zero slope at the vertex (C1 everywhere). The paper's formula
#: has a spike of width eps at every vertex whose slope, 2 mu^2 |log eps| / eps, is ~1e4 times
#: the slope inside the edge: for a Newton method with line search it is a trap (a connection
#: can never pass a vertex). Smoothed, E_p keeps the paper's bowl inside each edge (minimum at
#: mid-edge: the resistance that acts like friction, of largest slope ~120 mu^2 w per edge) and
#: only a low hump at the vertex, so the end passes onto the neighbouring edge (the
#: re-projection) when the force on it exceeds that resistance.
BETA_CLAMP = 0.05


def pseudo_friction_smoothed(beta: np.ndarray, mu: float, eps: float):
    """E_p / w with the vertex spike smoothed (see BETA_CLAMP): value, slope and curvature
    (negative on the hump: :func:`sliding_terms` keeps that part apart as a correction)."""
    d = BETA_CLAMP
    b = np.minimum(beta, 1.0 - beta)      # distance to the nearer vertex
    sgn = np.where(beta <= 0.5, 1.0, -1.0)
    e, g, h = pseudo_friction(np.maximum(b, d), mu, eps)  # at b (>= d), as if beta = b
    fd, gd, _ = pseudo_friction(np.array([d]), mu, eps)
    near = b < d
    e = np.where(near, fd[0] + gd[0] * (b**2 - d**2) / (2 * d), e)
    g = np.where(near, gd[0] * b / d, g)
    h = np.where(near, gd[0] / d, h)
    return e, sgn * g, h


def sliding_terms(terms, u: np.ndarray, dof: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  n_edges: np.ndarray, weight: np.ndarray, mu: float, eps: float) -> None:
    """Add E_p and E_n of the sliding ends (u, dof, bounds, rod edge counts, weights w in J)."""
    if len(u) == 0:
        return
    _, beta = edge_and_beta(u, n_edges)
    ep, gp, hp = pseudo_friction_smoothed(beta, mu, eps)
    el, gl, hl = notch_barrier(u - lo)
    eh, gh, hh = notch_barrier(hi - u)
    energy = np.sum(weight * (ep + el + eh))
    g = weight * (gp + gl - gh)
    h = weight * (hp + hl + hh)
    # the hump at a vertex (h < 0) is left out of the Hessian far from equilibrium (a shift of
    # the whole matrix would be needed instead) and added near it (a correction)
    kept = np.maximum(h, 0.0)
    terms.add("sliding", energy, dof[:, None], g[:, None], kept[:, None, None])
    hump = h < kept
    if np.any(hump):
        terms.add_correction("sliding", dof[hump, None], (h - kept)[hump, None, None])
