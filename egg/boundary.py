"""The boundary of a triangle mesh: the edges used by exactly one face (the outer rim of an open
surface and the rims of its holes). Edges are counted through one int64 key per edge, which
sorts many times faster than the rows of an edge array (``np.unique(..., axis=0)``)."""

from __future__ import annotations

import numpy as np


def edge_keys(edges: np.ndarray, count: int) -> np.ndarray:
    """One int64 per edge ``(k, 2)`` of a mesh with ``count`` vertices: a * count + b."""
    return edges[:, 0].astype(np.int64) * int(count) + edges[:, 1]


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Edges ``(k, 2)`` (vertex ids, lower first) used by exactly one of the triangles ``faces (m, 3)``."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1).astype(np.int64)
    n = int(edges.max()) + 1
    keys, count = np.unique(edge_keys(edges, n), return_counts=True)
    once = keys[count == 1]
    return np.stack([once // n, once % n], axis=1)
