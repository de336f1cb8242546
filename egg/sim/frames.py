"""Frames of a discrete rod: tangents, parallel transport, material frames, reference twist.

Discrete elastic rods (Bergou et al. 2008, "Discrete Elastic Rods", and Bergou et al. 2010,
"Discrete Viscous Threads", Section 4): every edge ``e_j = x_{j+1} - x_j`` carries an
orthonormal reference frame ``(t_j, d1_j, d2_j)`` that is carried along in *time* by parallel
transport when the centreline moves, and a material frame ``(t_j, m1_j, m2_j)`` rotated from it
by the twist angle ``theta_j``. The reference twist ``m_ref_i`` at an interior vertex is the angle
between ``d1_{i-1}`` transported in *space* onto edge ``i`` and ``d1_i``.

All functions are stateless and vectorised over rows: ``(k, 3)`` arrays of unit vectors.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import tol


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def edge_vectors(x: np.ndarray, edges: np.ndarray):
    """Edge vectors, lengths and unit tangents.

    x: (n, 3) vertex positions, metres; edges: (m, 2) vertex ids.
    Returns e (m, 3) metres, length (m,) metres, t (m, 3) unit.
    """
    e = x[edges[:, 1]] - x[edges[:, 0]]
    length = np.linalg.norm(e, axis=1)
    return e, length, e / length[:, None]


def parallel_transport(u: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    """Transport vectors ``u`` from tangent ``t1`` to ``t2`` by the rotation about ``t1 x t2``.

    The minimal rotation taking t1 to t2 (Bergou 2008, Section 4.1). u, t1, t2: (k, 3).
    """
    b = np.cross(t1, t2)
    nb = np.linalg.norm(b, axis=1)
    out = u.copy()
    ok = nb > tol.sim_parallel
    if np.any(ok):
        n = b[ok] / nb[ok, None]
        a1, a2 = t1[ok], t2[ok]
        uu = u[ok]
        p1 = np.cross(a1, n)
        p2 = np.cross(a2, n)
        out[ok] = (
            _dot(uu, a1)[:, None] * a2 + _dot(uu, n)[:, None] * n + _dot(uu, p1)[:, None] * p2
        )
    return out


def orthonormalise(d1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Project ``d1`` onto the plane normal to ``t`` and normalise (removes round-off drift)."""
    d1 = d1 - _dot(d1, t)[:, None] * t
    return d1 / np.linalg.norm(d1, axis=1)[:, None]


def transport_in_time(d1_old: np.ndarray, t_old: np.ndarray, t_new: np.ndarray) -> np.ndarray:
    """Reference director ``d1`` after the tangents moved from ``t_old`` to ``t_new``.

    Time-parallel transport (Bergou 2010, Section 4.2): the reference frame follows the edge
    without spinning about it, which makes the energy gradients of ``rods`` exact.
    """
    return orthonormalise(parallel_transport(d1_old, t_old, t_new), t_new)


def material_frame(d1: np.ndarray, t: np.ndarray, theta: np.ndarray):
    """Material directors ``m1 = cos(theta) d1 + sin(theta) d2``, ``m2 = -sin d1 + cos d2``.

    m1 is the lamella normal (thickness direction), m2 its width direction; theta in radians.
    """
    d2 = np.cross(t, d1)
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    return c * d1 + s * d2, -s * d1 + c * d2


def reference_twist(d1e: np.ndarray, d1f: np.ndarray, te: np.ndarray, tf: np.ndarray,
                    previous: np.ndarray | None = None) -> np.ndarray:
    """Signed angle (radians) from ``d1e`` transported onto edge f to ``d1f``, about ``tf``.

    ``previous`` keeps the value continuous across the +-pi wrap (Bergou 2010, Section 4.3).
    """
    p = parallel_transport(d1e, te, tf)
    angle = np.arctan2(_dot(np.cross(p, d1f), tf), _dot(p, d1f))
    if previous is not None:
        angle = angle + 2.0 * np.pi * np.round((previous - angle) / (2.0 * np.pi))
    return angle


def initial_director(t: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """A reference director ``d1`` per edge: ``normal`` projected normal to ``t``.

    t: (m, 3) unit tangents; normal: (m, 3) or (3,) preferred lamella normals. Where the
    normal is parallel to the tangent an arbitrary perpendicular is used.
    """
    normal = np.broadcast_to(np.asarray(normal, float), t.shape).copy()
    d = normal - _dot(normal, t)[:, None] * t
    bad = np.linalg.norm(d, axis=1) < tol.sim_normal_along_tangent
    if np.any(bad):
        alt = np.where(np.abs(t[bad, 0:1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        d[bad] = alt - _dot(alt, t[bad])[:, None] * t[bad]
    return d / np.linalg.norm(d, axis=1)[:, None]
