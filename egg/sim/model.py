"""Build the simulation model of a deployed grid from a design.json (egg.design/1).

Every member becomes a rod (straight rest shape, the member's length, about ``points`` vertices
on the longest member) whose initial centreline is its geodesic on the design surface, offset
by half the thickness to its side of the surface (family 0 below, family 1 above). Every
connection becomes a screw (``Structure.add_connection``); a connection end slides where the
design has a notch for it, between the notch's ``from`` and ``to`` (padded by the notch
tolerance); supports and the four corners are anchored at their point and tangent plane.
The scale factor f multiplies geometry and cross-section (SCF 2020, Section 5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import EggValueError
from .section import Section
from .sliding import friction_mu
from .structure import Structure

#: standard gravity, m/s^2, along -z (designs are z-up)
G = 9.80665


@dataclass
class GridModel:
    """A design turned into a structure, with the bookkeeping to map results back."""

    structure: Structure
    design: dict
    scale: float
    section: Section
    member_ids: list                      # rod index -> member id
    connection_ends: dict                 # connection id -> (connection index in structure)
    surface_vertices: np.ndarray          # scaled design surface, metres
    surface_faces: np.ndarray
    settings: dict = field(default_factory=dict)
    plane_s: dict = field(default_factory=dict)  # (connection id, member id) -> s_plane (m)


def design_surface(design: dict):
    """(vertices, faces) of the design surface: embedded arrays, or loaded from its path."""
    surf = design.get("surface", {})
    v, f = surf.get("vertices"), surf.get("faces")
    if isinstance(v, list) and isinstance(f, list) and v and f:
        return np.asarray(v, float), np.asarray(f, int)
    try:
        from .. import surface as surface_mod
    except ImportError:
        raise EggValueError("design.json has no embedded surface and the layout engine is not installed; "
                            "re-run `egg layout`") from None
    s = surface_mod.load_recorded(surf)
    return s.vertices, s.faces


def _check(design: dict) -> None:
    for key in ("members", "connections", "lamella"):
        if key not in design:
            raise EggValueError(f"design.json has no {key!r}; regenerate it with `egg layout`")
    if not design["members"]:
        raise EggValueError("design.json has no members; regenerate it with `egg layout`")


def from_design(design: dict, scale: float = 1.0, gravity: bool = False, material: str | None = None,
                friction="paper", points: int = 50, anchor_corners: bool = True,
                width: float | None = None, thickness: float | None = None) -> GridModel:
    """The structure of a design at scale ``scale``; lengths in the design are metres."""
    _check(design)
    if not scale > 0:
        raise EggValueError(f"scale factor must be positive, got {scale}; use e.g. --scale 2")
    f = float(scale)
    lam = design["lamella"]
    mat = material or lam.get("material", "poplar-plywood")
    section = Section.from_material(float(width or lam["width"]), float(thickness or lam["thickness"]), mat).scaled(f)
    h = section.thickness
    mu = friction_mu(friction)
    st = Structure(gravity=(0.0, 0.0, -G) if gravity else (0.0, 0.0, 0.0), friction_mu=mu)
    members = sorted(design["members"], key=lambda m: m["id"])
    conns = {c["id"]: c for c in design["connections"]}
    lengths = [float(m["length"]) for m in members]
    edge = max(lengths) / max(points - 1, 2)
    # lamella normals along each member: interpolated from its connections' normals (unit, design
    # orientation), which is what the screws hold; fallback +z
    rod_of, member_ids = {}, []
    for m in members:
        pts = np.asarray(m["surface"], float) * f
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-12])
        pts = pts[keep]
        s_poly = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        ids = [c for c in m.get("connections", []) if c in conns and "normal" in conns[c]]
        if ids:
            k = conns[ids[0]]["members"].index(m["id"])
            s_c = np.array([conns[c]["s"][k] for c in ids]) * f
            n_c = np.array([conns[c]["normal"] for c in ids], float)
            order = np.argsort(s_c)
            s_c, n_c = s_c[order], n_c[order]
            nrm = np.stack([np.interp(s_poly, s_c, n_c[:, j]) for j in range(3)], 1)
        else:
            nrm = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
        nrm /= np.linalg.norm(nrm, axis=1)[:, None]
        side = -0.5 if m["family"] == 0 else 0.5
        pts = pts + side * h * nrm
        L = float(m["length"]) * f
        n = max(int(np.ceil(L / (edge * f))) + 1, 6)
        rod_of[m["id"]] = st.add_rod(pts, section, normal=nrm, n=n, name=f"member {m['id']}", length=L)
        member_ids.append(m["id"])
    notches = {(n["connection"], n["member"]): n for n in design.get("notches", [])}
    slack = float(design.get("notch_tolerance", 0.0005)) * f + 1e-9
    con_index, plane_s = {}, {}
    for c in sorted(design["connections"], key=lambda c: c["id"]):
        g, hm = c["members"]
        fam = {m["id"]: m["family"] for m in members}
        if fam.get(g, 0) == 1:  # family 0 lies below: rod a
            g, hm = hm, g
        ends = []
        for mid in (g, hm):
            k = c["members"].index(mid)
            L = st.rod_length(rod_of[mid])
            plane_s[(c["id"], mid)] = min(max(float(c["s_plane"][k]) * f, 0.0), L)
            notch = notches.get((c["id"], mid))
            if notch is not None:
                lo, hi = sorted((float(notch["from"]) * f, float(notch["to"]) * f))
                lo, hi = max(lo - slack, 0.0), min(hi + slack, L)
                s0 = min(max(float(c["s"][k]) * f, lo + 0.5 * slack), hi - 0.5 * slack)
                ends.append((s0, (lo, hi)))
            else:
                ends.append((min(max(float(c["s_plane"][k]) * f, 0.0), L), None))
        con_index[c["id"]] = st.add_connection(rod_of[g], ends[0][0], rod_of[hm], ends[1][0],
                                               slide_a=ends[0][1], slide_b=ends[1][1], offset=h)
    anchored = set()
    for sup in design.get("supports", []):
        _anchor(st, conns[sup["connection"]], sup["point"], sup["normal"], rod_of, members, f, h)
        anchored.add(sup["connection"])
    if anchor_corners:
        for cid in _corner_connections(design):
            if cid not in anchored:
                c = conns[cid]
                _anchor(st, c, c["point"], c.get("normal", [0, 0, 1]), rod_of, members, f, h)
                anchored.add(cid)
    if not anchored:
        raise EggValueError("design.json has no supports; add supports with `egg layout`")
    verts, faces = design_surface(design)
    return GridModel(
        structure=st, design=design, scale=f, section=section, member_ids=member_ids,
        connection_ends=con_index, surface_vertices=verts * f, surface_faces=faces, plane_s=plane_s,
        settings={"gravity": list(st.gravity), "scale": f, "material": mat,
                  "cross_section": {"width": section.width, "thickness": section.thickness},
                  "friction": {"mu": mu, "eps": st.friction_eps, "preset": str(friction)},
                  "points_per_member": points, "anchored_connections": sorted(anchored)},
    )


def _anchor(st, c, point, normal, rod_of, members, f, h):
    fam = {m["id"]: m["family"] for m in members}
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    p = np.asarray(point, float) * f
    for k, mid in enumerate(c["members"]):
        side = -0.5 if fam[mid] == 0 else 0.5
        s = min(max(float(c["s_plane"][k]) * f, 0.0), st.rod_length(rod_of[mid]))
        st.add_support(rod_of[mid], s, point=p + side * h * n, normal=n)


def _corner_connections(design: dict) -> list:
    """Connections of the first/last members of both families (the four corners)."""
    fam = {}
    for m in design["members"]:
        fam.setdefault(m["family"], []).append(m["id"])
    if len(fam) < 2:
        return []
    ends0 = {min(fam[0]), max(fam[0])}
    ends1 = {min(fam[1]), max(fam[1])}
    return [c["id"] for c in design["connections"]
            if (c["members"][0] in ends0 and c["members"][1] in ends1)
            or (c["members"][1] in ends0 and c["members"][0] in ends1)]
