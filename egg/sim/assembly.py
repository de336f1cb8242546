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

#: the end of the names of Hessian blocks that complete a term's positive semi-definite
#: (Gauss-Newton or projected) Hessian towards the exact one: the solver adds them near
#: equilibrium (:func:`egg.sim.solver.solve`)
CORRECTION = " correction"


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

    def add_correction(self, name: str, idx: np.ndarray, h_loc: np.ndarray) -> None:
        """Add the blocks (no energy, no gradient) that make term ``name``'s Hessian exact,
        kept apart as ``name + CORRECTION``."""
        if self.want_hessian and idx.size:
            self.blocks.append((name + CORRECTION, idx, h_loc))

    def semidefinite_blocks(self, keep: tuple = ()) -> list:
        """The blocks without the corrections (except those of the terms in ``keep``): the
        Gauss-Newton and projected Hessian, positive semi-definite."""
        return [b for b in self.blocks if not b[0].endswith(CORRECTION) or b[0][: -len(CORRECTION)] in keep]

    def hessian(self, blocks: list | None = None) -> sp.csr_matrix:
        """The assembled symmetric Hessian (ndof, ndof) as CSR (of ``blocks``, default all)."""
        rows, cols, vals = [], [], []
        for _, idx, h in self.blocks if blocks is None else blocks:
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
