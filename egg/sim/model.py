"""Build the simulation model of a deployed grid from a design (egg.design/1).

Every member becomes a rod (straight rest shape, the member's length, about ``points`` vertices
on the longest member) whose initial centreline is its geodesic on the design surface, offset
by half the thickness to its side of the surface (family 0 below, family 1 above). Every
connection becomes a screw (``Structure.add_connection``); a connection end slides where the
design has a notch for it, between the notch's ``from`` and ``to`` (padded by the design's notch
tolerance); supports and the four corners are anchored at their point and tangent plane.
The scale factor f multiplies geometry and cross-section (SCF 2020, Section 5).

The design is an :class:`egg.contracts.design.Design` (read with
:func:`egg.contracts.design.read`); the surface it records is reloaded from its file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..contracts.design import Connection, Design, Member
from ..errors import EggValueError
from ..tolerances import tol
from .limits import MAX_ITER, MAX_POINTS, MAX_SCALE, MAX_VERTICES, MIN_POINTS
from .section import Section
from .sliding import friction_mu
from .structure import Structure

#: standard gravity, m/s^2, along -z (designs are z-up)
G = 9.80665


@dataclass
class GridModel:
    """A design turned into a structure, with the bookkeeping to map results back."""

    structure: Structure
    design: Design
    scale: float
    section: Section
    material: str
    friction_mu: float
    friction_preset: str
    points: int
    member_ids: list                      # rod index -> member id
    connection_ends: dict                 # connection id -> (connection index in structure)
    surface_vertices: np.ndarray          # scaled design surface, metres
    surface_faces: np.ndarray
    anchored: list = field(default_factory=list)  # connection ids held at supports and corners
    plane_s: dict = field(default_factory=dict)   # (connection id, member id) -> s_plane (m)
    anchor_connections: list = field(default_factory=list)  # anchor index -> connection id


def design_surface(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) m, faces (k, 3)) of the surface the design was laid out on, reloaded from
    the file it records (:func:`egg.surface.load_recorded`). A relative path, or one that no
    longer exists, is also looked for beside the design file."""
    from .. import surface as surface_mod

    record = design.surface.to_dict()
    path = Path(record["path"])
    if design.source is not None and not record["path"].startswith("example:") and not path.is_file():
        beside = Path(design.source.path).parent / (path if not path.is_absolute() else path.name)
        if beside.is_file():
            record["path"] = str(beside)
    s = surface_mod.load_recorded(record)
    return s.vertices, s.faces


def check_scale(scale, example: str = "--scale 2") -> float:
    """The scale factor f if it is a finite number in (0, :data:`MAX_SCALE`], else a one-line
    error (``example`` is the fix it suggests)."""
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale <= 0:
        raise EggValueError(f"scale factor {scale} is not a positive finite number; use e.g. {example}")
    if scale > MAX_SCALE:
        raise EggValueError(f"scale factor {scale:g} is above the limit of {MAX_SCALE:g}; "
                            "scale the design surface before `egg layout` instead")
    return float(scale)


def check_settings(scale: float = 1.0, points: int = 50, friction="paper", material: str | None = None,
                   max_iter: int | None = None) -> float:
    """Refuse settings that cannot be simulated (one line each); returns the friction mu."""
    from .. import materials

    check_scale(scale)
    if isinstance(points, bool) or not isinstance(points, int) or not MIN_POINTS <= points <= MAX_POINTS:
        raise EggValueError(f"{points} points per member is outside {MIN_POINTS}..{MAX_POINTS}; "
                            "use e.g. --points 50")
    if max_iter is not None and (isinstance(max_iter, bool) or not isinstance(max_iter, int)
                                 or not 1 <= max_iter <= MAX_ITER):
        raise EggValueError(f"max_iter {max_iter!r} must be a whole number from 1 to {MAX_ITER}; use e.g. "
                            "--max-iter 300")
    if material is not None:
        materials.get(material)
    return friction_mu(friction)


def vertex_counts(design: Design, points: int) -> dict[int, int]:
    """Rod vertices per member id: ``points`` on the longest member, the same edge length on the
    others (at least :data:`MIN_POINTS`). Counted on the unscaled design, so that every scale
    factor gets the same discretisation."""
    edge = max(m.length for m in design.members) / max(points - 1, 2)
    return {m.id: max(int(np.ceil(m.length / edge * (1 - tol.sim_count_rounding))) + 1, MIN_POINTS)
            for m in design.members}


