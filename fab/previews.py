"""PNG previews (matplotlib, Agg) of a board with its segment windows, or of any drawing."""

from __future__ import annotations

import io
from pathlib import Path

from egg.files import write_atomic

from .svg import COLORS


def write_png(path: str | Path, layers, size, rects=(), title: str = "", max_px: int = 1600) -> Path:
    """Render polylines by layer to PNG; ``rects`` as in :func:`fab.svg.render`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Rectangle

    w, h = size
    scale = max_px / max(w, h)
    fig = plt.figure(figsize=(max(w * scale / 100, 2), max(h * scale / 100, 2) + 0.4), dpi=100)
    ax = fig.add_axes([0.02, 0.02, 0.96, 0.9])
    ax.add_patch(Rectangle((0, 0), w, h, facecolor="#fdf6e3", edgecolor="#bbbbbb"))
    for layer, paths in layers.items():
        if paths:
            ax.add_collection(LineCollection([p for p in paths if len(p) > 1], colors=COLORS.get(layer, "#666"), linewidths=0.4))
    for layer, x0, y0, x1, y1, dashed in rects:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor=COLORS.get(layer, "#666"),
                               linestyle="--" if dashed else "-", linewidth=1.0))
    ax.set_xlim(-5, w + 5)
    ax.set_ylim(-5, h + 5)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return write_atomic(path, buf.getvalue())
