"""Write a :class:`fab.pipeline.FabPlan` to a folder: DXF, SVG, PNG, STL, CSV, HTML, JSON.

Layout of the folder (all paths in job.json are relative to it):

    job.json  bom.csv  plan.html
    panels/panel-00.dxf|svg|png                     whole board, segment windows in previews
    panels/panel-00/seg-00.dxf|svg|json             one egg.vectorjob/1 per segment, bed frame
    stickers/sheet-00.dxf|svg|png|json              PTFE foil sheets
    supports/support-00-block.stl|-mould.stl|-anchor.stl|-formwork.dxf
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from egg.contracts import fabjob, vectorjob
from egg.files import write_atomic
from egg.progress import report

from . import bom, dxf, job, plan, previews, supports, svg
from .pipeline import BoardPlan, FabPlan, board_layers, mark_features, summary
from .segments import to_bed


def _r(x: float, d: int = 4) -> float:
    return round(float(x), d)


def _count_tabs(bp, tab: float, pitch: float) -> int:
    """Number of bridges left in the board's CUT paths (see fab.segments.add_tabs)."""
    from .segments import add_tabs

    if tab <= 0:
        return 0
    n = 0
    for f in bp.features:
        if f.layer == "CUT":
            pts = f.shape.polyline()
            pieces = add_tabs(pts, tab, pitch)
            n += len(pieces) if np.allclose(pts[0], pts[-1]) else len(pieces) - 1
    return n


def _placement_record(pl, part) -> dict:
    t = pl.transform
    rec = {"part": pl.key, "kind": pl.kind, "member": pl.member, "panel": pl.board, "strip": pl.strip,
           "origin_mm": [_r(t.tx), _r(t.ty)], "rotation_deg": _r(math.degrees(t.theta), 6),
           "u_range_mm": [_r(pl.u0), _r(pl.u1)], "width_mm": _r(pl.width), "length_mm": _r(pl.u1 - pl.u0),
           "bbox_mm": [_r(v) for v in pl.bbox()],
           "along_grain": abs(math.sin(t.theta)) > 0.999}
    for key in ("piece", "pieces", "notch", "connection", "joint_u_mm", "between"):
        if key in part.info:
            rec[key] = part.info[key]
    holes, slots = [], []
    for f in part.features:
        if f.layer != "HOLES":
            continue
        if f.meta.get("kind") == "hole":
            (x, y), = t.apply([[f.shape.cx, f.shape.cy]])
            holes.append({"connection": f.meta["connection"], "u_mm": _r(f.meta["u_mm"]), "xy_mm": [_r(x), _r(y)],
                          "diameter_mm": _r(2 * f.shape.r)})
        else:
            a, b = t.apply([[f.shape.x0, f.shape.y0], [f.shape.x1, f.shape.y1]])
            slots.append({"notch": f.meta.get("notch"), "connection": f.meta.get("connection"),
                          "from_mm": _r(f.shape.x0), "to_mm": _r(f.shape.x1),
                          "xy_from_mm": [_r(a[0]), _r(a[1])], "xy_to_mm": [_r(b[0]), _r(b[1])], "width_mm": _r(2 * f.shape.r)})
    rec["holes"], rec["slots"] = holes, slots
    return rec


