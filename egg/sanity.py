"""Checks that catch the common mistakes before the long work starts (issue 11): a mesh whose
size suggests other units than given, corners far from the surface, a lamella out of proportion
to the patch. (Output paths are checked by :func:`egg.outputs.check_output`.) Each raises one
line naming the problem and the fix; lengths in metres."""

from __future__ import annotations

import math

import numpy as np

from .errors import EggValueError
from .surface import Surface
from .tolerances import tol
from .units import LENGTH_UNITS

#: a surface this large or small (m across) was almost surely loaded with the wrong --units
LARGEST_SURFACE = 100.0
SMALLEST_SURFACE = 0.01
#: a lamella wider than this share of the shortest patch side cannot bend into the patch
WIDTH_SHARE = 0.2
#: units offered as the likely ones, most common first
_LIKELY = ("mm", "cm", "m", "in", "ft")


def surface_size(surf: Surface, units: str) -> None:
    """Refuse a surface more than 100 m or less than 1 cm across: name the likely ``--units``."""
    extent = float(np.ptp(surf.vertices, axis=0).max())
    if SMALLEST_SURFACE <= extent <= LARGEST_SURFACE:
        return
    raw = extent / LENGTH_UNITS[units]  # the extent in the file's own numbers
    likely = min((u for u in _LIKELY if u != units), key=lambda u: abs(math.log10(raw * LENGTH_UNITS[u])))
    size = "more than 100 m" if extent > LARGEST_SURFACE else "less than 1 cm"
    raise EggValueError(f"{surf.path}: the surface is {extent:.4g} m across with --units {units}, {size}; the file is "
                        f"probably in {likely} ({raw * LENGTH_UNITS[likely]:.3g} m across): pass --units {likely}")


def points_on_surface(surf: Surface, points, what: str = "corner", units: str = "m") -> None:
    """Refuse points (m) farther than ``tol.snap_edges`` mean edge lengths from the surface:
    they would snap silently to a vertex far from where they were meant."""
    pts = [(k, np.asarray(p, float)) for k, p in enumerate(points) if np.ndim(p) == 1]
    if not pts:
        return
    reach = tol.snap_edges * surf.mean_edge_length
    query = np.array([p for _, p in pts])
    near, _ = surf.vertex_tree.query(query)  # a vertex this near: on the surface, no closer look needed
    far = near > reach
    distance = near.copy()
    if far.any():
        distance[far] = np.linalg.norm(query[far] - surf.locate(query[far])[2], axis=1)
    for (k, p), d in zip(pts, distance):
        if d > reach:
            scale = LENGTH_UNITS[units]
            shown = ",".join(f"{x / scale:g}" for x in p)
            raise EggValueError(f"{what} {k} ({shown}) lies {d:.4g} m from the surface, more than "
                                f"{tol.snap_edges:g} mean edge lengths ({1000 * reach:.3g} mm); give a point on the "
                                f"surface in its units (--units {units})")


def vertex_ids(surf: Surface, corners) -> None:
    """Refuse corners given as vertex ids that the mesh does not have."""
    n = len(surf.vertices)
    for k, c in enumerate(corners):
        if np.ndim(c) == 0 and not 0 <= int(c) < n:
            raise EggValueError(f"corner {k} is vertex {int(c)}, but the mesh has vertices 0..{n - 1}; give a vertex id "
                                "in that range or the corner as X,Y,Z")


def lamella_section(surf: Surface, corners, width: float | None, thickness: float | None) -> None:
    """Refuse a lamella wider than 20% of the shortest side of the patch (measured between the
    corners, m) or thicker than it is wide."""
    pts = np.array([surf.vertices[int(c)] if np.ndim(c) == 0 else np.asarray(c, float) for c in corners])
    shortest = float(min(np.linalg.norm(pts[(k + 1) % 4] - pts[k]) for k in range(4)))
    if width is not None and width > WIDTH_SHARE * shortest:
        raise EggValueError(f"--width {1000 * width:g} mm is more than {100 * WIDTH_SHARE:.0f}% of the shortest side "
                            f"of the patch ({1000 * shortest:.0f} mm); give a narrower lamella (a bare number is mm; "
                            "leave --width out for the default, 2% of the patch size)")
    if thickness is not None:
        w = width if width is not None else round(0.02 * float(np.ptp(pts, axis=0).max()), 3)
        if thickness > w:
            raise EggValueError(f"--thickness {1000 * thickness:g} mm is more than the lamella width "
                                f"({1000 * w:g} mm); a lamella is thinner than it is wide (a bare number is mm)")
