"""The total energy E = E_r (DER) + E_q + E_a + E_n + E_p + E_g and its derivatives.

TOG 2020, Section 5. A :class:`FrameState` holds the reference frames adapted to the current
configuration; :func:`evaluate` transports them in time to the trial configuration z (Bergou
2010), so the returned gradient is exact at z and the returned frames become the new state when
the step is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .anchors import anchor_terms
from .assembly import Terms
from .connections import connection_terms
from .frames import edge_vectors, material_frame, reference_twist, transport_in_time
from .gravity import gravity_terms
from .rods import bend_twist_state, bend_twist_terms, stretch_terms
from .sliding import sliding_terms


@dataclass
class FrameState:
    """Reference directors d1 (m, 3), tangents t (m, 3) and reference twist (b,)."""

    d1: np.ndarray
    t: np.ndarray
    ref_twist: np.ndarray


def initial_frames(system) -> FrameState:
    x = system.x0
    _, _, t = edge_vectors(x, system.edges)
    be = system.bend_edges
    tw = reference_twist(system.d1[be[:, 0]], system.d1[be[:, 1]], t[be[:, 0]], t[be[:, 1]])
    return FrameState(system.d1.copy(), t, tw)


def frame_at(system, z: np.ndarray, prev: FrameState) -> dict:
    """Frames, material directors, curvature state and twist at configuration z."""
    x = z[: 3 * system.n_vertices].reshape(-1, 3)
    e, length, t = edge_vectors(x, system.edges)
    d1 = transport_in_time(prev.d1, prev.t, t)
    be = system.bend_edges
    ref = reference_twist(d1[be[:, 0]], d1[be[:, 1]], t[be[:, 0]], t[be[:, 1]], prev.ref_twist)
    theta = z[system.theta_offset: system.u_offset]
    m1, m2 = material_frame(d1, t, theta)
    twist = theta[be[:, 1]] - theta[be[:, 0]] + ref
    return {"x": x, "t": t, "length": length, "d1": d1, "ref": ref, "theta": theta,
            "m1": m1, "m2": m2, "twist": twist}


def evaluate(system, z: np.ndarray, prev: FrameState, hessian: bool = True,
             load: float = 1.0, targets: dict | None = None, project_stretch: bool = False):
    """Energy (J), gradient and (optionally) sparse Hessian at z.

    Returns (terms, frame, new FrameState). ``load`` scales gravity, ``targets`` overrides the
    support targets (both for continuation).
    """
    fr = frame_at(system, z, prev)
    terms = Terms(system.ndof, want_hessian=hessian)
    stretch_terms(terms, fr["x"], system.edges, system.rest, system.EA, project=project_stretch)
    if len(system.bends):
        st = bend_twist_state(fr["t"], fr["length"], fr["m1"], fr["m2"], system.bend_edges)
        fr["kappa"] = st["kappa"]
        bend_twist_terms(terms, st, fr["twist"], system.bends, system.bend_edges,
                         system.theta_offset, system.voronoi, system.B1, system.B2, system.GJ,
                         system.kappa_bar, system.twist_bar)
    connection_terms(terms, system, z, fr)
    anchor_terms(terms, system, z, fr, targets)
    ends = system.ends
    slide = ends["u_dof"] >= 0
    if np.any(slide):
        sliding_terms(terms, z[ends["u_dof"][slide]], ends["u_dof"][slide], ends["lo"][slide],
                      ends["hi"][slide], ends["n_edges"][slide], ends["energy_scale"][slide],
                      system.friction_mu, system.friction_eps)
    gravity_terms(terms, system, z, load)
    return terms, fr, FrameState(fr["d1"], fr["t"], fr["ref"])
