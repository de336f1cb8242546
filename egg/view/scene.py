"""The viewer's scene: the documents of a project folder turned into one plain dict that the page
draws (pure functions, no I/O; the page's JavaScript only draws what this gives it).

Every position is in metres in the design's frame (z up). The planar grid and the fabrication
panels are flat things; they are laid on the ground plane z = z_min of the patch, beside the
surface along +x (planar grid first, then the panels, each ``gap`` apart). Every layer is
``{"label", "kind", ...}`` (``width``: its lines' width in CSS pixels); every pickable item carries ``info``, the rows shown when it is
clicked (label -> text, lengths in mm).

Layers (their keys): ``surface`` (the decimated design mesh), ``members`` (both lamella families
on the surface and the connection nodes with their ids), ``plane`` (the planar grid),
``sim`` (the simulated centrelines and nodes coloured by their distance to the design surface, mm),
``supports`` (support points and their tangent planes), ``fab`` (panels, lamella outlines and
segment windows), ``report`` (measured nodes coloured by verdict, push arrows).
"""

from __future__ import annotations

import math

import numpy as np

#: colours of the report's verdicts (any other verdict is drawn grey)
VERDICT_COLOURS = {"ok": "#2ca02c", "off": "#d62728", "borderline": "#ff9f1c", "uncertain": "#9467bd",
                   "unmeasured": "#7f7f7f"}
FAMILY_COLOURS = ("#1f5fbf", "#c2410c")
#: the layers that need a document beyond design.json (or its mesh): key, label, what is missing
MISSING = (("surface", "design surface", "surface mesh"), ("sim", "simulated grid", "sim.json"),
           ("fab", "fab panels", "fab/job.json"), ("report", "deployment check", "report.json"))
#: digits kept for coordinates in metres (0.01 mm)
DIGITS = 5


def mm(x) -> float | None:
    """A length in metres as millimetres rounded to 0.01 mm (None stays None)."""
    return None if x is None else round(1000.0 * float(x), 2)


def flat(points) -> list:
    """(n, k) array -> a flat list of rounded floats (the page's buffer layout)."""
    return np.round(np.asarray(points, float), DIGITS).ravel().tolist()


def decimate(vertices: np.ndarray, faces: np.ndarray, max_faces: int = 6000) -> tuple[np.ndarray, np.ndarray]:
    """Vertex-clustering decimation (Rossignac & Borrel 1993): vertices (n, 3) m are merged per cell
    of a cubic grid (each cell's vertices -> their mean) and faces that collapse are dropped; the
    cell doubles from 1/200 of the bounding-box diagonal until at most ``max_faces`` faces remain.
    Returns (vertices (m, 3), faces (k, 3)). A mesh already small enough is returned unchanged."""
    v, f = np.asarray(vertices, float), np.asarray(faces, np.int64)
    if len(f) <= max_faces:
        return v, f
    cell = float(np.linalg.norm(np.ptp(v, axis=0))) / 200.0
    while True:
        keys = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
        _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.ravel()
        merged = np.zeros((len(counts), 3))
        np.add.at(merged, cluster, v)
        merged /= counts[:, None]
        g = cluster[f]
        keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
        g = np.unique(g[keep], axis=0)
        if len(g) <= max_faces:
            used, g = np.unique(g, return_inverse=True)
            return merged[used], g.reshape(-1, 3)
        cell *= 2.0


def tangent_square(point, normal, size: float) -> np.ndarray:
    """The four corners (4, 3) m of a square of side ``size`` m centred at ``point`` in the plane
    with unit ``normal`` (a support's tangent plane), counter-clockwise seen from the normal."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    h = size / 2.0
    return np.asarray(point, float) + h * np.array([-u - w, u - w, u + w, -u + w])


def _rect(x0, y0, x1, y1, z) -> list:
    """A closed rectangle polyline (5, 3) in the plane z."""
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z], [x0, y0, z]]


# -- the fabrication lookup: which panel and segments cut a member, a hole -------------------------

def _segments_containing(panel: dict, box) -> list[int]:
    """Indices of the panel's segments whose bed window overlaps ``box`` (x0, y0, x1, y1) mm."""
    out = []
    for k, seg in enumerate(panel.get("segments") or []):
        w = seg.get("window_mm")
        if w and len(w) == 4 and box[0] <= w[2] and w[0] <= box[2] and box[1] <= w[3] and w[1] <= box[3]:
            out.append(int(seg.get("index", k)))
    return out


