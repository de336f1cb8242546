"""The outputs of a check: report.json (egg.deploy/1), annotated photos, deviation map, HTML.

Written into one folder::

    report.json          the egg.deploy/1 document (docs/deploy.md), metres, target frame
    deviation_map.png    top view of the grid, nodes coloured by normal deviation
    photos/<name>.jpg    each photo with its tags outlined (green ok, red off, grey not measured)
    index.html           one page for a tablet: summary, actions, map, table, photos

Every file is written atomically; a partial result (some nodes unmeasured) is still written.
"""

from __future__ import annotations

import html
import io
from pathlib import Path

import numpy as np

from egg.contracts import report as report_contract
from egg.contracts.report import VERDICTS, Report, Settings
from egg.outputs import OutputFolder, safe_name
from egg.tolerances import tol

from .check import CheckResult

OK, OFF, GREY, AMBER = (60, 170, 60), (40, 40, 220), (150, 150, 150), (0, 160, 230)  # BGR
#: the photo outline of each verdict
VERDICT_COLOUR = {"ok": OK, "off": OFF, "borderline": AMBER, "uncertain": AMBER}


def to_report(result: CheckResult) -> Report:
    """The ``egg.deploy/1`` document of a check (:class:`egg.contracts.report.Report`)."""
    t = result.target
    recon = result.reconstruction
    reg = result.registration
    sig = [float(reg.point_sigma(t.points).max())] if reg is not None and reg.method != "none" else [None]
    return Report(
        design=t.design_ref, target=t.target_ref, camera=result.camera,
        settings=Settings(result.tag_size, result.tag_offset, result.tolerance,
                          verdict_sigmas=tol.deploy_verdict_sigmas, uncertain_fraction=tol.deploy_uncertain_fraction),
        nodes=tuple(result.nodes[int(c)].record(result.tolerance, result.pushes) for c in t.ids),
        mode=recon.mode if recon else "none",
        reprojection_rms_px=None if recon is None or not np.isfinite(recon.rms_px) else float(recon.rms_px),
        registration=reg.record(sig[0]) if reg else None,
        missing=tuple(result.missing), rejected=tuple(result.rejected),
        photos=tuple({"name": p.name, "tags": len(p.detections), "used": len(p.used), "note": p.note}
                     for p in result.photos),
        bumps=tuple(result.bumps), actions=tuple(result.actions), notes=tuple(result.notes),
        warnings=tuple(result.warnings), calibration=recon.calibration if recon else None,
        site_frame=result.site_frame)


def _colour(result: CheckResult, tag: int):
    node = result.target.node_of_tag.get(tag)
    if node is None or node not in result.nodes:
        return GREY
    return VERDICT_COLOUR.get(result.nodes[node].verdict(result.tolerance), GREY)


def annotate(result: CheckResult, photo, max_width: int = 2000) -> np.ndarray:
    """A copy of the photo with tags outlined and labelled with the node id (and, for nodes that
    are off, the normal deviation: "37 +42mm")."""
    import cv2

    img = photo.image if photo.image.ndim == 3 else cv2.cvtColor(photo.image, cv2.COLOR_GRAY2BGR)
    scale = min(1.0, max_width / img.shape[1])
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA) if scale < 1 else img.copy()
    thick = max(1, int(round(img.shape[1] / 800)))
    for d in photo.detections:
        pts = (d.corners * scale).round().astype(np.int32).reshape(-1, 1, 2)
        colour = _colour(result, d.tag) if d.tag in photo.used else GREY
        cv2.polylines(img, [pts], True, colour, thick + 1, cv2.LINE_AA)
        node = result.target.node_of_tag.get(d.tag)
        label = f"{node if node is not None else '?' + str(d.tag)}"
        res = result.nodes.get(node) if node is not None else None
        if res is not None and res.measured is not None and res.verdict(result.tolerance) == "off":
            label += f" {res.normal_deviation * 1000:+.0f}mm"
        side = d.side_px * scale
        font = float(np.clip(side / 45.0, 0.3, 1.5))
        org = tuple(int(v) for v in (d.corners.min(axis=0) * scale + [0, -3]))
        cv2.putText(img, label, org, cv2.FONT_HERSHEY_SIMPLEX, font, colour, max(1, int(font * 1.5)), cv2.LINE_AA)
    if photo.note:
        cv2.putText(img, photo.note[:90], (10, 30 * thick), cv2.FONT_HERSHEY_SIMPLEX, 0.5 * thick, OFF, thick, cv2.LINE_AA)
    return img


