"""``egg demo``: the pavilion example through every stage that is installed, into one folder
with the pictures and an HTML summary (index.html).

The layout is :func:`egg.pipeline.layout_design` (what ``egg layout`` runs, with the default
options), written into the demo's own folder; every later stage is an entry of :data:`STAGES`,
whose hook ``demo_step(out_dir, design_path, progress) -> dict`` (``figures``: a table,
``pictures``: PNG paths relative to ``out_dir``, any other key: a link) is looked up in the
stage's library package (never in a command module: the CLI only parses, calls and prints).
"""

from __future__ import annotations

import html
import importlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from .contracts.design import Design
from .outputs import OutputFolder
from .pipeline import LAYOUT_PICTURES, layout_design, load_patch, write_pictures
from .progress import Progress, report
from .view import PAGE, view_page

EXAMPLE = "example:pavilion"
#: the demo's lamellas are cut from 1 mm limewood veneer (fab's stock ``limewood-1mm``), as the
#: SCF 2020 desktop model's were; the default thickness (width / 10 = 1.7 mm) is a stock nobody sells
DEMO_THICKNESS = 0.001


@dataclass(frozen=True)
class Stage:
    """A later stage of the demo: its ``title`` and the library modules that may hold its hook."""

    title: str
    modules: tuple[str, ...]
    #: the sub-folder of the demo's folder that the stage writes (an output folder of its own)
    folder: str
    hook: str = "demo_step"

    def find(self):
        """The stage's hook, or None when the stage is not installed (or has no hook)."""
        for name in self.modules:
            try:
                module = importlib.import_module(name)
            except ModuleNotFoundError as exc:
                if exc.name is not None and name.startswith(exc.name):
                    return None  # the package is not part of this build
                raise
            step = getattr(module, self.hook, None)
            if step is not None:
                return step
        return None


#: the later stages, in pipeline order
STAGES = (Stage("Simulation", ("egg.sim",), "sim"), Stage("Inverse design", ("egg.optimize",), "optimize"),
          Stage("Fabrication", ("fab",), "fab"))


@dataclass
class Demo:
    """What ``egg demo`` made: the ``design``, the ``sections`` of the summary (title, info), the
    ``index`` page, and the layout time (s)."""

    design: Design
    sections: list = field(default_factory=list)
    index: Path | None = None
    layout_seconds: float = 0.0


def run_demo(out: str | Path = "demo-out", *, force: bool = False, progress: Progress | None = None) -> Demo:
    """Lay out the pavilion example (default options) into ``out/design.json`` with its pictures
    in ``out/layout/``, run every installed later stage (:data:`STAGES`) on it, and write
    ``out/index.html``, a summary page with their figures and pictures, and ``out/view.html``, the
    3D page of them all (:func:`egg.view.view_page`).

    ``out`` is a folder this command owns (:class:`egg.outputs.OutputFolder`): a folder holding
    other files is refused before the work, unless ``force`` (then written beside them); a
    re-run replaces what the last run wrote.
    """
    out = Path(out)
    with OutputFolder(out, "egg demo", force=force) as folder:
        start = time.perf_counter()
        surf, corners = load_patch(EXAMPLE)
        result, design = layout_design(surf, corners, thickness=DEMO_THICKNESS, progress=progress)
        design_path = folder.write_json("design.json", design.to_dict())
        write_pictures(result, folder, "layout/")
        seconds = time.perf_counter() - start
        demo = Demo(design, layout_seconds=seconds)
        demo.sections.append(("Layout", {"design": design_path.name,
                                         "pictures": [f"layout/{name}" for name in LAYOUT_PICTURES],
                                         "figures": layout_figures(design, seconds)}))
        for stage in STAGES:
            step = stage.find()
            if step is None:
                continue
            report(progress, f"demo: {stage.title.lower()}", 0, 1)
            folder.delegate(stage.folder)
            demo.sections.append((stage.title, step(out, design_path, progress)))
            report(progress, f"demo: {stage.title.lower()}", 1, 1)
        demo.sections.append(("3D view", {"page": folder.write(PAGE, view_page(out)).name}))
        demo.index = folder.write("index.html", summary_page(demo.sections))
    return demo


def layout_figures(design: Design, seconds: float) -> dict:
    """The layout's table in the summary (angles in degrees, lengths in mm)."""
    lo, hi = design.alpha_range
    slides = [abs(n.end - n.start) for n in design.notches]
    lam = design.lamella
    return {
        "alpha (deg)": round(math.degrees(design.alpha), 2),
        "feasible alpha domain (deg)": f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}]",
        "members": len(design.members), "connections": len(design.connections), "notches": len(design.notches),
        "largest sliding (mm)": round(1000 * max(slides, default=0.0), 2),
        "supports": len(design.supports),
        "lamella (mm)": f"{1000 * lam.width:.1f} x {1000 * lam.thickness:.1f} {lam.material}",
        "K_max (1/m^2)": round(design.checks["k_max"], 3),
        "pi/sqrt(K_max) (m)": round(design.checks["injectivity_bound"], 3),
        "layout time (s)": round(seconds, 2),
        "warnings": "; ".join(design.warnings) or "none",
    }


STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:0 auto;padding:1em;box-sizing:border-box}"
         "img{max-width:100%;height:auto;border:1px solid #ccc;margin:.5em 0}"
         ".table{overflow-x:auto;max-width:100%}td{padding:2px 10px;vertical-align:top}"
         "p,td{overflow-wrap:anywhere}")


def summary_page(sections) -> str:
    """The HTML summary: one section per stage with its table, links and pictures. It has a
    viewport tag and fits a 768 px tablet (images shrink, tables scroll in their own box)."""
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>EGG demo: pavilion</title><style>{STYLE}</style></head><body>",
             "<h1>Elastic geodesic grid: the pavilion example</h1>"]
    for title, info in sections:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        figures = info.get("figures", {})
        if figures:
            parts.append("<div class='table'><table>" + "".join(
                f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
                for k, v in figures.items()) + "</table></div>")
        for key, value in info.items():
            if key in ("figures", "pictures"):
                continue
            parts.append(f"<p>{html.escape(key)}: <a href='{html.escape(str(value))}'>{html.escape(str(value))}</a></p>")
        for pic in info.get("pictures", []):
            parts.append(f"<img src='{html.escape(str(pic))}' alt='{html.escape(str(pic))}'>")
    parts.append("</body></html>")
    return "\n".join(parts)
