"""Self-weight: lumped vertex masses in a uniform field (SCF 2020, Section 5: F_G ~ f^3).

E_g = - sum_i m_i g . x_i with m_i = rho A (l_{i-1} + l_i) / 2 (kg) and g in m/s^2. Linear in
the positions: constant gradient, zero Hessian.
"""

from __future__ import annotations

import numpy as np


def gravity_terms(terms, system, z: np.ndarray, load: float = 1.0) -> None:
    """Add E_g, scaled by ``load`` in [0, 1] (continuation)."""
    g = np.asarray(system.gravity, float) * load
    if not np.any(g):
        return
    n = system.n_vertices
    x = z[: 3 * n].reshape(-1, 3)
    f = system.mass[:, None] * g[None, :]  # (n, 3) weights, N
    energy = -float(np.sum(f * x))
    idx = np.arange(3 * n).reshape(n, 3)
    terms.add("gravity", energy, idx, -f, None)
