"""Pictures a designer wants to see (matplotlib, no screen needed): the surface with both
families, notches and supports; the planar layout; the distance maps with their cladding
curves; the diagonal criterion over alpha. Each function writes one PNG and returns its path."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import distance_maps
from .plot3d import equal_axes

COLOURS = ("#1f77b4", "#d62728")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    import io

    from .files import write_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130, bbox_inches="tight")
    _plt().close(fig)
    return write_atomic(path, buf.getvalue())


def surface_view(result, path: Path) -> Path:
    """The design surface with both families, notched connections and supports."""
    plt = _plt()
    surf = result.surface
    fig = plt.figure(figsize=(9, 6))
    ax = fig.add_subplot(projection="3d")
    step = max(1, len(surf.faces) // 6000)
    ax.plot_trisurf(surf.vertices[:, 0], surf.vertices[:, 1], surf.vertices[:, 2], triangles=surf.faces[::step],
                    color="0.85", alpha=0.35, linewidth=0)
    for m in result.members:
        p = m.surface
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=COLOURS[m.family], lw=2.2 if m.boundary else 1.2)
    notched = {n.connection for n in result.notches}
    pts = np.array([c.point for c in result.connections if c.id in notched]).reshape(-1, 3)
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=6, color="orange", label=f"notched connections ({len(notched)})")
    sp = np.array([s.point for s in result.supports]).reshape(-1, 3)
    ax.scatter(sp[:, 0], sp[:, 1], sp[:, 2], s=40, marker="^", color="k", label=f"supports ({len(sp)})")
    equal_axes(ax)
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_zlabel("z (m)")
    ax.legend(loc="upper left")
    ax.set_title("Geodesic grid on the design surface")
    return _save(fig, path)


def planar_layout(result, path: Path) -> Path:
    """The flat grid: straight lamellas, holes, notch slots (from planar to surface position)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 7))
    by_id = {m.id: m for m in result.members}
    for m in result.members:
        ax.plot(m.plane[:, 0], m.plane[:, 1], color=COLOURS[m.family], lw=2.2 if m.boundary else 1.0)
    for n in result.notches:
        m = by_id[n.member]
        d = (m.plane[1] - m.plane[0]) / m.plane_length
        a, b = m.plane[0] + n.start * d, m.plane[0] + n.end * d
        ax.plot([a[0], b[0]], [a[1], b[1]], color="orange", lw=3.5, solid_capstyle="round")
    pp = np.array([c.point_plane for c in result.connections])
    ax.scatter(pp[:, 0], pp[:, 1], s=5, color="k", zorder=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)")
    ax.set_title(f"Planar layout at alpha = {np.degrees(result.alpha):.1f} deg: {len(result.notches)} notches (orange)")
    return _save(fig, path)


def cladding_maps(result, path: Path) -> Path:
    """D - D_bar for both families with the zero set (cladding function) and the members."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    lengths = result.check.patch.lengths
    for fam, ax in zip((0, 1), axes):
        m = result.check.maps[fam]
        g = m.D - distance_maps.planar_map(result.quad, fam, m.u1, m.u2, lengths)
        lim = np.nanmax(np.abs(g))
        im = ax.pcolormesh(m.u2, m.u1, 1000 * g, cmap="RdBu_r", vmin=-1000 * lim, vmax=1000 * lim, shading="auto")
        ax.contour(m.u2, m.u1, g, levels=[0.0], colors="k", linewidths=1.0)
        mem = [x for x in result.members if x.family == fam]
        ax.plot([x.u2 for x in mem], [x.u1 for x in mem], "o", color="gold", ms=4, mec="k", label="members")
        ax.set_xlabel("u2 on the end side (m)"), ax.set_ylabel("u1 on the start side (m)")
        ax.set_title(f"family {fam}: D - D_bar (mm), zero set = cladding")
        fig.colorbar(im, ax=ax)
        ax.legend(loc="lower right")
    return _save(fig, path)


def criterion_plot(check, alpha: float | None, path: Path) -> Path:
    """(e - e_bar)(f - f_bar) over alpha, with the feasible domain and the chosen alpha."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    deg = np.degrees(check.criterion.alphas)
    ax.plot(deg, 1e4 * check.criterion.value, color="k", lw=1.2)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.fill_between(deg, 0, 1, where=check.scan.feasible, transform=ax.get_xaxis_transform(), color="g", alpha=0.15,
                    label="feasible alpha")
    if alpha is not None:
        ax.axvline(np.degrees(alpha), color="r", lw=1.2, label=f"alpha = {np.degrees(alpha):.1f} deg")
    ax.set_xlabel("alpha (deg)"), ax.set_ylabel("(e - e_bar)(f - f_bar) (cm^2)")
    ax.set_title("Diagonal criterion: feasible where negative and both cladding functions are monotone")
    ax.legend()
    return _save(fig, path)


def coverage_figure(surface, patch, coverage):
    """The matplotlib figure of :func:`coverage_view`: faces coloured by their mean gap in mm,
    the colour scale from 0 to the largest gap (not the surface's height range)."""
    plt = _plt()
    fig = plt.figure(figsize=(9, 6))
    ax = fig.add_subplot(projection="3d")
    v = surface.vertices
    gap = np.nan_to_num(coverage.gap[surface.faces].mean(axis=1), nan=-1.0) * 1000
    keep = gap >= 0
    coll = ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=surface.faces[keep], cmap="magma", linewidth=0)
    coll.set_array(gap[keep])
    # plot_trisurf scales the colours to the heights; set_array alone keeps those limits
    coll.set_clim(0.0, max(float(gap[keep].max(initial=0.0)), 1e-9))
    fig.colorbar(coll, ax=ax, label="gap to the nearest shortest geodesic path (mm)")
    for side in patch.sides:
        ax.plot(side[:, 0], side[:, 1], side[:, 2], color="k", lw=1.5)
    for r in coverage.regions:
        ax.scatter(*r.worst, color="cyan", s=60, marker="x")
    equal_axes(ax)
    ax.set_title(f"Coverage by shortest geodesics: {100 * coverage.uncovered_share:.1f}% of the patch uncovered")
    return fig


def coverage_view(surface, patch, coverage, path: Path) -> Path:
    """The patch coloured by the coverage gap (mm): where no shortest geodesic passes."""
    return _save(coverage_figure(surface, patch, coverage), path)


def modules_view(result, path: Path) -> Path:
    """All modules on the surface (one colour each) and each module's planar layout."""
    plt = _plt()
    n = len(result.modules)
    fig = plt.figure(figsize=(5 * (n + 1), 5))
    ax = fig.add_subplot(1, n + 1, 1, projection="3d")
    colours = plt.get_cmap("tab10")
    for k, mod in enumerate(result.modules):
        for m in mod.members:
            p = m.surface
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colours(k), lw=2.0 if m.boundary else 0.9)
    equal_axes(ax)
    ax.set_title(f"{n} modules on the surface")
    for k, mod in enumerate(result.modules):
        a = fig.add_subplot(1, n + 1, k + 2)
        for m in mod.members:
            a.plot(m.plane[:, 0], m.plane[:, 1], color=colours(k), lw=2.0 if m.boundary else 0.9)
        a.set_aspect("equal")
        a.set_title(f"module {k}: alpha = {np.degrees(mod.alpha):.1f} deg, {len(mod.notches)} notches")
    return _save(fig, path)
