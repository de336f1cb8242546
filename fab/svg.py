"""SVG output in millimetres (width/height in mm, viewBox in mm: no 96 px/in confusion).

y is flipped so the SVG looks like the DXF (y up). Colours follow the Trotec driver palette
(NOTES, "Trotec colours"): red cuts, blue holes, black engraves, green marks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from egg.files import write_atomic

COLORS = {"CUT": "#FF0000", "HOLES": "#0000FF", "ENGRAVE": "#000000", "MARKS": "#00FF00",
          "WINDOWS": "#FF6600", "OUTLINE": "#999999"}


def _d(p: np.ndarray) -> str:
    p = np.asarray(p, float)
    s = "M" + " L".join(f"{x:.3f},{y:.3f}" for x, y in p)
    return s + (" Z" if len(p) > 2 and np.allclose(p[0], p[-1]) else "")


def render(layers: dict[str, list[np.ndarray]], size: tuple[float, float], rects: list[tuple] = (),
           labels: list[tuple] = ()) -> str:
    """SVG text of polylines by layer on a ``size`` = (width, height) mm canvas.

    ``rects``: (layer, x0, y0, x1, y1, dashed) drawn as frames; ``labels``: (x, y, text).
    """
    w, h = size
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
           f'viewBox="0 0 {w:.3f} {h:.3f}">',
           f'<g transform="translate(0,{h:.3f}) scale(1,-1)" fill="none" stroke-width="0.3">',
           f'<rect x="0" y="0" width="{w:.3f}" height="{h:.3f}" stroke="#cccccc" fill="#fdf6e3"/>']
    for layer, paths in layers.items():
        color = COLORS.get(layer, "#666666")
        out.append(f'<g id="{layer}" stroke="{color}">')
        out += [f'<path d="{_d(p)}"/>' for p in paths if len(p) > 1]
        out.append("</g>")
    for layer, x0, y0, x1, y1, dashed in rects:
        dash = ' stroke-dasharray="6,4"' if dashed else ""
        out.append(f'<rect x="{x0:.3f}" y="{y0:.3f}" width="{x1 - x0:.3f}" height="{y1 - y0:.3f}" '
                   f'stroke="{COLORS.get(layer, "#666")}" stroke-width="1.2"{dash}/>')
    out.append("</g>")
    for x, y, text in labels:
        out.append(f'<text x="{x:.2f}" y="{h - y:.2f}" font-size="14" font-family="sans-serif" fill="#FF6600">{text}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write(path: str | Path, layers, size, rects=(), labels=()) -> Path:
    return write_atomic(path, render(layers, size, rects, labels))
