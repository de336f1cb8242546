"""Trotec-style jobs: a folder per segment with a colour-mapped vector file, a job ticket and steps.

Trotec's job software maps hairline stroke colours to processes through the material template; by
default black (and greys) engrave and red cuts, from a table of 16 driver colours (NOTES.md). We
use red for outlines, a second cut colour for holes so they run before outlines (the template
processes colours in its list order), blue for registration marks and a third vector colour for
the engraved labels: labels are strokes, so they are *vector* engraved (a cut-type process at the
engrave power and speed). Black would make them a raster engraving, which sweeps the whole
bounding box of everything black line by line (hours for a few strokes across a panel). The
vector files are drawn in millimetres with the page's top edge at the back of the bed (the
machine's home corner is back-left): page y = bed depth - bed y.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from egg.contracts.vectorjob import VectorJob
from egg.errors import EggValueError
from egg.files import write_atomic
from egg.outputs import safe_name

from .gcode import layer_rank
from .presets import MachineProfile, MaterialPreset

DRIVER_COLOURS = ("#000000", "#FF0000", "#0000FF", "#996633", "#00FFFF", "#336699", "#006633", "#FFFF00",
                  "#009933", "#00FF00", "#999933", "#FF6600", "#660066", "#FF00FF", "#9900CC", "#663300")
#: stroke width of a hairline, mm (the driver treats strokes this thin as vector lines)
HAIRLINE_MM = 0.01


#: vector engraving of the labels (not black: black is raster engraving in the default templates)
VECTOR_ENGRAVE_COLOUR = "#336699"


def layer_colour(name: str, process: str) -> str:
    """Driver colour of a layer: CUT red, HOLES/inner cuts orange, ENGRAVE (vector) steel blue, MARKS blue."""
    if process == "engrave":
        return VECTOR_ENGRAVE_COLOUR
    if process == "mark":
        return "#0000FF"
    return "#FF6600" if layer_rank(name, process) == 1 else "#FF0000"


@dataclass(frozen=True)
class SegmentInfo:
    """Where a segment sits in the pass-through sequence (offsets in mm along the feed; the panel moves
    towards the front of the bed, -y, by each push)."""

    panel: str = "0"
    index: int = 0
    count: int = 1
    feed_offset_mm: float = 0.0
    previous_offset_mm: float | None = None
    push_mm: float | None = None
    kind: str = "panel"  # "panel" (lamella stock, grain along y) or "sheet" (PTFE sticker sheet)


def svg_text(job: VectorJob) -> str:
    """SVG with hairline strokes in the driver colours, 1 user unit = 1 mm."""
    w, d = job.bed_mm
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:g}mm" height="{d:g}mm" viewBox="0 0 {w:g} {d:g}">',
           f"<title>{escape(job.name)}</title>"]
    for layer in sorted(job.layers, key=lambda l: layer_rank(l.name, l.process)):
        col = layer_colour(layer.name, layer.process)
        out.append(f'<g id={quoteattr(layer.name)} fill="none" stroke="{col}" stroke-width="{HAIRLINE_MM:g}">')
        for p in layer.paths:
            pts = " ".join(f"{x:.3f},{d - y:.3f}" for x, y in p)
            out.append(f'<polyline points="{pts}"/>')
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def pdf_bytes(job: VectorJob) -> bytes:
    """The same drawing as a PDF page of the bed's size (hairlines 0.05 pt), via matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, d = job.bed_mm
    fig = plt.figure(figsize=(w / 25.4, d / 25.4))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, w)
    ax.set_ylim(0, d)
    ax.axis("off")
    for layer in sorted(job.layers, key=lambda l: layer_rank(l.name, l.process)):
        col = layer_colour(layer.name, layer.process)
        for p in layer.paths:
            ax.plot(p[:, 0], p[:, 1], color=col, linewidth=0.05, solid_capstyle="butt")
    buf = io.BytesIO()
    fig.savefig(buf, format="pdf")
    plt.close(fig)
    return buf.getvalue()


def operator_steps(job: VectorJob, material: MaterialPreset, seg: SegmentInfo, template: str) -> list[str]:
    """What the operator does for this segment of the pass-through feed."""
    steps = []
    if seg.index == 0:
        if seg.count > 1:
            steps.append("Open the pass-through flap(s) of the laser.")
        if seg.kind == "sheet":
            steps.append(f"Lay {material.name} sheet {seg.panel} flat on the bed at the front-left stop (bed origin), "
                         "liner down; tape its corners so the air assist cannot lift it.")
        else:
            steps.append(f"Lay the {material.name} panel {seg.panel} on the bed, grain along the bed's y axis, its "
                         "front edge at the front-left stop (bed origin); the rest of it sticks out through the back flap.")
        focus = "; ".join(f"{name} {proc.focus_mm:g} mm below the surface, air {'on' if proc.air else 'off'}"
                          for name, proc in sorted(material.processes.items()))
        steps.append(f"Focus on the {'sheet' if seg.kind == 'sheet' else 'panel'} surface ({material.thickness_mm:g} mm "
                     f"material), then as the process table says: {focus}.")
    else:
        delta = seg.push_mm if seg.push_mm is not None else seg.feed_offset_mm - (seg.previous_offset_mm or 0.0)
        if job.align_marks_mm:
            where = "; ".join(f"({x:.1f}, {y:.1f})" for x, y in job.align_marks_mm)
            align = (f"Re-align it: the registration marks engraved in the previous segment must sit under the red "
                     f"pointer at bed x, y = {where} mm; square the panel against the side stop.")
        else:
            align = ("Re-align it: the registration marks engraved in the previous segment must sit under the red pointer "
                     "at the same x and the feed distance further to the front; square the panel against the side stop.")
        steps += [f"Push panel {seg.panel} through by {delta:.1f} mm towards the front (bed -y), so that its uncut "
                  f"part comes in through the back flap; it is then {seg.feed_offset_mm:.1f} mm from its first "
                  "position.", align,
                  "Check that no cut part of the previous segment hangs loose (parts stay held by their tabs)."]
    steps += [f"Trotec Ruby: import the job's PDF (or SVG) from the queue folder and choose the material "
              f"'{template}'; JobControl: open the PDF and print it to the Trotec driver with the material "
              f"'{template}' (JobControl takes jobs from the driver, not from a folder).",
              "No import file exists for Trotec's material database (none is documented): type the rows of "
              "material-sheet.csv into the material's colour table once, then save it as the template.",
              "In the material, every colour of ticket.json is a vector process ('cut' effect) with the power, speed, "
              "frequency and passes listed there, in the listed order (labels and marks, holes, then outlines); "
              "set none of them to raster engraving.",
              f"Start the job (segment {seg.index + 1} of {seg.count}); stay at the machine with the lid closed."]
    if material.warning:
        steps.insert(0, "WARNING: " + material.warning + ".")
    return steps