def fab_lookup(fab_doc: dict) -> tuple[dict, dict]:
    """From fab/job.json's plain dict: member id -> [(panel, part, [segments])] for every lamella
    piece, and (connection, member) -> (panel, segment) for every hole (the first segment whose
    window holds it)."""
    panels = {int(p.get("index", i)): p for i, p in enumerate(fab_doc.get("panels") or [])}
    members, holes = {}, {}
    for pl in fab_doc.get("placements") or []:
        if pl.get("member") is None or pl.get("panel") is None:
            continue
        panel = panels.get(int(pl["panel"]), {})
        box = pl.get("bbox_mm") or (0, 0, 0, 0)
        members.setdefault(int(pl["member"]), []).append(
            (int(pl["panel"]), str(pl.get("part", "")), _segments_containing(panel, box)))
        for hole in pl.get("holes") or []:
            xy = hole.get("xy_mm")
            if xy is None or hole.get("connection") is None:
                continue
            segs = _segments_containing(panel, (xy[0], xy[1], xy[0], xy[1]))
            holes[(int(hole["connection"]), int(pl["member"]))] = (int(pl["panel"]), segs[0] if segs else None)
    return members, holes


def _cut_text(pieces) -> str:
    return "; ".join(f"{part or 'part'} on panel {p}, segment{'s' if len(s) != 1 else ''} "
                     f"{', '.join(map(str, s)) or '?'}" for p, part, s in pieces) or "not placed"


# -- the scene -------------------------------------------------------------------------------------

def build_scene(design, surface: tuple[np.ndarray, np.ndarray] | None = None, sim=None,
                sim_distances: dict | None = None, fab=None, report=None, *, title: str = "",
                notes: tuple[str, ...] = (), max_faces: int = 6000) -> dict:
    """The scene of a project as a plain dict (JSON-able).

    ``design`` an :class:`egg.contracts.design.Design`, or a sequence of them (the modules of a
    split patch, ``egg.modules/1``: ids are then prefixed ``module k``); ``surface`` (vertices
    (n, 3) m, faces (k, 3)) of its mesh or None; ``sim`` an :class:`egg.contracts.sim.Sim` or
    None, with ``sim_distances`` {"centerlines": {member: (n,) m}, "nodes": {connection: m}}, the
    distances of its points to the (scaled) design surface; ``fab`` an
    :class:`egg.contracts.fabjob.FabJob` or None; ``report`` an
    :class:`egg.contracts.report.Report` or None. Their per-connection data go to the design
    they were made from (its sha256; the only one for a single design). ``notes`` are shown on
    the page (documents not found or not matching). Missing optional fields are tolerated.
    """
    designs = (design,) if hasattr(design, "members") else tuple(design)
    patch = np.concatenate([m.surface for d in designs for m in d.members])
    lo, hi = patch.min(axis=0), patch.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
    gap, z0 = 0.15 * span, float(lo[2])
    spacing = _spacing(designs[0])
    layers = {}
    if surface is not None:
        v, f = decimate(surface[0], surface[1], max_faces)
        layers["surface"] = {"label": "design surface", "kind": "mesh", "positions": flat(v),
                             "indices": np.asarray(f, np.int64).ravel().tolist(), "colour": "#c8ccd4",
                             "info": {"mesh": f"{len(surface[1])} faces ({len(f)} shown)",
                                      "file": designs[0].surface.path}}
    owner = {kind: _owner(designs, doc) for kind, doc in (("sim", sim), ("fab", fab), ("report", report))}
    members = {"label": "lamellas and connections", "kind": "grid", "lines": [], "nodes": [], "width": 3,
               "node_colour": "#222222", "radius": round(0.12 * spacing, DIGITS)}
    plane = {"label": "planar grid", "kind": "grid", "lines": [], "nodes": [], "width": 2, "node_colour": "#444444",
             "radius": round(0.08 * spacing, DIGITS)}
    supports = {"label": "supports and tangent planes", "kind": "supports", "colour": "#0b7285",
                "radius": round(0.18 * spacing, DIGITS), "items": []}
    x_next = float(hi[0] + gap)
    for k, d in enumerate(designs):
        prefix = f"module {k} " if len(designs) > 1 else ""
        mine = {kind: doc if owner[kind] == k else None for kind, doc in (("sim", sim), ("fab", fab), ("report", report))}
        lines, nodes = _grid_items(d, prefix, mine["sim"], sim_distances if mine["sim"] else None, mine["fab"],
                                   mine["report"])
        members["lines"] += lines
        members["nodes"] += nodes
        lines, nodes, x_next = _plane_items(d, prefix, x_next, float(lo[1]), z0)
        plane["lines"] += lines
        plane["nodes"] += nodes
        x_next += gap
        supports["items"] += _support_items(d, prefix, spacing)
    layers["members"] = members
    layers["plane"] = plane
    if sim is not None:
        layers["sim"] = _sim_layer(sim, sim_distances or {}, spacing)
    layers["supports"] = supports
    if fab is not None:
        layers["fab"] = _fab_layer(fab.raw, x_next, float(lo[1]), z0, gap)
    if report is not None:
        layers["report"] = _report_layer(report, spacing, span)

    every = [np.asarray(x).reshape(-1, 3) for x in _all_points(layers)]
    pts = np.concatenate(every)
    notes = list(notes) + [f"deployment check: {w}" for w in getattr(report, "warnings", ())]
    missing = {key: f"{label} (no {what})" for key, label, what in MISSING if key not in layers}
    return {"title": title or "EGG project", "units": "m", "layers": layers, "missing": missing, "notes": notes,
            "family_colours": list(FAMILY_COLOURS),
            "bounds": {"min": flat(pts.min(axis=0)), "max": flat(pts.max(axis=0))},
            "patch": {"min": flat(lo), "max": flat(hi)}}


