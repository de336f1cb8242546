"""The linear algebra of a Newton step: (H + lambda D) d = -g on the free DOFs.

:class:`HessianPattern` keeps the lower triangle of the free-DOF Hessian in a fixed compressed
sparse column (CSC) pattern and scatters the energy terms' local blocks into it (per block, the
positions are kept from the last call and recomputed only for stencils whose DOFs changed: a
sliding end that moved onto another edge). The pattern and its symbolic analysis (CHOLMOD's
fill-reducing ordering and supernodes) are computed once per model and grow only when a sliding
end reaches couplings not seen before (the union is kept, so the analysis settles after the
first few steps; equilibrium and continuation stages share one pattern).

The factorisation is CHOLMOD's supernodal Cholesky (SuiteSparse, through cvxopt's wheel). The
Hessian is positive definite near a stable equilibrium; early in a solve it may be indefinite
(the sliding terms' hump at a vertex, compressed edges when ``project_stretch`` is off): then
the Cholesky stops at a non-positive pivot and the step is retried with the Levenberg-Marquardt
shift lambda D (D = |diag H|), lambda raised tenfold until the factorisation exists (the
inertia fallback: H + lambda D is then positive definite, so d is a descent direction).
``factorization="superlu"`` is the previous solver (SuperLU with COLAMD ordering on a matrix
assembled COO -> CSR every step, LU with pivoting for the indefinite case), kept as the
reference of benchmarks/bench_sim.py.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

FACTORIZATIONS = ("cholmod", "superlu")

#: the Levenberg-Marquardt shift: first value when one is needed, the factor it grows by, the
#: value beyond which the step falls back to scaled steepest descent
DAMPING_START, DAMPING_GROWTH, DAMPING_GIVE_UP = 1e-8, 10.0, 1e12


def diagonal_scale(diag: np.ndarray) -> np.ndarray:
    """D of the shift lambda D: |diag H|, with zero entries replaced by 1e-12 of the largest."""
    diag = np.abs(diag)
    return np.where(diag > 0, diag, max(float(diag.max()) if diag.size else 1.0, 1e-30) * 1e-12)


class HessianPattern:
    """The lower triangle of the free-DOF Hessian of ``system`` in a fixed CSC pattern.

    ``values(blocks)`` returns the pattern's values for the blocks of an
    :class:`egg.sim.assembly.Terms`; ``symbolic`` is the CHOLMOD analysis of the current
    pattern (None until :meth:`factor` needs it); ``analyses`` counts the analyses done.
    """

    def __init__(self, system, stencils=()):
        free = ~np.asarray(system.fixed, bool)
        self.n = int(free.sum())
        self.free_index = np.full(system.ndof, -1, np.int64)
        self.free_index[free] = np.arange(self.n)
        d = np.arange(self.n, dtype=np.int64)
        self.keys = d * self.n + d          # column-major keys col * n + row, sorted
        self._positions_cache: dict = {}
        self._scatter = None
        self.symbolic = None
        self.matrix = None
        self.analyses = 0
        self._index_diagonal()
        if len(stencils):
            self._grow(np.concatenate([self._lower_keys(s).ravel() for s in stencils]))

    def __getstate__(self):
        """Pickled without the CHOLMOD objects (not picklable): they are made again when needed."""
        return {**self.__dict__, "symbolic": None, "matrix": None}

    def _index_diagonal(self):
        d = np.arange(self.n, dtype=np.int64)
        self.diag_pos = np.searchsorted(self.keys, d * self.n + d)

    def _lower_keys(self, idx: np.ndarray):
        """For stencils idx (k, m): the key of every local entry (k, m * m) kept in the lower
        triangle of the free DOFs, -1 where the entry is dropped (upper, fixed or no DOF)."""
        f = np.where(idx >= 0, self.free_index[np.maximum(idx, 0)], -1)
        r, c = f[:, :, None], f[:, None, :]
        keep = (r >= 0) & (c >= 0) & (r >= c)
        return np.where(keep, c * self.n + r, -1).reshape(len(idx), idx.shape[1] ** 2)

    def _locate(self, keys: np.ndarray) -> np.ndarray:
        """Positions of keys in the pattern; -1 for dropped entries, -2 for keys not in it."""
        pos = np.searchsorted(self.keys, np.maximum(keys, 0))
        pos = np.minimum(pos, len(self.keys) - 1)
        found = self.keys[pos] == keys
        return np.where(keys < 0, -1, np.where(found, pos, -2))

    def _grow(self, keys: np.ndarray) -> None:
        """Add keys to the pattern (a scipy.sparse counting sort, not a comparison sort of the
        millions of stencil entries); cached positions move with the entries they point at."""
        keys = np.concatenate([self.keys, keys[keys >= 0]])
        m = sp.csc_matrix((np.ones(len(keys)), (keys % self.n, keys // self.n)), shape=(self.n, self.n))
        m.sum_duplicates()
        cols = np.repeat(np.arange(self.n, dtype=np.int64), np.diff(m.indptr))
        grown = cols * self.n + m.indices.astype(np.int64)
        if len(grown) == len(self.keys):
            return
        moved = np.searchsorted(grown, self.keys)  # where every old entry is now
        self.keys = grown
        self._index_diagonal()
        for name, (idx, pos) in self._positions_cache.items():
            self._positions_cache[name] = (idx, np.where(pos >= 0, moved[np.maximum(pos, 0)], pos))
        self._scatter = self.symbolic = self.matrix = None

    def _block_positions(self, name: str, idx: np.ndarray) -> np.ndarray:
        prev = self._positions_cache.get(name)
        if prev is not None and prev[0].shape == idx.shape:
            old_idx, pos = prev
            changed = np.any(old_idx != idx, axis=1)
            if changed.any():
                pos = pos.copy()
                pos[changed] = self._locate(self._lower_keys(idx[changed]))
        else:
            pos = self._locate(self._lower_keys(idx))
        return pos

    def values(self, blocks) -> np.ndarray:
        """The pattern's values (nnz,) for Hessian blocks ``(name, idx, h_loc)``."""
        positions = [self._block_positions(name, idx) for name, idx, _ in blocks]
        missing = [self._lower_keys(idx)[pos == -2] for (_, idx, _), pos in zip(blocks, positions)
                   if np.any(pos == -2)]
        if missing:
            self._grow(np.concatenate(missing))
            positions = [self._block_positions(name, idx) for name, idx, _ in blocks]
        nnz = len(self.keys)
        for (name, idx, _), pos in zip(blocks, positions):
            self._positions_cache[name] = (idx, pos)
        if self._scatter is None or len(self._scatter[0]) != len(positions) or any(
                a is not b for a, b in zip(self._scatter[0], positions)):
            # one bin per pattern entry, and one more for the dropped entries
            self._scatter = (positions, np.concatenate([np.where(p >= 0, p, nnz).ravel() for p in positions]))
        weights = np.concatenate([h.ravel() for _, _, h in blocks])
        return np.bincount(self._scatter[1], weights=weights, minlength=nnz + 1)[:nnz]

    def csc(self, vals: np.ndarray) -> sp.csc_matrix:
        """The full symmetric matrix (scipy CSC) of pattern values ``vals``."""
        rows, cols = self.keys % self.n, self.keys // self.n
        low = sp.csc_matrix((vals, (rows, cols)), shape=(self.n, self.n))
        return (low + sp.triu(low.T, k=1)).tocsc()

    def factor(self, vals: np.ndarray):
        """CHOLMOD factor of the pattern with values ``vals``; None if not positive definite."""
        from cvxopt import cholmod, matrix, spmatrix

        if self.symbolic is None:
            rows, cols = self.keys % self.n, self.keys // self.n
            self.matrix = spmatrix(matrix(np.ones(len(self.keys))), matrix(rows), matrix(cols), (self.n, self.n))
            if not (np.array_equal(np.asarray(self.matrix.I).ravel(), rows)
                    and np.array_equal(np.asarray(self.matrix.J).ravel(), cols)):
                raise RuntimeError("cvxopt reordered the Hessian pattern")  # never: keys are in CSC order
            self.symbolic = cholmod.symbolic(self.matrix, uplo="L")
            self.analyses += 1
        self.matrix.V = matrix(vals)
        try:
            cholmod.numeric(self.matrix, self.symbolic)
        except ArithmeticError:
            return None
        return self.symbolic


