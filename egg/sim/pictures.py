"""Pictures of a simulation: the deployed grid coloured by deviation and by stress, and the
scaling study's plots (matplotlib, Agg backend, PNG, each file written atomically)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Callable

import numpy as np

from ..files import write_atomic
from ..plot3d import equal_axes

#: resolution of every picture, dots per inch
DPI = 110


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    _plt().close(fig)
    return write_atomic(path, buf.getvalue())


def grid_picture(lines: list, values: list, path, label: str, title: str = "",
                 vmax: float | None = None, supports=None, cmap: str = "viridis") -> Path:
    """3D picture of polylines (each (k, 3), metres) coloured by per-vertex ``values``."""
    plt = _plt()
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    segs, cols = [], []
    for pts, val in zip(lines, values):
        pts, val = np.asarray(pts), np.asarray(val)
        segs.append(np.stack([pts[:-1], pts[1:]], 1))
        cols.append(0.5 * (val[:-1] + val[1:]))
    segs, cols = np.concatenate(segs), np.concatenate(cols)
    fig = plt.figure(figsize=(9, 6.5))
    ax = fig.add_subplot(projection="3d")
    top = vmax if vmax is not None else (float(cols.max()) if cols.size and cols.max() > 0 else 1.0)
    coll = Line3DCollection(segs, cmap=cmap, linewidths=2.2)
    coll.set_array(cols)
    coll.set_clim(0.0, top)
    ax.add_collection3d(coll)
    allp = segs.reshape(-1, 3)
    lo, hi = allp.min(0), allp.max(0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    equal_axes(ax)
    if supports is not None and len(supports):
        s = np.asarray(supports)
        ax.scatter(s[:, 0], s[:, 1], s[:, 2], c="k", marker="^", s=30, label="supports")
        ax.legend(loc="upper left")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    fig.colorbar(coll, ax=ax, shrink=0.6, label=label)
    ax.set_title(title)
    fig.tight_layout()
    return save(fig, path)


def simulation_pictures(outcome, sim, place: Callable[[str], Path]) -> dict[str, str]:
    """deviation.png (distance / lamella width) and stress.png (sigma / strength) of an
    :class:`~egg.sim.simulate.Outcome` and its :class:`~egg.contracts.sim.Sim`, written to
    ``place(file_name)`` (e.g. :meth:`egg.outputs.OutputFolder.path`); name -> path."""
    from .deviation import surface_distances
    from .stress import vertex_stress

    model, system, res = outcome.model, outcome.system, outcome.result
    lines, dev, sig = [], [], []
    dist = surface_distances(res.positions(), model.surface_vertices, model.surface_faces)
    stress = vertex_stress(system, res.z, res.frames)
    for r in range(len(model.member_ids)):
        v0, k = system.rod_vertices[r]
        lines.append(res.rod_points(r))
        dev.append(dist[v0:v0 + k] / model.section.width)
        sig.append(stress[v0:v0 + k] / system.sections[r].bending_strength)
    sup = system.anchors["point"]
    d = sim.deviation
    files = {
        "deviation": grid_picture(
            lines, dev, place("deviation.png"), "distance to design surface / lamella width",
            f"deviation: mean {d.mean * 1e3:.2f} mm, max {d.max * 1e3:.2f} mm, NRMSE {d.nrmse * 1e3:.3f} mm"
            f" (f = {model.scale:g}, {'converged' if sim.converged else 'NOT converged'})", supports=sup),
        "stress": grid_picture(
            lines, sig, place("stress.png"), "bending stress / strength",
            f"peak bending stress {sim.peak_stress / 1e6:.1f} MPa; "
            f"breaking lamellas: {', '.join(map(str, sim.breaking)) or 'none'}",
            vmax=max(1.0, max(float(np.max(v)) for v in sig)), supports=sup, cmap="magma"),
    }
    return {k: str(v) for k, v in files.items()}


def scaling_pictures(study, place: Callable[[str], Path]) -> dict[str, str]:
    """nrmse_vs_scale.png (with and without gravity, per material) and materials.png of an
    :class:`~egg.contracts.scaling.Scaling`, written to ``place(file_name)``; name -> path."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for k, m in enumerate(study.materials):
        c = f"C{k}"
        for curve, style, lab in ((m.nrmse_no_gravity, "o--", "no gravity"), (m.nrmse_gravity, "s-", "gravity")):
            pts = sorted(curve.items())
            if pts:
                ax.plot([p[0] for p in pts], [p[1] * 1e3 for p in pts], style, color=c,
                        label=f"{m.material}, {lab}")
        if m.collapse_factor is not None:
            ax.axvline(m.collapse_factor, color=c, lw=0.8, ls=":")
    for r in study.failed:
        ax.plot([r.scale], [0], "rx")
    ax.set_xlabel("scale factor f")
    ax.set_ylabel("NRMSE (mm)")
    ax.set_title("Scaling: NRMSE = RMS distance to design surface / f")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p1 = save(fig, place("nrmse_vs_scale.png"))
    fig, ax1 = plt.subplots(figsize=(7.5, 4.5))
    names = [m.material for m in study.materials]
    vals = [m.nrmse_at_compare if m.nrmse_at_compare is not None else np.nan for m in study.materials]
    lam = [m.specific_modulus / 1e6 for m in study.materials]
    x = np.arange(len(names))
    ax1.bar(x - 0.2, np.array(vals) * 1e3, 0.4, label=f"NRMSE at f = {study.compare_at:g} (mm)")
    ax2 = ax1.twinx()
    ax2.bar(x + 0.2, lam, 0.4, color="C1", label="specific modulus E/rho (1e6 m^2/s^2)")
    ax1.set_xticks(x, names, rotation=20)
    ax1.set_ylabel("NRMSE (mm)")
    ax2.set_ylabel("E / rho (1e6 m^2/s^2)")
    fig.legend(loc="upper right", fontsize=8)
    ax1.set_title(f"Materials at f = {study.compare_at:g}")
    fig.tight_layout()
    p2 = save(fig, place("materials.png"))
    return {"nrmse_vs_scale": str(p1), "materials": str(p2)}