def check_design(design: Design) -> None:
    """Refuse a design (read from a file or made in memory) that cannot be simulated, in one line
    naming every problem: a member without a finite surface polyline of at least 2 points or
    without a positive finite length, a connection, notch or support naming a member or
    connection that is not in the design, non-finite connection or support geometry."""
    problems = []
    members = {m.id: m for m in design.members}
    if not members:
        problems.append("it has no members")
    for m in design.members:
        pts = None if m.surface is None else np.asarray(m.surface, float)
        if pts is None or pts.ndim != 2 or pts.shape[1:] != (3,) or len(pts) < 2:
            problems.append(f"member {m.id} has no surface polyline of at least 2 points (k, 3)")
        elif not np.all(np.isfinite(pts)):
            problems.append(f"member {m.id}'s surface polyline has a NaN or infinite coordinate")
        if not (isinstance(m.length, (int, float)) and math.isfinite(m.length) and m.length > 0):
            problems.append(f"member {m.id} has length {m.length!r}, not a positive finite number")
    conns = design.connection_by_id
    for c in design.connections:
        for mid in c.members:
            if mid not in members:
                problems.append(f"connection {c.id} names member {mid}, which is not in the design")
        for name in ("point", "s", "s_plane"):
            v = getattr(c, name)
            if v is None or not np.all(np.isfinite(np.asarray(v, float))):
                problems.append(f"connection {c.id} has a non-finite {name}")
    for n in design.notches:
        if n.connection not in conns or n.member not in members:
            problems.append(f"the notch of member {n.member} at connection {n.connection} names what is not in the design")
    for sup in design.supports:
        if sup.connection not in conns:
            problems.append(f"a support names connection {sup.connection}, which is not in the design")
        elif not (np.all(np.isfinite(np.asarray(sup.point, float))) and np.all(np.isfinite(np.asarray(sup.normal, float)))
                  and np.linalg.norm(sup.normal) > 0):
            problems.append(f"the support at connection {sup.connection} has a non-finite point or no normal")
    if problems:
        more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
        raise EggValueError(f"design cannot be simulated: {'; '.join(problems[:3])}{more}; "
                            "regenerate it with `egg layout`")


def check_size(design: Design, points: int) -> int:
    """Refuse a model too large to be meant (more than :data:`MAX_VERTICES` rod vertices);
    returns the number of vertices."""
    total = sum(vertex_counts(design, points).values())
    if total > MAX_VERTICES:
        raise EggValueError(f"{len(design.members)} members at {points} points make {total} rod vertices, above the "
                            f"limit of {MAX_VERTICES}; use fewer --points or a design with fewer members")
    return total


