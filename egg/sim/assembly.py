"""Scatter of local gradients and Hessian blocks into global vectors and sparse matrices.

Every energy term works on small local stencils (an edge, a vertex with its two edges, a
connection) and returns, per stencil, the global degree-of-freedom ids, the local gradient and
the local Hessian block. This module adds them up (scipy.sparse COO, duplicates summed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp


@dataclass
class Terms:
    """Accumulator of energy (J), gradient (J per DOF unit) and Hessian triplets."""

    ndof: int
    energy: float = 0.0
    grad: np.ndarray = None  # type: ignore[assignment]
    rows: list = field(default_factory=list)
    cols: list = field(default_factory=list)
    vals: list = field(default_factory=list)
    parts: dict = field(default_factory=dict)
    want_hessian: bool = True

    def __post_init__(self):
        if self.grad is None:
            self.grad = np.zeros(self.ndof)

    def add(self, name: str, energy: float, idx: np.ndarray | None = None,
            g_loc: np.ndarray | None = None, h_loc: np.ndarray | None = None) -> None:
        """Add a term: idx (k, m) DOF ids, g_loc (k, m), h_loc (k, m, m)."""
        self.energy += float(energy)
        self.parts[name] = self.parts.get(name, 0.0) + float(energy)
        if idx is None or idx.size == 0:
            return
        np.add.at(self.grad, idx.ravel(), g_loc.ravel())
        if h_loc is not None and self.want_hessian:
            m = idx.shape[1]
            self.rows.append(np.repeat(idx, m, axis=1).ravel())
            self.cols.append(np.tile(idx, (1, m)).ravel())
            self.vals.append(h_loc.ravel())

    def hessian(self) -> sp.csr_matrix:
        """The assembled symmetric Hessian (ndof, ndof) as CSR."""
        if not self.rows:
            return sp.csr_matrix((self.ndof, self.ndof))
        rows = np.concatenate(self.rows)
        cols = np.concatenate(self.cols)
        vals = np.concatenate(self.vals)
        return sp.coo_matrix((vals, (rows, cols)), shape=(self.ndof, self.ndof)).tocsr()


def gauss_newton(jac: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Local Gauss-Newton blocks ``sum_r w_r J_r^T J_r``.

    jac: (k, r, m) residual Jacobians; weights: (k, r) or (r,). Returns (k, m, m).
    """
    w = np.broadcast_to(weights, jac.shape[:2])
    return np.matmul((jac * w[:, :, None]).transpose(0, 2, 1), jac)
