"""Deployment from the flat grid along the paper's path (TOG 2020, Section 5; SCF 2020, Section 3:
"pulling two corners of the planar grid apart and applying some additional bending", "fix it
to the supports").

1. Every lamella is laid out straight as in the planar state (``member.plane``), the two
   families one thickness apart. The flat grid is placed by the rigid motion that best fits its
   anchored points to the design's (:func:`egg.fit.fit`, weighted: the two pulled corners 1,
   the others :data:`PLACEMENT_WEIGHT`). Sliding ends start at their hole (``from``, the
   planar position of the connection).
2. The grid is pre-bent: every vertex is moved a fraction ``prebend`` of the way to its
   position on the design surface, which decides the buckling direction.
3. Two corners are anchored and pulled apart: of the four corners the two farthest apart in
   the flat grid (:func:`pulled_corners`), moved from where they are to their design point and
   tangent plane; every other anchor is free (stage "deploying: two corners pulled").
4. The grid is fixed on its supports: the other anchors are pulled from where the deployed
   grid holds them to their design point and tangent plane, the corners holding (stage
   "fixing the supports").

Each stage (:func:`pull`) is first tried all the way in one step (``steps`` = 1; a failed step
is halved down to 1/64, a step that went through doubled) and solved without gravity: the
two corners to ``tol.sim_pull_force_rel`` (1e2 of the force scale: the grid held at two
corners is a floppy mechanism, and its slow last drift, 60 of 109 Newton iterations on the
archway before the screws' Hessian correction, does not change where the support stage takes it up to mu = 0.273), the supports to
``tol.sim_deploy_force_rel`` (1e-2); the anchored solve that follows is exact. Every solve
shares the system's Hessian pattern and symbolic analysis and starts from the last state
(``z0``, ``frames``).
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

#: weight of the anchored points other than the two pulled corners in the placement of the flat grid
PLACEMENT_WEIGHT = 1e-2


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


def flat_continuation(model, system, options, steps: int = 1, stages=None, progress=None,
                      prebend: float = 0.1):
    """Deploy the flat grid along the paper's path (module doc), recording every step in
    ``stages``; returns (z, frames) of the grid fixed on its supports, without gravity."""
    stages = [] if stages is None else stages
    design, f = model.design, model.scale
    conns = design.connection_by_id
    sup = design.supports
    if len(sup) < 3:
        raise EggValueError("the flat start needs at least 3 supports to place the grid; use --init surface")
    # placed by the rigid motion that best fits the anchored points, the two pulled corners
    # weighing most: they start where they will be pulled apart from, the others settle the
    # rotation about the line between them
    corners = pulled_corners(model)
    ids = list(dict.fromkeys(model.anchor_connections))
    anchor_point = {s.connection: s.point for s in sup}
    src = np.array([[*conns[c].point_plane, 0.0] for c in ids], float) * f
    dst = np.array([anchor_point.get(c, conns[c].point) for c in ids], float) * f
    placed = fit(src, dst, weights=np.where(np.isin(ids, corners), 1.0, PLACEMENT_WEIGHT))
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
    # the paper's path: two corners anchored and pulled apart to their design position and
    # tangent plane (the grid deploys), then the other supports fixed
    pulled = np.isin(model.anchor_connections, corners)
    z, frames, ok = pull(system, z, frames, pulled, pulled, options, steps, stages, progress,
                         "deploying: two corners pulled", tol.sim_pull_force_rel)
    if ok and not pulled.all():
        z, frames, _ = pull(system, z, frames, np.ones_like(pulled), ~pulled, options, steps, stages, progress,
                            "fixing the supports", tol.sim_deploy_force_rel)
    return z, frames


def pulled_corners(model) -> list[int]:
    """The two anchored connections the deployment pulls apart: of the design's four corners
    (else of all anchored connections) the two farthest apart in the flat grid."""
    from .model import corner_connections

    conns = model.design.connection_by_id
    ids = [c for c in corner_connections(model.design) if c in model.anchor_connections]
    if len(ids) < 2:
        ids = list(dict.fromkeys(model.anchor_connections))
    p = np.array([[*conns[c].point_plane, 0.0] for c in ids], float)
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    return [ids[i], ids[j]]


def pull(system, z, frames, active, moving, options, steps, stages, progress, label, gtol):
    """Pull the ``moving`` anchors (bool per anchor) from where their rod points are in state z
    to their design point and tangent plane, the ``active`` anchors holding (the others
    free), in steps: the first 1/``steps`` of the way, a failed one halved (down to 1/64), a step that
    went through doubled; each step is an equilibrium without gravity to the residual force
    ``gtol`` (relative to the force scale). Returns (z, frames, every step converged)."""
    fr = frame_at(system, z, frames)
    start = end_kinematics(system, z, fr, system.anchors["end"])
    m0 = start["m"] / np.linalg.norm(start["m"], axis=1)[:, None]
    p1, n1 = system.anchors["point"], system.anchors["normal"]
    p0 = np.where(moving[:, None], start["q"], p1)
    n0 = np.where(moving[:, None], m0, n1)

    def targets(s):
        n = (1 - s) * n0 + s * n1
        return {"point": (1 - s) * p0 + s * p1, "active": active,
                "normal": n / np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]}

    done, step = 0.0, 1.0 / max(steps, 1)
    options = replace(options, gtol=max(options.gtol, gtol))  # the final solve is exact
    while done < 1.0 - tol.sim_continuation_done:
        s = min(1.0, done + step)
        trial = solve(system, z0=z, frames=frames, options=options, load=0.0, targets=targets(s))
        if trial.converged:
            z, frames, done = trial.z, trial.frames, s
            step = 2 * step
            stages.append(stage_of(f"{label}: {100 * s:.0f}% of the way", trial, 0.0))
            report(progress, f"simulate: {label}", int(round(100 * s)), 100)
        else:
            step /= 2
            if step < 1.0 / 64:
                stages.append(stage_of(f"{label}: {100 * s:.0f}% of the way", trial, 0.0))
                return trial.z, trial.frames, False
    return z, frames, True


def _members_of(model, cid, con, i):
    """Member ids of the (rod a, rod b) ends of connection index i."""
    rods = [model.structure.end_rod(e) for e in con["ends"][i]]
    return [model.member_ids[r] for r in rods]