def deviation_map(result: CheckResult) -> bytes:
    """PNG: members as lines through the target nodes (top view, x-y), nodes coloured by normal
    deviation (mm, red = too high, blue = too low), unmeasured nodes as grey crosses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.target
    index = t.index()
    fig, ax = plt.subplots(figsize=(10, 7), dpi=110)
    drawn = set()
    for u, vs in t.neighbours.items():
        for v in vs:
            if (v, u) in drawn:
                continue
            drawn.add((u, v))
            p, q = t.points[index[u]], t.points[index[v]]
            ax.plot([p[0], q[0]], [p[1], q[1]], color="0.8", lw=2, zorder=1)
    lim = 2 * result.tolerance * 1000
    xs, ys, cs = [], [], []
    for c, r in result.nodes.items():
        p = r.target
        if r.measured is None:
            ax.plot(p[0], p[1], "x", color="0.5", ms=8, zorder=2)
            continue
        xs.append(p[0]), ys.append(p[1]), cs.append(r.normal_deviation * 1000)
        if r.verdict(result.tolerance) == "off" and result.pushes:  # the push: horizontal as an arrow (x5), vertical as text
            push = r.push
            ax.annotate("", xy=(p[0] + 5 * push[0], p[1] + 5 * push[1]), xytext=(p[0], p[1]),
                        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5}, zorder=4)
            ax.text(p[0], p[1], f"{'^' if push[2] > 0 else 'v'}{abs(push[2]) * 1000:.0f}\n", fontsize=7,
                    ha="center", va="bottom", zorder=5)
    sc = ax.scatter(xs, ys, c=cs, cmap="coolwarm", vmin=-lim, vmax=lim, s=140, edgecolors="k", zorder=3)
    for c, r in result.nodes.items():
        off = r.verdict(result.tolerance) == "off"
        ax.text(r.target[0], r.target[1], f" {c}", fontsize=7, color="darkred" if off else "k",
                fontweight="bold" if off else "normal", zorder=5)
    for s in t.supports:
        if s in index:
            p = t.points[index[s]]
            ax.plot(p[0], p[1], "s", mfc="none", mec="g", ms=16, mew=2, zorder=2)
    fig.colorbar(sc, ax=ax, label="normal deviation (mm, + = too high)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(f"Deviation map (tolerance {result.tolerance * 1000:.0f} mm; arrows: horizontal push of off nodes "
                 "x5; ^12 / v12: push up / down mm, plumb; green squares: supports)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _html(doc: dict, photo_files: list[str]) -> str:
    e = html.escape
    s = doc["summary"]
    rows = []
    for n in sorted(doc["nodes"], key=lambda n: -(n["distance"] or -1)):
        mm = (lambda v: "" if v is None else f"{v * 1000:.1f}")
        rows.append(f"<tr class='{n['verdict']}'><td>{n['connection']}</td><td>{n['verdict']}</td>"
                    f"<td>{mm(n['distance'])} &plusmn; {mm(n['uncertainty'])}</td><td>{mm(n['normal_deviation'])}</td>"
                    f"<td>{mm(n.get('push_vertical'))}</td><td>{n['views']}</td>"
                    f"<td class='why'>{e(n.get('reason', n.get('note', '')))}</td></tr>")
    acts = "".join(f"<li>{e(a['text'])}</li>" for a in doc["actions"])
    acts += "".join(f"<li>{e(t)}</li>" for t in unmeasured_advice(s))
    probs = "".join(f"<li>tag {m['tag']} (node {m['connection']}): {e(m['reason'])}</li>" for m in doc["missing"])
    probs += "".join(f"<li>tag {r['tag']} in {e(str(r['photo']))}: {e(r['reason'])}</li>" for r in doc["rejected"])
    probs += "".join(f"<li>photo {e(p['name'])}: {e(p['note'])}</li>" for p in doc["photos"] if p["note"])
    notes = "".join(f"<li>{e(n)}</li>" for n in doc["notes"])
    warn = "".join(f"<p class='warn'>{e(w)}</p>" for w in doc["warnings"])
    imgs = "".join(f"<figure><img src='{e(f)}' alt='{e(f)}'><figcaption>{e(f)}</figcaption></figure>" for f in photo_files)
    tol_mm = doc["settings"]["tolerance"] * 1000
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>Deployment check</title>
<style>body{{font-family:sans-serif;font-size:18px;margin:1em;max-width:60em;overflow-wrap:anywhere}}
.big{{font-size:28px}} *{{box-sizing:border-box}}
.ok td:nth-child(2){{color:#2a2}} .off td:nth-child(2){{color:#d22;font-weight:bold}} .unmeasured td:nth-child(2){{color:#888}}
.scroll{{max-width:100%;overflow-x:auto}} table{{border-collapse:collapse;width:100%;font-size:16px}}
td,th{{border-bottom:1px solid #ddd;padding:4px 6px;text-align:right;vertical-align:top}} td.why{{text-align:left}}
img{{max-width:100%;height:auto}} figure{{margin:1em 0}} li{{margin:.3em 0}}
.warn{{background:#fee;border-left:6px solid #d22;padding:.5em;font-weight:bold}}
.borderline td:nth-child(2),.uncertain td:nth-child(2){{color:#c70}}</style></head><body>
<h1>Deployment check</h1>{warn}
<p class="big"><span style="color:#2a2">{s['ok']} ok</span> &middot; <span style="color:#d22">{s['off']} off</span>
&middot; <span style="color:#c70">{s['borderline']} borderline &middot; {s['uncertain']} uncertain</span>
&middot; <span style="color:#888">{s['unmeasured']} not measured</span> (tolerance {tol_mm:.0f} mm)</p>
<h2>What to do, largest first</h2><ol>{acts}</ol>
<h2>Deviation map</h2><img src="deviation_map.png" alt="deviation map">
<h2>Problems</h2><ul>{probs or '<li>none</li>'}</ul>
<h2>Notes</h2><ul>{notes or '<li>none</li>'}</ul>
<p>Mode: {e(doc['mode'])}; reprojection RMS {doc['reprojection_rms_px'] or 0:.2f} px; registration
{e(doc['registration']['method'] if doc['registration'] else 'none')}.</p>
<h2>Nodes</h2><div class="scroll"><table><tr><th>node</th><th>verdict</th><th>distance &plusmn; 1 sigma mm</th>
<th>normal mm (+ high)</th><th>push up mm (plumb)</th><th>views</th><th>why</th></tr>{''.join(rows)}</table></div>
<h2>Photos</h2>{imgs}
</body></html>
"""


