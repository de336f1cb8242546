"""Pictures of a toolpath: beam-on moves coloured by power, travels dotted (PNG via matplotlib)."""

from __future__ import annotations

from pathlib import Path

from egg.outputs import write_output


def draw_toolpath(moves, path: str | Path, bed_mm: tuple | None = None, title: str = "") -> Path:
    """Draw ``moves`` (objects with ``start``, ``end``, ``beam``, ``s``) to a PNG at ``path`` (mm axes)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(8, 6), dpi=120)
    cuts = [((m.start[0], m.start[1]), (m.end[0], m.end[1])) for m in moves if m.beam]
    power = [m.s for m in moves if m.beam]
    travel = [((m.start[0], m.start[1]), (m.end[0], m.end[1])) for m in moves if not m.beam]
    if travel:
        ax.add_collection(LineCollection(travel, colors="0.6", linewidths=0.6, linestyles=":", label="travel (beam off)"))
    if cuts:
        lc = LineCollection(cuts, cmap="inferno_r", linewidths=1.0, label="beam on")
        lc.set_array(power)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="S (power word)")
    if bed_mm:
        ax.plot([0, bed_mm[0], bed_mm[0], 0, 0], [0, 0, bed_mm[1], bed_mm[1], 0], color="0.3", lw=0.8)
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    if cuts or travel:
        ax.legend(loc="upper right", fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return write_output(path, buf.getvalue())
