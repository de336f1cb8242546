"""``egg demo``: the pavilion example through every stage that is installed, into one folder
with the pictures and an HTML summary (index.html)."""

from __future__ import annotations

import html
import importlib
import sys
import time
from pathlib import Path

from .files import write_atomic, write_json
from .progress import stderr_progress

#: later stages that add a ``demo_step(out_dir, design_path, progress) -> dict`` to the demo
STAGES = ("egg.sim.cli", "fab.cli")


def run_demo(out: Path) -> int:
    import argparse

    from . import design
    from .layout_cli import run_layout, write_pictures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    progress = stderr_progress()
    start = time.perf_counter()
    args = argparse.Namespace(surface="example:pavilion", corners=None, units="m", component=None, refine=None,
                              alpha="auto", members=None, spacing="uniform", width=None, thickness=None,
                              material="limewood", supports=None, add_support=[], remove_support=[],
                              notch_tolerance=None)
    result = run_layout(args, progress)
    design_path = write_json(out / "design.json", design.document(result))
    pictures = write_pictures(result, out / "layout")
    sections = [("Layout", {"design": design_path.name, "pictures": [str(p.relative_to(out)) for p in pictures],
                            "figures": _layout_figures(result, time.perf_counter() - start)})]
    for name in STAGES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError:
            continue
        step = getattr(module, "demo_step", None)
        if step is not None:
            print(f"demo: {name.split('.')[-2]} stage", file=sys.stderr)
            sections.append((name.split(".")[-2].capitalize(), step(out, design_path, progress)))
    write_atomic(out / "index.html", _html(sections, out))
    print(f"{out / 'index.html'}: summary of {len(sections)} stage(s)")
    return 0


def _layout_figures(result, seconds: float) -> dict:
    import numpy as np

    lo, hi = result.check.domain
    slides = [n.travel for n in result.notches]
    return {
        "alpha (deg)": round(float(np.degrees(result.alpha)), 2),
        "feasible alpha domain (deg)": f"[{np.degrees(lo):.2f}, {np.degrees(hi):.2f}]",
        "members": len(result.members), "connections": len(result.connections), "notches": len(result.notches),
        "largest sliding (mm)": round(1000 * max(slides, default=0.0), 2),
        "supports": len(result.supports),
        "lamella (mm)": f"{1000 * result.lamella.width:.1f} x {1000 * result.lamella.thickness:.1f} {result.lamella.material}",
        "K_max (1/m^2)": round(result.check.injectivity.k_max, 3),
        "pi/sqrt(K_max) (m)": round(result.check.injectivity.bound, 3),
        "layout time (s)": round(seconds, 2),
        "warnings": "; ".join(result.warnings) or "none",
    }


def _html(sections, out: Path) -> str:
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>EGG demo: pavilion</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}img{max-width:100%;"
             "border:1px solid #ccc;margin:.5em 0}td{padding:2px 10px}</style></head><body>",
             "<h1>Elastic geodesic grid: the pavilion example</h1>"]
    for title, info in sections:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        figures = info.get("figures", {})
        if figures:
            parts.append("<table>" + "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>"
                                             for k, v in figures.items()) + "</table>")
        for key, value in info.items():
            if key in ("figures", "pictures"):
                continue
            parts.append(f"<p>{html.escape(key)}: <a href='{html.escape(str(value))}'>{html.escape(str(value))}</a></p>")
        for pic in info.get("pictures", []):
            parts.append(f"<img src='{html.escape(str(pic))}' alt='{html.escape(str(pic))}'>")
    parts.append("</body></html>")
    return "\n".join(parts)