def unmeasured_advice(summary: dict) -> list[str]:
    """What the crew's list says beyond the actions: that nothing could be measured, that some
    nodes were not measured, or that there is nothing to do."""
    measured = sum(v for k, v in summary.items() if k in VERDICTS and k != "unmeasured")
    if measured == 0:
        return ["nothing was measured: no photo gave usable tags; photograph the grid so that every node's tag "
                "shows in at least two photos (see Problems and Notes)"]
    out = []
    if summary["unmeasured"]:
        out.append(f"{summary['unmeasured']} node(s) were not measured: photograph them (see the table)")
    if summary["uncertain"] or summary["borderline"]:
        out.append(f"{summary['uncertain']} node(s) uncertain and {summary['borderline']} borderline: the photos "
                   "cannot tell whether they are within tolerance; take more photos of them (and of the supports)")
    if out:
        return out
    if summary["off"] == 0:
        return ["nothing to do: every node is within tolerance"]
    return []


def write_report(result: CheckResult, out: str | Path | OutputFolder, *, photos: bool = True,
                 command: str = "egg deploy check", force: bool = False) -> Report:
    """Write the report folder ``out`` (report.json, deviation_map.png, index.html and
    photos/<name>.jpg) as an :class:`egg.outputs.OutputFolder` it owns (an open one, or a path
    opened here with ``command`` and ``force``). Returns the report."""
    if not isinstance(out, OutputFolder):
        with OutputFolder(out, command=command, force=force) as folder:
            return write_report(result, folder, photos=photos)
    import cv2

    rep = to_report(result)
    doc = rep.to_dict()
    files, taken = [], set()
    if photos:
        for ph in result.photos:
            if ph.image is None:
                continue
            ok, buf = cv2.imencode(".jpg", annotate(result, ph), [cv2.IMWRITE_JPEG_QUALITY, 85])
            if ok:
                stem = base = safe_name(str(Path(ph.name).with_suffix("")), "photo")
                k = 1
                while stem in taken:  # a.jpg and a.png, or names that map to the same safe name
                    k += 1
                    stem = f"{base}-{k}"
                taken.add(stem)
                name = f"photos/{stem}.jpg"
                out.write(name, buf.tobytes())
                files.append(name)
    out.write("deviation_map.png", deviation_map(result))
    out.write("index.html", _html(doc, files))
    report_contract.write(out.path("report.json"), rep)
    return rep