def job_files(job: VectorJob, material: MaterialPreset, machine: MachineProfile,
              seg: SegmentInfo = SegmentInfo()) -> dict[str, str | bytes]:
    """The files of one segment's job folder, by name: the SVG and PDF (named after the job, made
    safe with :func:`egg.outputs.safe_name`), ticket.json and steps.txt. The colour table takes
    power, speed, passes, frequency, air and focus from the process table."""
    if machine.kind != "trotec":
        raise EggValueError(f"machine {machine.id!r} is a {machine.kind} machine; choose a trotec profile for job folders")
    name = safe_name(job.name, "job")
    template = f"egg {material.id}"
    colours = []
    for order, layer in enumerate(sorted(job.layers, key=lambda l: layer_rank(l.name, l.process))):
        if not layer.paths:
            continue
        proc = material.process(layer.process)
        colours.append({
            "order": order + 1, "colour": layer_colour(layer.name, layer.process), "layer": layer.name,
            "process": layer.process, "mode": "vector",  # every colour is a vector (cut-type) process: no raster
            "power_pct": proc.power_pct, "speed_mm_min": proc.speed_mm_min,
            "speed_pct": round(min(100.0, 100.0 * proc.speed_mm_min / machine.max_feed_mm_min), 3),
            "frequency_hz": proc.frequency_hz, "passes": proc.passes, "air": proc.air, "focus_mm": proc.focus_mm,
            "paths": len(layer.paths)})
    steps = operator_steps(job, material, seg, template)
    ticket = {
        "schema": "egg.trotecjob/1", "job": job.name, "machine": machine.id, "bed_mm": list(job.bed_mm),
        "material": material.id, "material_template": template, "thickness_mm": material.thickness_mm,
        "segment": {"panel": seg.panel, "index": seg.index, "count": seg.count, "feed_offset_mm": seg.feed_offset_mm},
        "colours": colours, "files": {"svg": f"{name}.svg", "pdf": f"{name}.pdf", "steps": "steps.txt",
                                      "material_sheet": "material-sheet.csv"},
        "steps": steps, "warning": material.warning}
    return {f"{name}.svg": svg_text(job), f"{name}.pdf": pdf_bytes(job),
            "steps.txt": "\n".join(f"{i + 1}. {s}" for i, s in enumerate(steps)) + "\n",
            "ticket.json": json.dumps(ticket, indent=2) + "\n", "material-sheet.csv": material_sheet(colours, template)}


#: columns of the material sheet, in the order the operator types them
SHEET_FIELDS = ("template", "order", "colour", "layer", "process", "mode", "power_pct", "speed_pct", "speed_mm_min",
                "frequency_hz", "ppi", "passes", "air", "focus_mm")


def material_sheet(colours: list[dict], template: str) -> str:
    """The colour table as CSV, one row per colour in processing order, for typing into the
    material template of Trotec's software by hand: no import format for its material database
    is documented. ``ppi`` is the pulse frequency as pulses per inch at the process speed
    (f / (v / 25.4 mm), for a driver set to PPI instead of Hz)."""
    import csv

    buf = io.StringIO()
    w = csv.DictWriter(buf, SHEET_FIELDS, lineterminator="\n")
    w.writeheader()
    for c in colours:
        ppi = c["frequency_hz"] * 25.4 * 60.0 / c["speed_mm_min"] if c["speed_mm_min"] > 0 else ""
        w.writerow({**{k: c[k] for k in SHEET_FIELDS if k in c}, "template": template,
                    "ppi": round(ppi) if ppi != "" else "", "air": "on" if c["air"] else "off"})
    return buf.getvalue()


def write_job(job: VectorJob, material: MaterialPreset, machine: MachineProfile, out_dir: str | Path,
              seg: SegmentInfo = SegmentInfo()) -> Path:
    """Write one segment's job folder (:func:`job_files`) into ``out_dir``; returns it."""
    out = Path(out_dir)
    for name, data in job_files(job, material, machine, seg).items():
        write_atomic(out / name, data)
    return out
