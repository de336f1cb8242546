"""The printable cutting and assembly plan (HTML, one page per step when printed).

A technician follows it top to bottom: rip the stock panels, cut every board segment by
segment (how far to push, which marks to align), stickers, splices, assembly, supports.
"""

from __future__ import annotations

import html

_CSS = """body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}
h2{border-bottom:2px solid #c33;margin-top:2em} table{border-collapse:collapse;margin:.5em 0}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:left} .step{page-break-inside:avoid}
img{max-width:100%;border:1px solid #ddd} .note{background:#fff3cd;padding:.5em}
@media print{h2{page-break-before:always}}"""


def _table(rows, head) -> str:
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{b}</table>"


def render(fp, doc: dict, bom_rows) -> str:
    o = fp.options
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>EGG fabrication plan</title><style>{_CSS}</style></head><body>",
           "<h1>Elastic geodesic grid: cutting and assembly plan</h1>",
           f"<p>Design <code>{html.escape(doc['design']['path'])}</code> (sha256 {doc['design']['sha256'][:12]}), "
           f"panel preset <b>{html.escape(fp.panel.id)}</b>, bed {o.bed[0]:g} x {o.bed[1]:g} mm, kerf {o.kerf:g} mm, "
           f"overlap {o.overlap:g} mm.</p>"]
    for n in fp.notes:
        out.append(f"<p class='note'>{html.escape(n)}</p>")
    out.append("<h2>Bill of materials</h2>" + _table(bom_rows, ["item", "quantity", "unit", "note"]))
    ns = fp.nest_stats
    out.append(f"<p>Yield {100 * ns.get('yield', 0):.1f}% of {ns.get('stock_panels', 0)} stock panel(s) "
               f"(area lower bound: {ns.get('stock_panels_area_lower_bound', 0)} panel(s)); {ns.get('strips', 0)} strips "
               f"(1D lower bound {ns.get('strips_lower_bound', 0)}).</p>")
    out.append("<h2>Step 1: rip the stock panels into boards</h2><ol>")
    for p in doc["panels"]:
        out.append(f"<li>Board <b>{p['index']}</b>: from stock panel {p['stock_panel']}, {p['size_mm'][0]:.1f} mm wide "
                   f"starting {p['stock_offset_x_mm']:.1f} mm from its long edge, full length {p['size_mm'][1]:.0f} mm. "
                   "Saw ALONG the face grain. Write the board number on the end that goes first (its front edge, y = 0).</li>")
    out.append("</ol>")
    for p in doc["panels"]:
        out.append(f"<h2>Step 2.{p['index']}: laser-cut board {p['index']}</h2>")
        out.append(f"<p><img src='{p['svg']}' alt='board {p['index']}'></p>")
        out.append("<p>Face grain runs along the feed (the board's length). Open the pass-through flaps, lay the board "
                   "with its numbered end at the front of the bed and its front-left corner on the bed origin against the "
                   "left fence; the rest sticks out through the back flap. Before each further segment move the board "
                   "toward the front of the machine by the push distance (its uncut part comes in through the back flap) "
                   "and align the two engraved crosses on the listed bed positions (laser pointer or camera). Each segment "
                   "cuts engraving, then marks, then holes, then outlines. Do not remove parts until the last segment: "
                   "bridges keep them in the board.</p>")
        rows = []
        for s in p["segments"]:
            marks = "; ".join(f"({x:.1f}, {y:.1f})" for x, y in s["align_marks_bed_mm"]) or "board corner on the bed origin"
            rows.append([s["index"], f"{s['push_mm']:.1f}", f"{s['feed_offset_mm']:.1f}", marks, s["vector"],
                         f"{s['laser_time_min']:.1f}" if s["laser_time_min"] is not None else ""])
        out.append(_table(rows, ["segment", "push forward by (mm)", "total feed (mm)", "align these crosses at bed x, y (mm)",
                                 "job file", "laser min"]))
    out.append("<h2>Step 3: PTFE stickers</h2><p>Cut each foil sheet (one job each). Caution: laser-cutting PTFE releases "
               "toxic fumes; use a knife plotter or a laser and extraction approved for PTFE. Stick sticker N<i>k</i> on the "
               "face of its lamella that touches the crossing lamella, its slot over the notch slot: the engraved (top) face "
               "of family 0 lamellas, the plain (bottom) face of family 1 lamellas (family 1 lies on top).</p>")
    for s in doc["sticker_sheets"]:
        out.append(f"<p>Sheet {s['index']}: {len(s['stickers'])} stickers, file {s['segments'][0]['vector']}<br>"
                   f"<img src='{s['svg']}' alt='sheet {s['index']}' style='max-width:30em'></p>")
    if fp.plates:
        out.append("<h2>Step 4: splice the long lamellas</h2>" + _table(
            [[p.key, " + ".join(p.info["between"]), f"{p.info['joint_u_mm']:.1f}", f"{p.length:.0f}"] for p in fp.plates],
            ["plate", "joins", "joint at (mm from member start)", "plate length (mm)"]) +
            "<p>Butt the pieces end to end (labels up, arrows pointing the same way), glue the plate under the joint, clamp flat.</p>")
    hw = fp.hardware
    out.append(f"<h2>Step 5: assemble the grid flat</h2><p>Lay family 0 lamellas labels up, family 1 on top. At every connection "
               f"C<i>n</i>: {hw.screw} screw through washer, brass shell ({hw.shell_od_mm:g} mm) through both lamellas, washer, "
               "lock nut; tighten only until the lamellas can still rotate and slide in the notches.</p>")
    out.append("<h2>Step 6: cast the supports</h2>" + _table(
        [[s["index"], s["connection"], f"{s['wedge_angles_deg']['tilt']:.2f}", f"{s['wedge_angles_deg']['slope_x']:.2f}",
          f"{s['wedge_angles_deg']['slope_y']:.2f}", " / ".join(f"{h:.0f}" for h in s["corner_heights_mm"]), f"{s['volume_l']:.2f}",
          f"{s['mass_kg']:.1f}"] for s in doc["supports"]],
        ["block", "connection", "tilt (deg)", "slope x (deg)", "slope y (deg)", "corner heights (mm)", "volume (l)", "mass (kg)"]) +
        "<p>Cast each block upside down in its mould (printed STL or plywood formwork DXF) with the anchor rod along the "
        "normal through the hole in the mould floor (printed moulds have the bore when the manifold3d boolean engine is "
        "installed; otherwise drill it where the anchor STL shows; the formwork floor board has "
        "the hole); the rod's protruding end passes through the mould floor, so stand the mould on two battens. "
        "Place the blocks at the support points, fix the grid to two supports, then deploy.</p>")
    out.append("</body></html>")
    return "\n".join(out)
