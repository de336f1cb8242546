"""Engraved labels as outlines (never DXF TEXT: laser software often cannot engrave it).

Glyph outlines come from matplotlib's :class:`~matplotlib.textpath.TextPath` with the bundled
DejaVu Sans font, flattened to closed polylines. Lengths in millimetres.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .geometry import Poly

_FONT_EM = 100.0  # glyphs are built at this size and scaled, so flattening is fine-grained


@lru_cache(maxsize=4096)
def _glyph_polys(text: str) -> tuple[tuple[np.ndarray, ...], float, float, float]:
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    path = TextPath((0, 0), text, size=_FONT_EM, prop=FontProperties(family="DejaVu Sans", weight="bold"))
    polys = tuple(np.asarray(p, float) for p in path.to_polygons(closed_only=True) if len(p) >= 3)
    if not polys:
        return (), 0.0, 0.0, 0.0
    allp = np.vstack(polys)
    return polys, float(allp[:, 0].min()), float(allp[:, 0].max()), float(allp[:, 1].min())


def text_size(text: str, height: float) -> tuple[float, float]:
    """(width, height) in mm of ``text`` whose cap height is about ``height`` mm."""
    polys, x0, x1, _ = _glyph_polys(text)
    scale = height / (0.73 * _FONT_EM)  # DejaVu cap height is 0.73 em
    return (x1 - x0) * scale, height


def text_outlines(text: str, x: float, y: float, height: float, angle: float = 0.0,
                  anchor: str = "center") -> list[Poly]:
    """Closed outlines of ``text`` with its (anchor, vertical middle) at (x, y) mm.

    ``height`` is the cap height in mm, ``angle`` the baseline direction in radians,
    ``anchor`` one of ``left``, ``center``, ``right``.
    """
    polys, x0, x1, _ = _glyph_polys(text)
    if not polys:
        return []
    scale = height / (0.73 * _FONT_EM)
    shift_x = {"left": -x0, "center": -(x0 + x1) / 2, "right": -x1}[anchor]
    c, s = np.cos(angle), np.sin(angle)
    out = []
    for p in polys:
        u = (p[:, 0] + shift_x) * scale
        v = p[:, 1] * scale - height / 2
        out.append(Poly.of(np.column_stack([x + c * u - s * v, y + s * u + c * v])))
    return out


def arrow_outline(x: float, y: float, length: float, width: float, angle: float = 0.0) -> Poly:
    """A closed arrow outline pointing along ``angle`` centred at (x, y), in mm."""
    L, w = length, width
    shaft = 0.35 * w
    head = min(0.45 * L, 1.2 * w)
    local = np.array([[-L / 2, -shaft / 2], [L / 2 - head, -shaft / 2], [L / 2 - head, -w / 2], [L / 2, 0.0],
                      [L / 2 - head, w / 2], [L / 2 - head, shaft / 2], [-L / 2, shaft / 2]])
    c, s = np.cos(angle), np.sin(angle)
    return Poly.of(np.column_stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]]))


def cross_mark(x: float, y: float, size: float, bar: float = 0.6) -> list[Poly]:
    """A registration cross (two open strokes) of ``size`` mm centred at (x, y), plus a ring."""
    h = size / 2
    return [Poly.of([[x - h, y], [x + h, y]], closed=False), Poly.of([[x, y - h], [x, y + h]], closed=False)]
