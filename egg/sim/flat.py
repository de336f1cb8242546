"""Continuation from the flat grid to the anchored state (TOG 2020, Section 5; SCF 2020,
Section 3: "pre-bend the grid, fix it to the supports, then deploy").

1. Every lamella is laid out straight as in the planar state (``member.plane``), the two
   families one thickness apart, and the flat grid is placed over the supports by the rigid
   motion that best fits its support points to the design's (Kabsch, :func:`egg.fit.fit`). Sliding ends start at the
   hole (``from``, the planar position of the connection).
2. The grid is pre-bent: every vertex is moved a fraction ``prebend`` of the way to its
   position on the design surface, which decides the buckling direction.
3. The supports are pulled from there (the pre-bent grid itself, not an equilibrium of it) to
   their design point and tangent plane in ``steps`` steps; each step is an equilibrium (no
   gravity) to the path tolerance
   (``tol.sim_path_force_rel``; the anchored solve that follows is exact); a step that went
   through is doubled, a failed one halved (down to 1/64), as the gravity ramp.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import EggValueError
from ..fit import fit
from ..progress import report
from ..tolerances import tol
from .connections import end_kinematics
from .document import stage_of
from .energy import frame_at, initial_frames
from .frames import edge_vectors, initial_director
from .solver import solve


def flat_positions(model, system) -> np.ndarray:
    """(n, 3) vertex positions of the flat grid in the plane z = 0 (+- h/2 per family)."""
    f, h = model.scale, model.section.thickness
    members = model.design.member_by_id
    x = np.empty_like(system.x0)
    for r, mid in enumerate(model.member_ids):
        m = members[mid]
        plane = m.plane * f
        p0, p1 = plane[0], plane[-1]
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        v0, k = system.rod_vertices[r]
        e0, ne = system.rod_edges[r]
        a = np.concatenate([[0.0], np.cumsum(system.rest[e0:e0 + ne])])
        xy = p0 + a[:, None] * d
        x[v0:v0 + k] = np.column_stack([xy, np.full(k, (-0.5 if m.family == 0 else 0.5) * h)])
    return x


def flat_continuation(model, system, options, steps: int = 8, stages=None, progress=None,
                      prebend: float = 0.1):
    """Run the flat-to-anchored continuation; returns (z, frames) of the anchored grid."""
    stages = [] if stages is None else stages
    design, f = model.design, model.scale
    conns = design.connection_by_id
    sup = design.supports
    if len(sup) < 3:
        raise EggValueError("the flat start needs at least 3 supports to place the grid; use --init surface")
    src = np.array([[*conns[s.connection].point_plane, 0.0] for s in sup], float) * f
    dst = np.array([s.point for s in sup], float) * f
    placed = fit(src, dst)
    x_flat = placed.apply(flat_positions(model, system))
    x_surf = system.x0
    x_init = x_flat + prebend * (x_surf - x_flat)
    n_flat = placed.rotation @ np.array([0.0, 0.0, 1.0])
    # sliding ends start at the hole: their planar position
    z = system.z0()
    z[: 3 * system.n_vertices] = x_init.ravel()
    ends = system.ends
    con = system.connections
    for cid, i in model.connection_ends.items():
        for col, mid in enumerate(_members_of(model, cid, con, i)):
            e = con["ends"][i, col]
            if ends["u_dof"][e] >= 0:
                r = ends["rod"][e]
                l = float(np.mean(system.rest[system.rod_edges[r][0]: system.rod_edges[r][0] + system.rod_edges[r][1]]))
                u = model.plane_s[(cid, mid)] / l
                pad = tol.sim_slide_start_pad
                z[ends["u_dof"][e]] = min(max(u, ends["lo"][e] + pad), ends["hi"][e] - pad)
    # reference frames of the pre-bent flat grid: its normal blended towards the design's
    _, _, tan = edge_vectors(x_init, system.edges)
    d_surf = system.d1
    blend = (1 - prebend) * n_flat[None, :] + prebend * d_surf
    system_d1 = initial_director(tan, blend)
    saved = system.x0, system.d1
    system.x0, system.d1 = x_init, system_d1
    try:
        frames = initial_frames(system)
    finally:
        system.x0, system.d1 = saved
    fr = frame_at(system, z, frames)
    start = end_kinematics(system, z, fr, system.anchors["end"])
    p0, n0 = start["q"], start["m"] / np.linalg.norm(start["m"], axis=1)[:, None]
    p1, n1 = system.anchors["point"], system.anchors["normal"]

    def targets(s):
        n = (1 - s) * n0 + s * n1
        return {"point": (1 - s) * p0 + s * p1,
                "normal": n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]}

    done, step = 0.0, 1.0 / max(steps, 1)
    options = replace(options, gtol=max(options.gtol, tol.sim_path_force_rel))  # the final solve is exact
    # the deployment starts at the pre-bent flat grid itself: equilibrating it with the supports
    # at their start first cost as many iterations as the surface start, for the same final state
    while done < 1.0 - tol.sim_continuation_done:
        s = min(1.0, done + step)
        trial = solve(system, z0=z, frames=frames, options=options, load=0.0, targets=targets(s))
        if trial.converged:
            z, frames, done = trial.z, trial.frames, s
            step = 2 * step  # as the gravity ramp: a step that went through is doubled
            stages.append(stage_of(f"deploying: supports {100 * s:.0f}% of the way", trial, 0.0))
            report(progress, "simulate: deploying from flat", int(round(100 * s)), 100)
        else:
            step /= 2
            if step < 1.0 / 64:
                stages.append(stage_of(f"deploying: supports {100 * s:.0f}% of the way", trial, 0.0))
                return trial.z, trial.frames
    return z, frames


def _members_of(model, cid, con, i):
    """Member ids of the (rod a, rod b) ends of connection index i."""
    rods = [model.structure.end_rod(e) for e in con["ends"][i]]
    return [model.member_ids[r] for r in rods]
