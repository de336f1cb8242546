"""From a finished layout to its design document (``egg.design/1``).

The document itself (its fields, reading, checking and writing) belongs to
:mod:`egg.contracts.design`; this module only fills a :class:`~egg.contracts.design.Design`
from an :class:`egg.layout.Layout`. All geometry in metres and radians. Fields beyond the public
contract: the surface's loading options (``units``, ``component``, ``refine``:
:func:`egg.surface.load_recorded` reloads it exactly), member ``connections`` (ids in order along
the member) and ``u`` (boundary coordinates of its ends), connection ``normal``,
``notch_tolerance``, ``alpha_domain_deg``, ``alpha_intervals``, ``checks`` and ``warnings`` (docs/layout.md).
"""

from __future__ import annotations

import numpy as np

from .contracts import design as contract
from .contracts.design import Design
from .contracts.document import rounded


def surface_record(surf) -> contract.SurfaceRecord:
    """The ``surface`` field of an :class:`egg.surface.Surface`: what identifies the input mesh
    and how to reload it exactly."""
    info = surf.info
    return contract.SurfaceRecord(path=surf.path, sha256=surf.sha256, vertices=int(len(surf.vertices)),
                                  faces=int(len(surf.faces)), units=info.get("units", "m"),
                                  component=info.get("component"), refine=info.get("refine"),
                                  smooth=info.get("smooth"))


def from_layout(result) -> Design:
    """The :class:`~egg.contracts.design.Design` of an :class:`egg.layout.Layout` (metres, radians)."""
    surf, check = result.surface, result.check
    normals = surf.normals_at(np.array([c.point for c in result.connections]))
    along = {m.id: [] for m in result.members}
    for c in result.connections:
        along[c.g].append((c.s[0], c.id))
        along[c.h].append((c.s[1], c.id))
    lo, hi = result.alpha_range
    members = tuple(contract.Member(
        id=m.id, family=m.family, boundary=m.boundary, length=float(m.length), surface=np.asarray(m.surface),
        plane=np.asarray(m.plane), u=(float(m.u1), float(m.u2)),
        connections=tuple(cid for _, cid in sorted(along[m.id]))) for m in result.members)
    connections = tuple(contract.Connection(
        id=c.id, members=(c.g, c.h), point=np.asarray(c.point), point_plane=np.asarray(c.point_plane),
        s=np.asarray(c.s, dtype=float), s_plane=np.asarray(c.s_plane, dtype=float), boundary=c.boundary, normal=n)
        for c, n in zip(result.connections, normals))
    return Design(
        surface=surface_record(surf),
        corners=np.asarray(check.patch.corners),
        alpha=float(result.alpha),
        alpha_range=(float(lo), float(hi)),
        members=members,
        connections=connections,
        notches=tuple(contract.Notch(n.connection, n.member, n.start, n.end) for n in result.notches),
        supports=tuple(contract.Support(s.connection, np.asarray(s.point), np.asarray(s.normal))
                       for s in result.supports),
        lamella=contract.Lamella(result.lamella.width, result.lamella.thickness, result.lamella.material),
        plane_corners=np.asarray(result.quad),
        spacing=result.spacing,
        notch_tolerance=result.notch_tolerance,
        checks={
            "side_lengths": rounded(check.patch.lengths), "surface_corner_angles": rounded(check.patch.angles),
            "diagonals": [check.criterion.e, check.criterion.f],
            "k_max": check.injectivity.k_max, "k_max_at": check.injectivity.where,
            "injectivity_bound": check.injectivity.bound,
            "longest_member": float(max(m.length for m in result.members)),
            # the mesh's noise (spread about cubic fits over the curvature balls, m), the fits' radius (m), and
            # the integrated |K| (rad) against the part the noise alone gives (the developable test)
            "mesh_noise": check.injectivity.noise, "curvature_fit_radius": check.injectivity.fit_radius,
            "total_abs_curvature": check.injectivity.total_abs_curvature,
            "noise_total_curvature": check.injectivity.noise_curvature,
            # condition (i)'s accepted mismatch of a member of length L: max(relative * L, absolute),
            # absolute being the mesh's noise (m)
            "length_tolerance": result.length_tolerance.to_dict(),
        },
        warnings=tuple(result.warnings),
        alpha_intervals=tuple((float(a), float(b)) for a, b in check.intervals),
    )

