"""An independent checker of egg fab's output (issue 4, "How we will check it").

It reads only the DXF files (ezdxf) and job.json and recomputes everything from design.json
with shapely/numpy; it does not call fab's geometry code.
"""

from __future__ import annotations

import json
import math

import ezdxf
import numpy as np
import pytest
from fab_designs import cylinder, layout
from shapely.geometry import LineString, Polygon
from shapely.strtree import STRtree

import fab

TOL = 0.1  # mm, the tolerance for hole and slot positions


@pytest.fixture(scope="module", params=["cylinder", "pavilion", "archway"])
def run(request, tmp_path_factory):
    """(design dict, output folder, job.json, kerf mm) for an exact cylinder grid and two real layouts.

    The cylinder's 2.6 m members are spliced and cut in many segments on a 700 mm wide panel.
    The archway has spliced lamellas and steep supports; it caught feed offsets whose rounding in
    the job files made neighbouring segments overlap by 1e-4 mm (fixed: offsets on a 1 um grid).
    """
    tmp = tmp_path_factory.mktemp(request.param)
    if request.param == "cylinder":
        dpath = cylinder(tmp, n_members=4, width=2.6, radius=3.0, notch_slack=0.01)
        kw = {"panel": (2.5, 0.7), "bed": (1.0, 0.5), "kerf": 0.0002, "overlap": 0.02}
    else:
        dpath = layout(tmp, request.param, members=(8, 8))
        kw = {}
    doc = fab.run_fab(dpath, tmp / "fab", **kw).to_dict()
    return json.loads(dpath.read_text()), tmp / "fab", doc, doc["settings"]["kerf_mm"]


def _dxf(path):
    doc = ezdxf.readfile(path)
    return doc, doc.modelspace()


def _lw_points(e):
    return np.array([(p[0], p[1]) for p in e.get_points("xy")])


def test_fab_dxf_files_are_r2000_mm_audited_without_text(run):
    _, out, doc, _ = run
    files = list(out.rglob("*.dxf"))
    assert len(files) >= len(doc["panels"]) + 1
    for f in files:
        d, msp = _dxf(f)
        assert d.header["$INSUNITS"] == 4
        assert d.dxfversion >= "AC1015"
        assert not d.audit().has_errors
        kinds = {e.dxftype() for e in msp}
        assert kinds <= {"LWPOLYLINE", "CIRCLE", "LINE", "ARC"}, kinds
        assert {e.dxf.layer for e in msp} <= {"CUT", "HOLES", "ENGRAVE", "MARKS", "WINDOWS"}


def test_fab_every_lamella_once_inside_panel_along_grain_no_overlap(run):
    design, out, doc, kerf = run
    lam = [p for p in doc["placements"] if p["kind"] == "lamella"]
    # every member covered exactly once by its pieces: [-allowance, length + allowance], contiguous
    allowance = doc["settings"]["end_allowance_mm"]
    for m in design["members"]:
        pieces = sorted((p for p in lam if p["member"] == m["id"]), key=lambda p: p["u_range_mm"][0])
        assert pieces, m["id"]
        assert pieces[0]["u_range_mm"][0] == pytest.approx(-allowance, abs=1e-3)
        assert pieces[-1]["u_range_mm"][1] == pytest.approx(m["length"] * 1000 + allowance, abs=1e-3)
        for a, b in zip(pieces, pieces[1:]):
            assert a["u_range_mm"][1] == pytest.approx(b["u_range_mm"][0], abs=1e-6)
    for panel in doc["panels"]:
        W, L = panel["size_mm"]
        _, msp = _dxf(out / panel["dxf"])
        outlines = [Polygon(_lw_points(e)) for e in msp.query("LWPOLYLINE[layer=='CUT']") if e.closed]
        mine = [p for p in doc["placements"] if p["panel"] == panel["index"]]
        assert len(outlines) == len(mine)  # one closed outline per placed part, no more
        for poly in outlines:
            x0, y0, x1, y1 = poly.bounds
            assert -1e-6 <= x0 and x1 <= W + 1e-6 and -1e-6 <= y0 and y1 <= L + 1e-6
            assert (y1 - y0) > (x1 - x0)  # long axis along the grain (panel y)
        # kerf respected: outlines grown by kerf/2 do not overlap
        grown = [p.buffer(kerf / 2, join_style="mitre") for p in outlines]
        tree = STRtree(grown)
        for i, g in enumerate(grown):
            for j in tree.query(g):
                if j != i:
                    assert g.intersection(grown[j]).area < 1e-6