def _write_board(bp: BoardPlan, folder: Path, root: Path, stem: str, title: str, bed) -> dict:
    """Drawings of a board and its segments' files; the fields of fabjob.Panel/StickerSheet
    that belong to the drawings (``dxf``, ``svg``, ``png``, ``segments``)."""
    b = bp.board
    layers = board_layers(bp)
    windows = [("WINDOWS", *s.window[:2], min(s.window[2], b.width + 2), s.window[3], True) for s in bp.segments]
    feats = bp.features + mark_features(bp)
    dxf_path = dxf.write_features(folder / f"{stem}.dxf", feats)
    svg.write(folder / f"{stem}.svg", layers, (b.width, b.length),
              rects=windows, labels=[(4, s.feed_offset + 14, f"seg {s.index}") for s in bp.segments])
    previews.write_png(folder / f"{stem}.png", layers, (b.width, b.length), rects=windows, title=title)
    seg_dir = folder / stem
    segs = []
    for s, vj, secs in zip(bp.segments, bp.jobs, bp.seconds):
        vector = vectorjob.write(seg_dir / f"seg-{s.index:02d}.json", vj)
        bed_layers = to_bed(s)
        seg_dxf = dxf.write_paths(seg_dir / f"seg-{s.index:02d}.dxf", bed_layers)
        seg_svg = svg.write(seg_dir / f"seg-{s.index:02d}.svg", bed_layers, (bed[0], bed[1]))
        prev = bp.segments[s.index - 1].feed_offset if s.index else 0.0
        segs.append(fabjob.Segment(
            index=s.index, feed_offset_mm=_r(s.feed_offset), push_mm=_r(s.feed_offset - prev),
            window_mm=tuple(_r(v) for v in s.window),
            zone_mm=[[_r(x), _r(y)] for x, y in np.asarray(s.zone.exterior.coords)] if s.zone.geom_type == "Polygon" else None,
            vector=str(vector.relative_to(root)), dxf=str(seg_dxf.relative_to(root)), svg=str(seg_svg.relative_to(root)),
            align_marks_mm=[[_r(x), _r(y)] for x, y in s.align_marks],
            engrave_marks_mm=[[_r(x), _r(y)] for x, y in s.engrave_marks],
            align_marks_bed_mm=[[_r(x), _r(y)] for x, y in vj.align_marks_mm],
            path_length_mm=job.layer_lengths(s), paths={layer: len(p) for layer, p in s.paths.items()},
            laser_time_min=_r(secs / 60.0, 3)))
    return {"dxf": str(dxf_path.relative_to(root)), "svg": str((folder / f"{stem}.svg").relative_to(root)),
            "png": str((folder / f"{stem}.png").relative_to(root)), "segments": tuple(segs)}


FRAMES = {
    "panel": "x across the face grain, y along the grain = feed direction, origin at the board's front-left corner (mm)",
    "part": "u = arc length from the member's start (mm), v across; panel xy = R(rotation) (u, v) + origin",
    "bed": "origin front-left of the bed, x along the width, y along the depth = feed; bed = panel - (0, feed_offset): "
           "before segment k the panel moves push_mm toward bed -y (the front), its uncut part entering through the back flap",
    "site": "the design's frame in mm (design.json metres x 1000), z up: support positions and orientations",
}


def _support_record(b, conc, files: dict) -> fabjob.SupportBlock:
    vol = b.volume_mm3()
    return fabjob.SupportBlock(
        index=b.index, connection=b.connection, point_mm=[_r(v) for v in b.point],
        normal=[_r(v, 8) for v in b.normal], tilt_deg=_r(b.tilt_deg, 4),
        wedge_angles_deg={"slope_x": _r(b.slope_x_deg, 4), "slope_y": _r(b.slope_y_deg, 4), "tilt": _r(b.tilt_deg, 4),
                          "azimuth": _r(math.degrees(math.atan2(-b.normal[1], -b.normal[0])), 4)},
        footprint_mm=[_r(b.side), _r(b.side)], corners_xy_mm=np.round(b.corners_xy, 3).tolist(),
        corner_heights_mm=np.round(b.heights, 3).tolist(), ground_z_mm=_r(b.ground_z),
        volume_l=_r(vol * 1e-6, 4), mass_kg=_r(vol * 1e-9 * conc.density_kg_m3, 3), **files,
        placement=supports.placement(b), warnings=tuple(supports.mould_warnings(b, conc)))