def _owner(designs, doc) -> int | None:
    """Which of ``designs`` the document ``doc`` was made from: the one whose sha256 it records
    (the only one for a single design; None when nothing matches or there is no document)."""
    if doc is None:
        return None
    if len(designs) == 1:
        return 0
    ref = getattr(doc, "design", None)
    for k, d in enumerate(designs):
        if ref is not None and d.source is not None and ref.sha256 and ref.sha256 == d.source.sha256:
            return k
    return None


def _grid_items(design, prefix: str, sim, sim_distances, fab, report) -> tuple[list, list]:
    """The members (surface polylines) and connections (points with ids) of one design, with
    what the simulation, the fab job and the deployment check say about each."""
    cut_members, cut_holes = fab_lookup(fab.raw) if fab is not None else ({}, {})
    sim_nodes = {} if sim is None else sim.node_by_connection
    sim_dist = (sim_distances or {}).get("nodes", {})
    rep_nodes = {} if report is None else {n.connection: n for n in report.nodes}
    notch_of = {(n.connection, n.member): n for n in design.notches}
    stress = {} if sim is None else {s.member: s for s in sim.stress}
    lines, nodes = [], []
    for m in design.members:
        info = {"member": m.id, "family": m.family, "boundary": "yes" if m.boundary else "no",
                "length (mm)": mm(m.length), "connections": len(m.connections)}
        if prefix:
            info = {"module": prefix.split()[1], **info}
        if m.id in stress:
            s = stress[m.id]
            info["peak bending stress (MPa)"] = round(s.sigma_max / 1e6, 2) if math.isfinite(s.sigma_max) else None
            info["utilisation"] = round(s.utilisation, 3) if math.isfinite(s.utilisation) else None
        if fab is not None:
            info["cut from"] = _cut_text(cut_members.get(m.id, []))
        lines.append({"id": f"{prefix}member {m.id}", "points": flat(m.surface), "colour": FAMILY_COLOURS[m.family % 2],
                      "info": info})
    for c in design.connections:
        info = {"connection": c.id, "members": f"{c.members[0]} and {c.members[1]}",
                "boundary": "yes" if c.boundary else "no",
                "s on surface (mm)": f"{mm(c.s[0])}, {mm(c.s[1])}",
                "s in plane (mm)": f"{mm(c.s_plane[0])}, {mm(c.s_plane[1])}"}
        if prefix:
            info = {"module": prefix.split()[1], **info}
        for mid in c.members:
            n = notch_of.get((c.id, mid))
            if n is not None:
                info[f"notch on member {mid} (mm)"] = f"{mm(n.start)} to {mm(n.end)}"
        if c.id in sim_nodes:
            info["simulated: moved (mm)"] = mm(np.linalg.norm(sim_nodes[c.id].point / sim.settings.scale - c.point))
        if c.id in sim_dist:
            info["simulated: distance to surface (mm)"] = mm(sim_dist[c.id])
        if c.id in rep_nodes:
            r = rep_nodes[c.id]
            info["verdict"] = r.verdict
            info["measured deviation (mm)"] = mm(r.distance)
        if fab is not None:
            for mid in c.members:
                panel, seg = cut_holes.get((c.id, mid), (None, None))
                info[f"hole on member {mid}"] = "not placed" if panel is None else f"panel {panel}, segment {seg}"
        label = f"{prefix.split()[1]}.{c.id}" if prefix else str(c.id)
        nodes.append({"id": f"{prefix}connection {c.id}", "label": label, "point": flat(c.point), "info": info})
    return lines, nodes