def _slot_axis(pts, bulges):
    """Centre-line end points of an obround LWPOLYLINE (two straight sides, two half circles)."""
    ends = []
    for k in range(4):
        if abs(bulges[k]) > 0.5:
            ends.append((pts[k] + pts[(k + 1) % 4]) / 2)
    return ends


def test_fab_holes_and_slots_match_design(run):
    design, out, doc, _ = run
    notches = {(n["connection"], n["member"]): n for n in design["notches"]}
    place = {}
    for p in doc["placements"]:
        if p["kind"] == "lamella":
            place.setdefault(p["member"], []).append(p)
    circles, slots = {}, {}
    for panel in doc["panels"]:
        _, msp = _dxf(out / panel["dxf"])
        circles[panel["index"]] = np.array([[e.dxf.center.x, e.dxf.center.y] for e in msp.query("CIRCLE[layer=='HOLES']")])
        sl = []
        for e in msp.query("LWPOLYLINE[layer=='HOLES']"):
            pts = np.array([(v[0], v[1]) for v in e.get_points("xy")])
            bul = [v[4] for v in e.get_points()]
            sl.append(_slot_axis(pts, bul))
        slots[panel["index"]] = sl
    n_checked = 0
    for c in design["connections"]:
        for k, mid in enumerate(c["members"]):
            u = c["s_plane"][k] * 1000
            piece = [p for p in place[mid] if p["u_range_mm"][0] <= u <= p["u_range_mm"][1]]
            assert len(piece) == 1
            p = piece[0]
            th = math.radians(p["rotation_deg"])
            R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            to_panel = lambda uu: R @ np.array([uu, 0.0]) + np.array(p["origin_mm"])  # noqa: E731
            if (c["id"], mid) in notches:
                n = notches[(c["id"], mid)]
                a, b = to_panel(n["from"] * 1000), to_panel(n["to"] * 1000)
                best = min(slots[p["panel"]], key=lambda s: min(np.linalg.norm(s[0] - a) + np.linalg.norm(s[1] - b),
                                                                np.linalg.norm(s[1] - a) + np.linalg.norm(s[0] - b)))
                d = min(max(np.linalg.norm(best[0] - a), np.linalg.norm(best[1] - b)),
                        max(np.linalg.norm(best[1] - a), np.linalg.norm(best[0] - b)))
                assert d <= TOL
            else:
                d = np.min(np.linalg.norm(circles[p["panel"]] - to_panel(u), axis=1))
                assert d <= TOL
            n_checked += 1
    assert n_checked == 2 * len(design["connections"])


