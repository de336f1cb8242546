"""The design.json document (``egg.design/1``, ../shared/CONTRACTS.md): writing and reading.

All geometry in metres and radians. Fields beyond the contract: the surface's loading options
(``units``, ``component``, ``refine``: :func:`egg.surface.load_recorded` reloads it exactly), member
``connections`` (ids in order along the member) and ``u`` (boundary coordinates of its ends), connection ``normal``,
``notch_tolerance``, ``alpha_domain_deg``, ``checks`` and ``warnings``.
"""

from __future__ import annotations

import numpy as np

from . import __version__
from .errors import EggValueError
from .files import read_json

SCHEMA = "egg.design/1"
REQUIRED = ("schema", "units", "surface", "corners", "alpha", "alpha_range", "members", "connections",
            "notches", "supports", "lamella")


def _r(x, digits: int = 9):
    return np.round(np.asarray(x, dtype=float), digits).tolist()


def surface_record(surf) -> dict:
    """The ``surface`` field: what identifies the input mesh and how to reload it exactly."""
    return {"path": surf.path, "sha256": surf.sha256, "vertices": int(len(surf.vertices)),
            "faces": int(len(surf.faces)), **surf.info}


def document(result) -> dict:
    """The design.json dict of a :class:`egg.layout.Layout`."""
    surf, check = result.surface, result.check
    normals = surf.normals_at(np.array([c.point for c in result.connections]))
    along = {m.id: [] for m in result.members}
    for c in result.connections:
        along[c.g].append((c.s[0], c.id))
        along[c.h].append((c.s[1], c.id))
    lo, hi = check.domain
    return {
        "schema": SCHEMA,
        "toolkit": f"egg {__version__}",
        "units": "m",
        "surface": surface_record(surf),
        "corners": _r(check.patch.corners),
        "alpha": float(result.alpha),
        "alpha_range": [float(lo), float(hi)],
        "alpha_domain_deg": [round(float(np.degrees(lo)), 3), round(float(np.degrees(hi)), 3)],
        "plane_corners": _r(result.quad),
        "spacing": result.spacing,
        "notch_tolerance": result.notch_tolerance,
        "members": [{
            "id": m.id, "family": m.family, "boundary": m.boundary, "length": float(m.length),
            "u": [float(m.u1), float(m.u2)],
            "surface": _r(m.surface), "plane": _r(m.plane),
            "connections": [cid for _, cid in sorted(along[m.id])],
        } for m in result.members],
        "connections": [{
            "id": c.id, "members": [c.g, c.h], "point": _r(c.point), "point_plane": _r(c.point_plane),
            "s": _r(c.s), "s_plane": _r(c.s_plane), "boundary": c.boundary, "normal": _r(n),
        } for c, n in zip(result.connections, normals)],
        "notches": [{"connection": n.connection, "member": n.member, "from": n.start, "to": n.end}
                    for n in result.notches],
        "supports": [{"connection": s.connection, "point": _r(s.point), "normal": _r(s.normal)}
                     for s in result.supports],
        "lamella": {"width": result.lamella.width, "thickness": result.lamella.thickness,
                    "material": result.lamella.material},
        "checks": {
            "side_lengths": _r(check.patch.lengths), "surface_corner_angles": _r(check.patch.angles),
            "diagonals": [check.criterion.e, check.criterion.f],
            "k_max": check.injectivity.k_max, "k_max_at": check.injectivity.where,
            "injectivity_bound": check.injectivity.bound,
            "longest_member": float(max(m.length for m in result.members)),
        },
        "warnings": list(result.warnings),
    }


def read(path) -> dict:
    """Read and check a design.json; one-line errors name what is missing."""
    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise EggValueError(f"{path}: not an {SCHEMA} document (schema = {doc.get('schema') if isinstance(doc, dict) else None!r}); "
                            "write it with `egg layout`")
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise EggValueError(f"{path}: design.json lacks {', '.join(missing)}; regenerate it with `egg layout`")
    return doc
