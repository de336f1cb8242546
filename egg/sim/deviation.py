"""Deviation of the simulated centrelines from the design surface (SCF 2020, Section 5).

d_i is the distance of centreline point i to its nearest point on the design surface (scaled
by f), and NRMSE = (1/f) sqrt(mean d_i^2), the paper's normalised root mean square error.
"""

from __future__ import annotations

import numpy as np


def surface_distances(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                      candidates: int = 16) -> np.ndarray:
    """Distances (k,) in metres of points (k, 3) to the triangle mesh (vertices, faces).

    Exact point-triangle distances (:func:`egg.mesh_arrays.closest_on_faces`) on the
    ``candidates`` faces whose centroids are nearest (scipy cKDTree); fine for the well-shaped
    design meshes.
    """
    from scipy.spatial import cKDTree

    from ..mesh_arrays import closest_on_faces

    pts = np.atleast_2d(np.asarray(points, float))
    k = min(candidates, len(faces))
    _, near = cKDTree(vertices[faces].mean(axis=1)).query(pts, k=k)
    foot = closest_on_faces(vertices, faces, near.reshape(len(pts), k), pts)[2]
    return np.linalg.norm(foot - pts, axis=1)


def deviation_stats(distances: np.ndarray, scale: float, width: float | None = None) -> dict:
    """mean, max, RMS (m) and NRMSE = RMS / f; ``width`` adds the same relative to the lamella width."""
    d = np.asarray(distances, float)
    rms = float(np.sqrt(np.mean(d**2))) if d.size else 0.0
    out = {"nrmse": rms / scale, "mean": float(d.mean()) if d.size else 0.0,
           "max": float(d.max()) if d.size else 0.0, "rms": rms, "points": int(d.size)}
    if width:
        out["mean_per_width"] = out["mean"] / width
        out["max_per_width"] = out["max"] / width
    return out