def write(fp: FabPlan, out: Path, progress=None) -> fabjob.FabDocument:
    """Write every file of the plan into ``out`` and return the egg.fab/1 document (job.json)."""
    out = Path(out)
    o = fp.options
    parts = {p.key: p for p in fp.pieces + fp.plates + fp.stickers}
    panels, placements, sheets, blocks = [], [], [], []
    for k, bp in enumerate(fp.boards):
        report(progress, "fab: writing panels", k, len(fp.boards))
        rec = _write_board(bp, out / "panels", out, f"panel-{k:02d}", f"panel {k} ({bp.board.width:.0f} x {bp.board.length:.0f} mm)", o.bed)
        panels.append(fabjob.Panel(
            index=k, **rec, stock_panel=bp.board.stock, stock_offset_x_mm=_r(bp.board.stock_offset_x),
            size_mm=(_r(bp.board.width), _r(bp.board.length)), thickness_mm=fp.panel.thickness_mm,
            material=fp.panel.material, strips=bp.board.strips, parts=[p.key for p in bp.placements],
            used_length_mm=_r(max((p.bbox()[3] for p in bp.placements), default=0.0)),
            tabs={"count": _count_tabs(bp, o.tab, o.tab_pitch), "width_mm": o.tab,
                  "note": "bridges are gaps in the CUT paths: cut length = outline length - count x width"}))
        placements += [_placement_record(pl, parts[pl.key]) for pl in bp.placements]
    report(progress, "fab: writing panels", len(fp.boards), len(fp.boards))
    for k, sp in enumerate(fp.sheets):
        rec = _write_board(sp, out / "stickers", out, f"sheet-{k:02d}", f"PTFE sheet {k}", o.bed)
        stickers = [{**_placement_record(pl, parts[pl.key]), "notch": parts[pl.key].info["notch"],
                     "connection": parts[pl.key].info["connection"], "member": parts[pl.key].info["member"],
                     "face": parts[pl.key].info["face"], "angle_deg": round(parts[pl.key].info["angle_deg"], 3)}
                    for pl in sp.placements]
        sheets.append(fabjob.StickerSheet(index=k, **rec, size_mm=(_r(sp.board.width), _r(sp.board.length)),
                                          foil=fp.foil.id, stickers=stickers))
    for b in fp.blocks:
        stem = out / "supports" / f"support-{b.index:02d}"
        files = {}
        for name, mesh in (("block", supports.block_mesh(b)), ("mould", supports.mould_mesh(b, fp.concrete)),
                           ("anchor", supports.anchor_mesh(b, fp.concrete))):
            write_atomic(f"{stem}-{name}.stl", mesh.export(file_type="stl"))
            files[f"{name}_stl"] = f"supports/support-{b.index:02d}-{name}.stl"
        dxf.write_features(f"{stem}-formwork.dxf", supports.formwork_features(b, fp.concrete))
        files["formwork_dxf"] = f"supports/support-{b.index:02d}-formwork.dxf"
        blocks.append(_support_record(b, fp.concrete, files))
    s = summary(fp)
    table = bom.rows(s)
    write_atomic(out / "bom.csv", bom.to_csv(table))
    settings = fabjob.Settings(
        material=fp.panel.id, process=fp.panel.process, panel_mm=(fp.panel.length_mm, fp.panel.width_mm),
        bed_mm=tuple(o.bed), kerf_mm=o.kerf, spacing_mm=o.spacing, overlap_mm=o.overlap,
        end_allowance_mm=o.end_allowance, tab_mm=o.tab, tab_pitch_mm=o.tab_pitch, common_line=o.common_line,
        cross_grain=o.cross_grain, allow_cross_grain=o.allow_cross_grain, hole_mm=fp.hardware.hole_mm,
        hardware=fp.hardware.id, stock_explicit=bool(o.stock))
    doc = fabjob.FabDocument(
        design=fabjob.FileRef(fp.design.path, fp.design.sha256), settings=settings, frames=FRAMES,
        notes=tuple(fp.notes), nesting=fp.nest_stats, lamellas=fp.lamella_stats, panels=tuple(panels),
        placements=placements, sticker_sheets=tuple(sheets), supports=tuple(blocks),
        stickers=sum(len(sh.stickers) for sh in sheets), notches=len(fp.design.notches),
        summary={k: (v if not hasattr(v, "id") else v.id) for k, v in s.items() if k != "segment_times"})
    write_atomic(out / "plan.html", plan.render(fp, doc.to_dict(), table))
    fabjob.write(out / "job.json", doc)
    return doc
