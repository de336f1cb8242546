"""The printable cutting and assembly plan (HTML, one page per step when printed, readable on a
768 px tablet).

A technician follows it top to bottom: rip the stock panels, cut every board segment by
segment (how far to push, which marks to align), stickers, splices, assembly, supports (where
and how each block stands on site). Steps are numbered without gaps.
"""

from __future__ import annotations

import html

_CSS = """*{box-sizing:border-box} body{font-family:sans-serif;max-width:60em;margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}
h2{border-bottom:2px solid #c33;margin-top:2em} table{border-collapse:collapse;margin:.5em 0}
.wide{overflow-x:auto;-webkit-overflow-scrolling:touch;max-width:100%}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:left;vertical-align:top} .step{page-break-inside:avoid}
img{max-width:100%;height:auto;border:1px solid #ddd} .note{background:#fff3cd;padding:.5em}
code{word-break:break-all}
@media (max-width:800px){body{margin:.5em auto;font-size:15px} td,th{padding:2px 4px}}
@media print{h2{page-break-before:always} .wide{overflow:visible}}"""


def _table(rows, head) -> str:
    h = "".join(f"<th>{html.escape(str(c))}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<div class='wide'><table><tr>{h}</tr>{b}</table></div>"


class _Steps:
    """Step numbers 1, 2, 3, ... with no gaps, whatever steps a plan has."""

    def __init__(self):
        self.n = 0

    def __call__(self, title: str) -> str:
        self.n += 1
        return f"<h2>Step {self.n}: {html.escape(title)}</h2>"


def _fmt(v, spec: str = ".0f") -> str:
    return "" if v is None else format(v, spec)


def render(fp, doc: dict, bom_rows) -> str:
    """The plan as HTML text; ``doc`` is the job.json document, ``bom_rows`` the bill of materials."""
    o = fp.options
    step = _Steps()
    out = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>"
           "<meta name='viewport' content='width=device-width, initial-scale=1'>"
           f"<title>EGG fabrication plan</title><style>{_CSS}</style></head><body>",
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
    out.append(step("rip the stock panels into boards") + "<ol>")
    for p in doc["panels"]:
        out.append(f"<li>Board <b>{p['index']}</b>: from stock panel {p['stock_panel']}, {p['size_mm'][0]:.1f} mm wide "
                   f"starting {p['stock_offset_x_mm']:.1f} mm from its long edge, full length {p['size_mm'][1]:.0f} mm. "
                   "Saw ALONG the face grain. Write the board number on the end that goes first (its front edge, y = 0).</li>")
    out.append("</ol>")
    for p in doc["panels"]:
        out.append(step(f"laser-cut board {p['index']}"))
        out.append(f"<p><img src='{html.escape(p['svg'])}' alt='board {p['index']}'></p>")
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
                         f"{s['laser_time_min']:.1f}"])
        out.append(_table(rows, ["segment", "push forward by (mm)", "total feed (mm)", "align these crosses at bed x, y (mm)",
                                 "job file", "laser min"]))
    missing = fp.lamella_stats.get("labels_missing") or {}
    if missing:
        out.append("<p class='note'>These labels found no free place on their piece; write them on by hand next to "
                   "their hole:</p>" + _table([[k, ", ".join(v)] for k, v in sorted(missing.items())], ["piece", "labels"]))
    if doc["sticker_sheets"]:
        out.append(step("PTFE stickers") + "<p>Cut each foil sheet (one job each). Caution: laser-cutting PTFE releases "
                   "toxic fumes; use a knife plotter or a laser and extraction approved for PTFE. Stick sticker N<i>k</i> on "
                   "the face of its lamella that touches the crossing lamella, its slot over the notch slot: the engraved "
                   "(top) face of family 0 lamellas, the plain (bottom) face of family 1 lamellas (family 1 lies on top).</p>")
        for s in doc["sticker_sheets"]:
            out.append(f"<p>Sheet {s['index']} ({s['size_mm'][0]:.0f} x {s['size_mm'][1]:.0f} mm): {len(s['stickers'])} "
                       f"stickers, file {html.escape(s['segments'][0]['vector'])}<br>"
                       f"<img src='{html.escape(s['svg'])}' alt='sheet {s['index']}' style='max-width:30em;width:100%'></p>")
    if fp.plates:
        out.append(step("splice the long lamellas") + _table(
            [[p.key, " + ".join(p.info["between"]), f"{p.info['joint_u_mm']:.1f}", f"{p.length:.0f}"] for p in fp.plates],
            ["plate", "joins", "joint at (mm from member start)", "plate length (mm)"]) +
            "<p>Butt the pieces end to end (labels up, arrows pointing the same way), glue the plate under the joint, clamp flat.</p>")
    hw = fp.hardware
    out.append(step("assemble the grid flat") + "<p>Lay family 0 lamellas labels up, family 1 on top, every arrow "
               f"pointing from the member's start to its end. At every connection C<i>n</i>: {hw.screw} screw through "
               f"washer, brass shell ({hw.shell_od_mm:g} mm) through both lamellas, washer, lock nut; tighten only until "
               "the lamellas can still rotate and slide in the notches.</p>")
    if doc["supports"]:
        out.append(step("cast the supports") + _table(
            [[s["index"], s["connection"], f"{s['wedge_angles_deg']['tilt']:.2f}", f"{s['wedge_angles_deg']['slope_x']:.2f}",
              f"{s['wedge_angles_deg']['slope_y']:.2f}", " / ".join(f"{h:.0f}" for h in s["corner_heights_mm"]),
              f"{s['footprint_mm'][0]:.0f}", f"{s['volume_l']:.2f}", f"{s['mass_kg']:.1f}", " ".join(s["warnings"]) or "ok"]
             for s in doc["supports"]],
            ["block", "connection", "tilt (deg)", "slope x (deg)", "slope y (deg)", "corner heights 0/1/2/3 (mm)",
             "footprint (mm)", "volume (l)", "mass (kg)", "check"]) +
            "<p>Cast each block upside down in its mould (printed STL or plywood formwork DXF) with the anchor rod along the "
            "normal through the hole in the mould floor (printed moulds have the bore when the manifold3d boolean engine is "
            "installed; otherwise drill it where the anchor STL shows; the formwork floor board has "
            "the hole); the rod's protruding end passes through the mould floor, so stand the mould on two battens.</p>")
        out.append(step("place the supports on site") + "<p>Positions are in the design's frame, in mm, with z up; "
                   "mark the frame's origin and its x axis on site first. Stand each block with its footprint edges "
                   "along x and y, corner 0 (the lowest-numbered corner height above) at the smallest x and y, so that "
                   "its top falls towards the given direction; the anchor rod leaves the top at the listed point.</p>" + _table(
            [[s["index"], s["connection"], f"{s['placement']['centre_xy_mm'][0]:.0f}, {s['placement']['centre_xy_mm'][1]:.0f}",
              f"{s['placement']['corner_0_xy_mm'][0]:.0f}, {s['placement']['corner_0_xy_mm'][1]:.0f}",
              f"{s['placement']['ground_z_mm']:.0f}",
              ", ".join(f"{v:.0f}" for v in s["placement"]["top_point_mm"]),
              (_fmt(s["placement"]["downhill_azimuth_deg"], ".1f") + " deg from +x") if s["placement"]["downhill_azimuth_deg"]
              is not None else "level", f"{s['wedge_angles_deg']['tilt']:.1f}"] for s in doc["supports"]],
            ["block", "connection", "centre x, y (mm)", "corner 0 x, y (mm)", "ground z (mm)", "anchor exit x, y, z (mm)",
             "top falls towards", "tilt (deg)"]) +
            "<p>Fix the grid to two supports first, then deploy it onto the others.</p>")
    out.append("</body></html>")
    return "\n".join(out)