def cholmod_solve(factor, b: np.ndarray) -> np.ndarray:
    """x with L L^T x = b for a factor of :meth:`HessianPattern.factor`."""
    from cvxopt import cholmod, matrix

    x = matrix(np.array(b, float))
    cholmod.solve(factor, x)
    return np.asarray(x).ravel()


def cholmod_available() -> bool:
    """cvxopt (CHOLMOD) can be imported."""
    try:
        import cvxopt.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


def newton_direction(pattern: HessianPattern, vals: np.ndarray, g: np.ndarray, damping: float,
                     shift: bool = True):
    """(d, damping): d solves (H + damping D) d = -g with the smallest damping >= the given one
    (0, or 1e-8 raised tenfold) for which the Cholesky factorisation exists. ``shift=False``:
    only the given damping is tried, and d is None when H + damping D is not positive definite."""
    dscale = diagonal_scale(vals[pattern.diag_pos])
    while damping <= DAMPING_GIVE_UP:
        shifted = vals
        if damping > 0:
            shifted = vals.copy()
            shifted[pattern.diag_pos] += damping * dscale
        factor = pattern.factor(shifted)
        if factor is not None:
            d = cholmod_solve(factor, -g)
            if np.all(np.isfinite(d)) and float(g @ d) < 0:
                return d, damping
        if not shift:
            return None, damping
        damping = max(DAMPING_START, damping * DAMPING_GROWTH)
    return -g / dscale, damping


def superlu_solve(A, b):
    """Solve A x = b (A sparse symmetric) with SuperLU (COLAMD); None if singular.

    First in SuperLU's symmetric mode (diagonal pivots), checked by its residual; otherwise
    with partial pivoting."""
    nb = np.linalg.norm(b)
    for kw in ({"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}, {}):
        try:
            x = spla.splu(A, permc_spec="COLAMD", **kw).solve(b)
        except RuntimeError:
            continue
        if np.all(np.isfinite(x)) and np.linalg.norm(A @ x - b) <= 1e-8 * max(nb, 1e-300):
            return x
    return None


def superlu_direction(H, g, free, damping):
    """The previous solver's step: (d, damping) on the free DOFs of the full Hessian H (CSR),
    the damping raised tenfold until d is a descent direction."""
    A = H[free][:, free].tocsc()
    dscale = diagonal_scale(A.diagonal())
    gf = g[free]
    while True:
        M = A + sp.diags(damping * dscale) if damping > 0 else A
        d = superlu_solve(M.tocsc(), -gf)
        if d is not None and float(gf @ d) < -1e-14 * np.linalg.norm(gf) * np.linalg.norm(d):
            return d, damping
        damping = max(DAMPING_START, damping * DAMPING_GROWTH)
        if damping > DAMPING_GIVE_UP:
            return -gf / dscale, damping
