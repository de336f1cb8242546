"""Self-weight (and external point loads): lumped vertex masses in a uniform field (SCF 2020, Section 5: F_G ~ f^3).

E_g = - sum_i m_i g . x_i with m_i = rho A (l_{i-1} + l_i) / 2 (kg) and g in m/s^2. Linear in
the positions: constant gradient, zero Hessian.
"""

from __future__ import annotations

import numpy as np


def gravity_terms(terms, system, z: np.ndarray, load: float = 1.0) -> None:
    """Add E_g and the external vertex loads (E = -F . x), scaled by ``load`` in [0, 1]."""
    g = np.asarray(system.gravity, float) * load
    ext = getattr(system, "loads", None)
    has_ext = ext is not None and np.any(ext)
    if not np.any(g) and not has_ext:
        return
    n = system.n_vertices
    x = z[: 3 * n].reshape(-1, 3)
    f = system.mass[:, None] * g[None, :]  # (n, 3) weights, N
    if has_ext:
        f = f + load * ext
    energy = -float(np.sum(f * x))
    idx = np.arange(3 * n).reshape(n, 3)
    terms.add("gravity", energy, idx, -f, None)