def _plane_items(design, prefix: str, x0: float, y0: float, z: float) -> tuple[list, list, float]:
    """The planar grid of one design laid on the plane z with its lower-left corner at (x0, y0);
    returns its members, its connections and the x where it ends."""
    pts = np.concatenate([m.plane for m in design.members])
    p_lo, p_hi = pts.min(axis=0), pts.max(axis=0)
    shift = np.array([x0 - p_lo[0], y0 - p_lo[1]])

    def lift(xy):
        xy = np.atleast_2d(xy) + shift
        return np.column_stack([xy, np.full(len(xy), z)])

    lines = [{"id": f"{prefix}member {m.id} (planar)", "points": flat(lift(m.plane)),
              "colour": FAMILY_COLOURS[m.family % 2],
              "info": {"member": m.id, "family": m.family, "length (mm)": mm(m.length), "state": "planar"}}
             for m in design.members]
    nodes = [{"id": f"{prefix}connection {c.id} (planar)", "point": flat(lift(c.point_plane)[0]),
              "info": {"connection": c.id, "members": f"{c.members[0]} and {c.members[1]}",
                       "s in plane (mm)": f"{mm(c.s_plane[0])}, {mm(c.s_plane[1])}", "state": "planar"}}
             for c in design.connections]
    return lines, nodes, float(p_hi[0] + shift[0])


def _support_items(design, prefix: str, spacing: float) -> list:
    """Each support of one design: its point and the square of its tangent plane."""
    return [{"id": f"{prefix}support at connection {s.connection}", "point": flat(s.point),
             "square": flat(tangent_square(s.point, s.normal, 0.8 * spacing)),
             "info": {"support at connection": s.connection, "point (mm)": ", ".join(f"{mm(x)}" for x in s.point),
                      "normal": ", ".join(f"{x:.3f}" for x in s.normal),
                      "tilt (deg)": round(math.degrees(math.acos(max(-1.0, min(1.0, float(s.normal[2]))))), 2)}}
            for s in design.supports]


def _spacing(design) -> float:
    """A typical distance between neighbouring connections (m): the median gap along members."""
    gaps = []
    by_id = design.connection_by_id
    for m in design.members:
        pts = [by_id[c].point for c in m.connections if c in by_id]
        gaps += [float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:])]
    return float(np.median(gaps)) if gaps else 0.05 * float(np.ptp(design.corners[:, 0]) or 1.0)


def _all_points(layers: dict):
    for layer in layers.values():
        if "positions" in layer:
            yield layer["positions"]
        for key in ("lines", "nodes", "items", "outlines"):
            for item in layer.get(key, []):
                for field in ("points", "point", "square", "measured", "target"):
                    if item.get(field) is not None:
                        yield item[field]


def _sim_layer(sim, distances: dict, spacing: float) -> dict:
    """Simulated centrelines and nodes, at design scale (divided by the scale factor f), with the
    distance of each point to the scaled design surface in mm (what is built, at scale f)."""
    f = sim.settings.scale
    per_line = distances.get("centerlines", {})
    per_node = distances.get("nodes", {})
    lines = []
    for mid, pts in sorted(sim.centerlines.items()):
        d = per_line.get(mid)
        lines.append({"id": f"member {mid} (simulated)", "points": flat(pts / f),
                      "values": None if d is None else [mm(x) for x in d],
                      "info": {"member": mid, "state": "simulated",
                               "largest distance to surface (mm)": None if d is None or not len(d) else mm(np.max(d))}})
    nodes = [{"id": f"connection {n.connection} (simulated)", "point": flat(n.point / f),
              "value": mm(per_node.get(n.connection)),
              "info": {"connection": n.connection, "state": "simulated",
                       "distance to surface (mm)": mm(per_node.get(n.connection)), "screw gap (mm)": mm(n.gap)}}
             for n in sim.nodes]
    values = [x for line in lines for x in (line["values"] or [])] + [n["value"] for n in nodes if n["value"] is not None]
    dev = sim.deviation
    return {"label": "simulated grid (distance to surface)", "kind": "grid", "lines": lines, "nodes": nodes, "width": 3,
            "radius": round(0.1 * spacing, DIGITS),
            "scale_mm": [0.0, max(values, default=0.0) or 1.0],
            "info": {"scale factor": f, "converged": sim.converged, "NRMSE (mm)": mm(dev.nrmse),
                     "mean (mm)": mm(dev.mean), "max (mm)": mm(dev.max)}}


