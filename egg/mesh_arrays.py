"""The mesh operations a surface needs on loading, on plain numpy arrays.

They give trimesh's results (``Trimesh.merge_vertices``, ``remove_unreferenced_vertices``,
``vertex_normals``, ``edges_unique_length``; ``tests/test_mesh_arrays.py`` compares them) without
importing trimesh, whose import takes longer than reading a 50k-vertex OBJ file: so a surface is
read and validated while the layout code is still being imported (:mod:`egg.parallel`).
Lengths in metres; ``vertices (n, 3) float``, ``faces (m, 3) int``.
"""

from __future__ import annotations

import numpy as np

from .boundary import edge_keys

#: vertices whose coordinates agree after rounding to this many decimals (of a metre) are one
#: vertex (trimesh's ``tol.merge`` = 1e-8)
MERGE_DIGITS = 8


def merge_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices at the same position (to :data:`MERGE_DIGITS` decimals) and drop those no
    face uses, keeping each first occurrence in its original order (as trimesh's
    ``merge_vertices``, which STL and some OBJ exports need: they repeat vertices per face)."""
    referenced = np.zeros(len(vertices), dtype=bool)
    referenced[faces] = True
    used = np.nonzero(referenced)[0]
    keys = np.round(vertices[used] * 10.0**MERGE_DIGITS).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")  # unique rows in the order they first occur
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new_index = np.zeros(len(vertices), dtype=np.int64)
    new_index[used] = rank[inverse.ravel()]
    return vertices[used[first[order]]], new_index[faces]


def keep_faces(vertices: np.ndarray, faces: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces ``keep`` (bool mask) and the vertices they use, in their original order."""
    faces = faces[keep]
    used, inverse = np.unique(faces, return_inverse=True)
    return vertices[used], inverse.reshape(faces.shape)


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of each face ``(m,)`` (m^2)."""
    tri = vertices[faces]
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals ``(n, 3)``: the unit face normals around each vertex weighted by the
    face's corner angle there (Thuermer and Wuethrich 1998, as trimesh); zero at a vertex no
    face uses."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = cross / np.maximum(np.linalg.norm(cross, axis=1, keepdims=True), 1e-300)
    summed = np.zeros((len(vertices), 3))
    for k in range(3):
        a = tri[:, (k + 1) % 3] - tri[:, k]
        b = tri[:, (k + 2) % 3] - tri[:, k]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        weighted = normals * np.arccos(np.clip(cos, -1.0, 1.0))[:, None]
        for axis in range(3):
            summed[:, axis] += np.bincount(faces[:, k], weights=weighted[:, axis], minlength=len(vertices))
    length = np.linalg.norm(summed, axis=1, keepdims=True)
    return np.divide(summed, length, out=np.zeros_like(summed), where=length > 0)


def unique_edges(faces: np.ndarray, count: int) -> np.ndarray:
    """Each edge of the mesh once ``(k, 2)``, lower vertex id first; ``count`` vertices."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.column_stack(np.divmod(np.unique(edge_keys(edges, count)), count))


def mean_edge_length(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The mean length of the mesh's edges, each counted once (m)."""
    e = unique_edges(faces, len(vertices))
    return float(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1).mean())
