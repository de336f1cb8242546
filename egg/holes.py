"""Holes in the mesh inside a patch: boundary loops of the mesh that the patch encloses.

A geodesic stops where the mesh ends, so a hole inside the patch leaves no member across it and
no feasible alpha (the shots that meet it land nowhere). :func:`inside` finds those mesh
boundary edges whose vertices lie inside the patch, away from its sides, and groups them into
connected holes, each with its centre and size, so that ``egg check`` can name them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import mesh_arrays
from .boundary import boundary_edges
from .surface import Surface


@dataclass
class Hole:
    """A hole in the mesh: ``centre`` (3,) m (mean of its boundary vertices), ``diameter`` (m,
    largest distance between two of them) and ``vertices`` (count of boundary vertices)."""

    centre: list
    diameter: float
    vertices: int

    def message(self) -> str:
        x, y, z = self.centre
        return (f"the mesh has a hole inside the patch around ({x:.3f}, {y:.3f}, {z:.3f}) m, about "
                f"{1000 * self.diameter:.0f} mm across, where geodesics stop: fill the hole in the mesh "
                "or move the corners so the patch avoids it")


def inside(surface: Surface, interior: np.ndarray) -> list[Hole]:
    """Holes whose rim lies wholly among the vertices ``interior`` (bool mask, inside the patch
    and off its sides), largest first. The outer boundary of a mesh cut at the patch sides
    touches the sides, so it does not count."""
    rim = boundary_edges(np.asarray(surface.faces))
    if len(rim) == 0:
        return []
    ids, local = np.unique(rim, return_inverse=True)
    local = local.reshape(-1, 2)
    labels = mesh_arrays.components(local[:, 0], local[:, 1], len(ids))
    holes = []
    for k in range(labels.max() + 1):
        loop = ids[labels == k]
        if len(loop) < 3 or not interior[loop].all():
            continue
        pts = surface.vertices[loop]
        far = float(np.max(np.linalg.norm(pts[:, None] - pts[None], axis=-1))) if len(pts) < 2000 else \
            float(np.linalg.norm(np.ptp(pts, axis=0)))
        holes.append(Hole(pts.mean(axis=0).tolist(), far, len(loop)))
    return sorted(holes, key=lambda h: -h.diameter)
