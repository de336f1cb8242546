"""Scatter of local gradients and Hessian blocks into global vectors and sparse matrices.

Every energy term works on small local stencils (an edge, a vertex with its two edges, a
connection) and returns, per stencil, the global degree-of-freedom ids, the local gradient and
the local Hessian block. This module adds the gradients up and keeps the Hessian blocks as they
are: :class:`egg.sim.linear.HessianPattern` scatters them into a fixed sparse pattern, and
:meth:`Terms.hessian` builds a scipy.sparse matrix (COO, duplicates summed) for checks. A DOF
id of -1 marks a stencil slot that is not a DOF (its gradient and Hessian entries are zero).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


@dataclass
class Terms:
    """Accumulator of energy (J), gradient (J per DOF unit) and Hessian blocks
    ``(name, idx (k, m), h_loc (k, m, m))``."""

    ndof: int
    energy: float = 0.0
    grad: np.ndarray = None  # type: ignore[assignment]
    blocks: list = field(default_factory=list)
    parts: dict = field(default_factory=dict)
    want_hessian: bool = True

    def __post_init__(self):
        if self.grad is None:
            self.grad = np.zeros(self.ndof)

    def add(self, name: str, energy: float, idx: np.ndarray | None = None,
            g_loc: np.ndarray | None = None, h_loc: np.ndarray | None = None) -> None:
        """Add a term: idx (k, m) DOF ids (-1: no DOF), g_loc (k, m), h_loc (k, m, m)."""
        self.energy += float(energy)
        self.parts[name] = self.parts.get(name, 0.0) + float(energy)
        if idx is None or idx.size == 0:
            return
        flat = idx.ravel()
        ok = flat >= 0
        np.add.at(self.grad, flat[ok], g_loc.ravel()[ok])
        if h_loc is not None and self.want_hessian:
            self.blocks.append((name, idx, h_loc))

    def hessian(self) -> sp.csr_matrix:
        """The assembled symmetric Hessian (ndof, ndof) as CSR."""
        rows, cols, vals = [], [], []
        for _, idx, h in self.blocks:
            m = idx.shape[1]
            r = np.repeat(idx, m, axis=1).ravel()
            c = np.tile(idx, (1, m)).ravel()
            ok = (r >= 0) & (c >= 0)
            rows.append(r[ok])
            cols.append(c[ok])
            vals.append(h.ravel()[ok])
        if not rows:
            return sp.csr_matrix((self.ndof, self.ndof))
        return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(self.ndof, self.ndof)).tocsr()


def gauss_newton(jac: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Local Gauss-Newton blocks ``sum_r w_r J_r^T J_r``.

    jac: (k, r, m) residual Jacobians; weights: (k, r) or (r,). Returns (k, m, m).
    """
    w = np.broadcast_to(weights, jac.shape[:2])
    return np.matmul((jac * w[:, :, None]).transpose(0, 2, 1), jac)