def from_design(design: Design, scale: float = 1.0, gravity: bool = False, material: str | None = None,
                friction="paper", points: int = 50, anchor_corners: bool = True,
                width: float | None = None, thickness: float | None = None,
                surface: tuple[np.ndarray, np.ndarray] | None = None) -> GridModel:
    """The structure of ``design`` at scale ``scale``; lengths in the design are metres.

    ``width``/``thickness`` (m) override the design's lamella section; ``surface`` (vertices,
    faces) in metres saves reloading the design's surface file (the scaling study loads it once).
    """
    if not isinstance(design, Design):
        raise TypeError("from_design takes an egg.contracts.design.Design; read design.json with "
                        "egg.contracts.design.read")
    mu = check_settings(scale, points, friction, material)
    check_design(design)
    check_size(design, points)
    f = float(scale)
    lam = design.lamella
    mat = material or lam.material or "poplar-plywood"
    section = Section.from_material(float(width or lam.width), float(thickness or lam.thickness), mat).scaled(f)
    h = section.thickness
    st = Structure(gravity=(0.0, 0.0, -G) if gravity else (0.0, 0.0, 0.0), friction_mu=mu)
    members = sorted(design.members, key=lambda m: m.id)
    family = {m.id: m.family for m in members}
    conns = design.connection_by_id
    counts = vertex_counts(design, points)
    rod_of, member_ids = {}, []
    for m in members:
        pts, nrm = _initial_centreline(m, conns, f)
        pts = pts + (-0.5 if m.family == 0 else 0.5) * h * nrm
        L = m.length * f
        rod_of[m.id] = st.add_rod(pts, section, normal=nrm, n=counts[m.id], name=f"member {m.id}", length=L)
        member_ids.append(m.id)
    notches = {(n.connection, n.member): n for n in design.notches}
    slack = (design.notch_tolerance + tol.sim_on_rod) * f  # scaled with f: the same notch at every f
    con_index, plane_s = {}, {}
    for c in sorted(design.connections, key=lambda c: c.id):
        g, hm = c.members
        if family[g] == 1:  # family 0 lies below: rod a
            g, hm = hm, g
        ends = []
        for mid in (g, hm):
            k = c.index_of(mid)
            L = st.rod_length(rod_of[mid])
            plane_s[(c.id, mid)] = min(max(float(c.s_plane[k]) * f, 0.0), L)
            notch = notches.get((c.id, mid))
            if notch is not None:
                lo, hi = sorted((notch.start * f, notch.end * f))
                lo, hi = max(lo - slack, 0.0), min(hi + slack, L)
                s0 = min(max(float(c.s[k]) * f, lo + 0.5 * slack), hi - 0.5 * slack)
                ends.append((s0, (lo, hi)))
            else:
                ends.append((plane_s[(c.id, mid)], None))
        con_index[c.id] = st.add_connection(rod_of[g], ends[0][0], rod_of[hm], ends[1][0],
                                            slide_a=ends[0][1], slide_b=ends[1][1], offset=h)
    anchored: list[int] = []
    anchor_connections: list[int] = []
    for sup in design.supports:
        anchor_connections += _anchor(st, conns[sup.connection], sup.point, sup.normal, rod_of, family, f, h)
        anchored.append(sup.connection)
    if anchor_corners:
        for cid in corner_connections(design):
            if cid not in anchored:
                c = conns[cid]
                anchor_connections += _anchor(st, c, c.point, c.normal if c.normal is not None else (0.0, 0.0, 1.0),
                                              rod_of, family, f, h)
                anchored.append(cid)
    if not anchored:
        raise EggValueError("design.json has no supports; add supports with `egg layout`")
    verts, faces = surface if surface is not None else design_surface(design)
    return GridModel(
        structure=st, design=design, scale=f, section=section, material=mat, friction_mu=mu,
        friction_preset=str(friction), points=points, member_ids=member_ids, connection_ends=con_index,
        surface_vertices=np.asarray(verts, float) * f, surface_faces=np.asarray(faces), anchored=sorted(anchored),
        plane_s=plane_s, anchor_connections=anchor_connections)


def _initial_centreline(m: Member, conns: dict[int, Connection], f: float):
    """The member's geodesic (k, 3), scaled, without repeated points, and the lamella normal
    at each point: interpolated from its connections' normals (unit, design orientation), which
    is what the screws hold; +z without normals."""
    pts = m.surface * f
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pts = pts[np.concatenate([[True], seg > tol.sim_duplicate_point * f])]
    if len(pts) < 2:
        raise EggValueError(f"member {m.id}: its surface polyline has fewer than 2 distinct points; "
                            "regenerate the design with `egg layout`")
    s_poly = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    ids = [c for c in m.connections if c in conns and conns[c].normal is not None]
    if ids:
        s_c = np.array([conns[c].s[conns[c].index_of(m.id)] for c in ids]) * f
        n_c = np.array([conns[c].normal for c in ids], float)
        order = np.argsort(s_c)
        s_c, n_c = s_c[order], n_c[order]
        nrm = np.stack([np.interp(s_poly, s_c, n_c[:, j]) for j in range(3)], 1)
    else:
        nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    return pts, nrm / np.linalg.norm(nrm, axis=1)[:, None]


def _anchor(st, c: Connection, point, normal, rod_of, family, f, h) -> list[int]:
    """Anchor both lamellas of connection ``c`` at ``point`` (design units, scaled by f) and its
    tangent plane; returns the connection id once per anchor added."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    p = np.asarray(point, float) * f
    for k, mid in enumerate(c.members):
        side = -0.5 if family[mid] == 0 else 0.5
        s = min(max(float(c.s_plane[k]) * f, 0.0), st.rod_length(rod_of[mid]))
        st.add_support(rod_of[mid], s, point=p + side * h * n, normal=n)
    return [c.id] * len(c.members)


def corner_connections(design: Design) -> list[int]:
    """Connections of the first/last members of both families (the four corners)."""
    fam: dict[int, list[int]] = {}
    for m in design.members:
        fam.setdefault(m.family, []).append(m.id)
    if len(fam) < 2:
        return []
    ends0 = {min(fam[0]), max(fam[0])}
    ends1 = {min(fam[1]), max(fam[1])}
    return [c.id for c in design.connections
            if (c.members[0] in ends0 and c.members[1] in ends1)
            or (c.members[1] in ends0 and c.members[0] in ends1)]
