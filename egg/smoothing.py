"""Taubin smoothing of a scanned surface (Taubin 1995, "A signal processing approach to fair
surface design"): alternating shrink (lambda > 0) and inflate (mu < -lambda) steps of the
umbrella Laplacian remove scanning noise without the shrinkage of plain Laplacian smoothing.
The mesh boundary stays where it is, so the outline of the surface is kept.
"""

from __future__ import annotations

import numpy as np

#: Taubin's pass band: lambda and mu with 1/lambda + 1/mu = 0.1 (k_PB = 0.1)
LAMBDA = 0.5
MU = -0.5263


def describe(iterations: int) -> str:
    """How a surface smoothed by :func:`taubin` was changed, for the output."""
    return f"Taubin smoothing, {iterations} iterations (lambda {LAMBDA}, mu {MU}), boundary kept"


def taubin(vertices: np.ndarray, faces: np.ndarray, iterations: int) -> np.ndarray:
    """Smoothed copy of ``vertices (n, 3)`` (m) of the triangles ``faces (m, 3)``:
    ``iterations`` pairs of steps x += lambda L x, x += mu L x, with L the umbrella operator
    (mean of the neighbours minus the vertex); boundary vertices are not moved."""
    from scipy.sparse import coo_matrix, diags

    from .boundary import boundary_edges

    n = len(vertices)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    adjacency = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adjacency = ((adjacency + adjacency.T) > 0).astype(float)
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    mean = diags(1.0 / np.maximum(degree, 1)) @ adjacency
    moving = np.ones(n, dtype=bool)
    moving[np.unique(boundary_edges(faces))] = False
    x = np.array(vertices, dtype=float)
    for _ in range(int(iterations)):
        for factor in (LAMBDA, MU):
            x[moving] += factor * (mean @ x - x)[moving]
    return x
