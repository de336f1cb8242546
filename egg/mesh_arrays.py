"""The mesh operations a surface needs on loading and on locating points, on plain numpy arrays.

They give trimesh's results (``Trimesh.merge_vertices``, ``remove_unreferenced_vertices``,
``vertex_normals``, ``edges_unique_length``, ``triangles.closest_point``) and scipy's connected
components (``tests/test_mesh_arrays.py`` compares them) without importing trimesh or
scipy.sparse, whose imports take longer than reading a 50k-vertex OBJ file: so a surface is read
and validated while the layout code is still being imported (:mod:`egg.parallel`), and the
layout never imports trimesh. Lengths in metres; ``vertices (n, 3) float``, ``faces (m, 3) int``.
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


def closest_points(triangles: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of each triangle ``(k, 3, 3)`` closest to each point ``(k, 3)``, and its
    barycentric coordinates ``(k, 3)``: the Voronoi regions of the vertices, edges and face
    (Ericson 2005, *Real-Time Collision Detection*, Section 5.1.5, vectorised; the result of
    trimesh's ``triangles.closest_point`` without its import). Degenerate triangles give a
    closest point on one of their edges."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, ac, ap = b - a, c - a, points - a
    bp, cp = points - b, points - c

    def dot(x, y):
        return np.einsum("ij,ij->i", x, y)

    d1, d2 = dot(ab, ap), dot(ac, ap)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v, w = vb / denom, vc / denom  # the face region
        bary = np.column_stack([1 - v - w, v, w])
        regions = [  # (mask, weight of the second vertex, first vertex, second vertex), last wins
            ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), (d4 - d3) / ((d4 - d3) + (d5 - d6)), 1, 2),  # edge bc
            ((vb <= 0) & (d2 >= 0) & (d6 <= 0), d2 / (d2 - d6), 0, 2),  # edge ac
            ((vc <= 0) & (d1 >= 0) & (d3 <= 0), d1 / (d1 - d3), 0, 1),  # edge ab
        ]
    for mask, t, i, j in regions:
        bary[mask] = 0.0
        bary[mask, i], bary[mask, j] = 1 - t[mask], t[mask]
    for mask, i in (((d6 >= 0) & (d5 <= d6), 2), ((d3 >= 0) & (d4 <= d3), 1), ((d1 <= 0) & (d2 <= 0), 0)):
        bary[mask] = 0.0  # the vertex regions
        bary[mask, i] = 1.0
    bad = ~np.all(np.isfinite(bary), axis=1)  # degenerate: the nearest of the three edges
    if bad.any():
        bary[bad] = _nearest_on_edges(triangles[bad], points[bad])
    return np.einsum("ij,ijk->ik", bary, triangles), bary


def closest_on_faces(vertices: np.ndarray, faces: np.ndarray, near: np.ndarray,
                     points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closest point to each of ``points (k, 3)`` on its candidate faces ``near (k, c)``
    (face ids, e.g. those with the nearest centroids): ``(face (k,), bary (k, 3), closest (k, 3))``
    (:func:`closest_points` on each candidate, the nearest kept)."""
    rep = np.repeat(points, near.shape[1], axis=0)
    foot, bary = closest_points(vertices[faces[near.ravel()]], rep)
    best = np.argmin(np.linalg.norm(foot - rep, axis=1).reshape(near.shape), axis=1)
    rows = np.arange(len(points)) * near.shape[1] + best
    return near[np.arange(len(points)), best], bary[rows], foot[rows]


def _nearest_on_edges(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of the nearest point on the three edges of each triangle."""
    best, dist = np.zeros((len(points), 3)), np.full(len(points), np.inf)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        p, q = triangles[:, i], triangles[:, j]
        d = q - p
        t = np.clip(np.einsum("ij,ij->i", points - p, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        far = np.linalg.norm(p + t[:, None] * d - points, axis=1)
        closer = far < dist
        dist[closer] = far[closer]
        best[closer] = 0.0
        best[closer, i], best[closer, j] = 1 - t[closer], t[closer]
    return best


def components(a: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """Connected-component label of each of ``count`` nodes joined by the pairs ``a[i]``-``b[i]``,
    the components numbered in the order of their lowest node (scipy's ``connected_components``,
    without its import). Union-find on whole arrays: each round every tree's root is hooked
    under the smallest root it is joined to, then every node is pointed at its root (pointer
    jumping), until no pair joins two trees."""
    parent = np.arange(count)
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    while True:
        ra, rb = parent[a], parent[b]
        apart = ra != rb
        if not apart.any():
            break
        a, b, ra, rb = a[apart], b[apart], ra[apart], rb[apart]  # pairs within a tree stay so
        np.minimum.at(parent, np.maximum(ra, rb), np.minimum(ra, rb))
        while True:
            up = parent[parent]
            if np.array_equal(up, parent):
                break
            parent = up
    return np.unique(parent, return_inverse=True)[1]