def _fab_layer(doc: dict, x0: float, y0: float, z: float, gap: float) -> dict:
    """The lamella panels laid flat from x0 along +x (panel frame mm -> m): panel outlines, every
    placed part's bounding box and every segment's bed window (clipped to its panel)."""
    outlines = []
    x = x0
    for i, panel in enumerate(doc.get("panels") or []):
        w, h = (float(v) / 1000.0 for v in (panel.get("size_mm") or (0, 0)))
        idx = int(panel.get("index", i))
        outlines.append({"id": f"panel {idx}", "points": _rect(x, y0, x + w, y0 + h, z), "colour": "#8d6e63",
                         "info": {"panel": idx, "size (mm)": f"{mm(w)} x {mm(h)}",
                                  "material": panel.get("material", ""), "segments": len(panel.get("segments") or [])}})
        for pl in doc.get("placements") or []:
            if pl.get("panel") is None or int(pl["panel"]) != idx or not pl.get("bbox_mm"):
                continue
            bx = [float(v) / 1000.0 for v in pl["bbox_mm"]]
            outlines.append({"id": f"part {pl.get('part', '')}", "colour": "#5d4037",
                             "points": _rect(x + bx[0], y0 + bx[1], x + bx[2], y0 + bx[3], z + 1e-4),
                             "info": {"part": pl.get("part", ""), "member": pl.get("member"), "panel": idx,
                                      "length (mm)": pl.get("length_mm"), "width (mm)": pl.get("width_mm"),
                                      "segments": ", ".join(map(str, _segments_containing(panel, pl["bbox_mm"])))}})
        for k, seg in enumerate(panel.get("segments") or []):
            win = seg.get("window_mm")
            if not win or len(win) != 4:
                continue
            a = [max(0.0, float(win[0]) / 1000), max(0.0, float(win[1]) / 1000),
                 min(w, float(win[2]) / 1000), min(h, float(win[3]) / 1000)]
            sid = int(seg.get("index", k))
            outlines.append({"id": f"panel {idx} segment {sid}", "colour": ("#e8590c", "#1971c2")[sid % 2],
                             "points": _rect(x + a[0], y0 + a[1], x + a[2], y0 + a[3], z + 2e-4 * (1 + sid)),
                             "info": {"panel": idx, "segment": sid, "feed offset (mm)": seg.get("feed_offset_mm"),
                                      "push before it (mm)": seg.get("push_mm"),
                                      "bed window (mm)": ", ".join(str(v) for v in win),
                                      "laser time (min)": seg.get("laser_time_min")}})
        x += w + gap
    return {"label": "fab panels and segment windows", "kind": "outlines", "outlines": outlines}


def _report_layer(report, spacing: float, span: float) -> dict:
    """Measured nodes (their targets when unmeasured) coloured by verdict, and the report's push
    arrows (egg.deploy/1 ``nodes[].push``: what the crew is told, none where the report holds its
    instructions back) from each measured node; arrows are drawn ``arrow_scale`` times longer than
    true so the longest is 8% of the patch."""
    items, pushes = [], []
    for n in report.nodes:
        push = n.push
        push = None if push is None else np.asarray(push, float)
        if push is not None and n.measured is not None and np.linalg.norm(push) > 0:
            pushes.append(float(np.linalg.norm(push)))
        else:
            push = None
        info = {"connection": n.connection, "tag": n.tag, "verdict": n.verdict,
                "distance (mm)": mm(n.distance), "normal deviation (mm)": mm(n.normal_deviation),
                "uncertainty (mm)": mm(n.uncertainty), "views": n.views}
        if push is not None:
            info["push (mm): x, y, z"] = ", ".join(f"{mm(x)}" for x in push)
            info["push up (mm)"] = mm(push[2])
            info["push sideways (mm)"] = mm(math.hypot(push[0], push[1]))
        if n.reason:
            info["reason"] = n.reason
        if n.note:
            info["note"] = n.note
        items.append({"id": f"node {n.connection} ({n.verdict})", "connection": n.connection,
                      "point": flat(n.measured if n.measured is not None else n.target),
                      "target": flat(n.target), "measured": None if n.measured is None else flat(n.measured),
                      "push": None if push is None else flat(push),
                      "colour": VERDICT_COLOURS.get(n.verdict, "#7f7f7f"), "info": info})
    scale = 0.08 * span / max(pushes) if pushes else 1.0
    return {"label": "deployment check (verdicts, push arrows)", "kind": "report", "items": items,
            "radius": round(0.14 * spacing, DIGITS), "arrow_scale": round(scale, 3),
            "verdict_colours": VERDICT_COLOURS,
            "info": {"tolerance (mm)": mm(report.settings.tolerance), **{k: v for k, v in report.summary.items()
                                                                         if k in VERDICT_COLOURS}}}