def test_fab_every_path_in_exactly_one_segment_and_inside_the_bed(run):
    _, out, doc, _ = run
    bw, bd = doc["settings"]["bed_mm"]
    for panel in doc["panels"]:
        _, msp = _dxf(out / panel["dxf"])
        outline_len = sum(LineString(np.vstack([_lw_points(e), _lw_points(e)[:1]])).length
                          for e in msp.query("LWPOLYLINE[layer=='CUT']"))
        holes = np.array([[e.dxf.center.x, e.dxf.center.y] for e in msp.query("CIRCLE[layer=='HOLES']")])
        found_holes = []
        cut_pieces = []
        n_parts = len([p for p in doc["placements"] if p["panel"] == panel["index"]])
        for seg in panel["segments"]:
            vj = json.loads((out / seg["vector"]).read_text())
            assert vj["schema"] == "egg.vectorjob/1" and vj["units"] == "mm"
            names = [layer["name"] for layer in vj["layers"]]
            assert names == sorted(names, key=["ENGRAVE", "MARKS", "HOLES", "CUT"].index)  # inner before outline
            for layer in vj["layers"]:
                for path in layer["paths"]:
                    pts = np.asarray(path)
                    assert pts[:, 0].min() >= -1e-6 and pts[:, 0].max() <= bw + 1e-6
                    assert pts[:, 1].min() >= -1e-6 and pts[:, 1].max() <= bd + 1e-6
                    panel_pts = pts + [0, seg["feed_offset_mm"]]
                    if layer["name"] == "CUT":
                        cut_pieces.append(LineString(panel_pts))
                    elif layer["name"] == "HOLES" and np.allclose(pts[0], pts[-1]):
                        found_holes.append(panel_pts[:-1].mean(0))
        # no double cut: the pieces overlap nowhere; no gap: their length is the outline minus bridges
        total = sum(g.length for g in cut_pieces)
        tabs = panel["tabs"]
        assert tabs["count"] >= 2 * n_parts  # at least one bridge on each long edge of every part
        assert total == pytest.approx(outline_len - tabs["count"] * tabs["width_mm"], abs=1e-3)
        for i, a in enumerate(cut_pieces):
            for b in cut_pieces[i + 1:]:
                if a.distance(b) < 1e-9:
                    assert a.intersection(b).length < 1e-6
        # every engraving, mark and hole/slot of the panel drawing appears in exactly one segment
        counts = {}
        for seg in panel["segments"]:
            for layer in json.loads((out / seg["vector"]).read_text())["layers"]:
                counts[layer["name"]] = counts.get(layer["name"], 0) + len(layer["paths"])
        for layer in ("ENGRAVE", "MARKS"):
            assert counts.get(layer, 0) == len(msp.query(f"LWPOLYLINE[layer=='{layer}']"))
        assert counts.get("HOLES", 0) == len(msp.query("CIRCLE[layer=='HOLES']")) + len(msp.query("LWPOLYLINE[layer=='HOLES']"))
        # every round hole of the panel drawing is cut once (polygon centroid = circle centre)
        found = np.array(found_holes)
        for h in holes:
            assert np.sum(np.linalg.norm(found - h, axis=1) < 0.05) == 1


def test_fab_stickers_one_per_notch_and_supports_match_normals(run):
    design, out, doc, _ = run
    stickers = [s for sheet in doc["sticker_sheets"] for s in sheet["stickers"]]
    assert len(stickers) == len(design["notches"]) == doc["stickers"]
    assert sorted(s["notch"] for s in stickers) == list(range(len(design["notches"])))
    assert len(doc["supports"]) == len(design["supports"])
    for s, d in zip(doc["supports"], design["supports"]):
        n = np.asarray(d["normal"]) / np.linalg.norm(d["normal"])
        n = n if n[2] > 0 else -n
        assert s["wedge_angles_deg"]["tilt"] == pytest.approx(math.degrees(math.acos(n[2])), abs=1e-3)
        assert s["wedge_angles_deg"]["slope_x"] == pytest.approx(math.degrees(math.atan(-n[0] / n[2])), abs=1e-3)
        assert s["wedge_angles_deg"]["slope_y"] == pytest.approx(math.degrees(math.atan(-n[1] / n[2])), abs=1e-3)


def test_fab_support_block_top_face_is_the_tangent_plane(run):
    import trimesh

    design, out, doc, _ = run
    for s, d in zip(doc["supports"], design["supports"]):
        mesh = trimesh.load(out / s["block_stl"])
        assert mesh.is_watertight
        # prism cut by a plane: volume = footprint area x mean corner height
        a = s["footprint_mm"][0]
        assert mesh.volume * 1e-6 == pytest.approx(a * a * np.mean(s["corner_heights_mm"]) * 1e-6, rel=1e-5)
        n = np.asarray(d["normal"]) / np.linalg.norm(d["normal"])
        n = n if n[2] > 0 else -n
        up = mesh.face_normals[mesh.face_normals[:, 2] > 0.3]
        assert np.max(up @ n) == pytest.approx(1.0, abs=1e-6)  # STL stores float32
        mould = trimesh.load(out / s["mould_stl"])
        assert mould.is_watertight and mould.volume > 0


def test_fab_svg_previews_are_in_millimetres_and_show_every_segment_window(run):
    import xml.etree.ElementTree as ET

    _, out, doc, _ = run
    for panel in doc["panels"]:
        root = ET.parse(out / panel["svg"]).getroot()
        assert root.get("width").endswith("mm") and root.get("height").endswith("mm")
        vb = [float(v) for v in root.get("viewBox").split()]
        assert vb[2:] == pytest.approx(panel["size_mm"], abs=1e-3)
        rects = [r for r in root.iter("{http://www.w3.org/2000/svg}rect") if r.get("stroke-dasharray")]
        assert len(rects) == len(panel["segments"])
        assert (out / panel["png"]).stat().st_size > 1000
