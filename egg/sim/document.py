"""The sim.json document (``egg.sim/1``, :mod:`egg.contracts.sim`) of a simulation outcome:
deployed node positions, centrelines, deviation from the design surface, bending stress, where
the sliding ends came to rest, and the solver's record of every continuation stage."""

from __future__ import annotations

import numpy as np

from ..contracts.document import FileRef
from ..contracts.sim import Deviation, MemberStress, Node, Settings, Sim, Sliding, Stage
from .connections import connection_gaps, end_kinematics
from .deviation import deviation_stats, surface_distances
from .energy import frame_at
from .stress import member_stresses


def stage_of(name: str, res, load: float) -> Stage:
    """The record of one continuation stage from its solver :class:`~egg.sim.solver.Result`;
    ``load`` is the gravity fraction it was solved at."""
    return Stage(name, float(load), bool(res.converged), int(res.iterations), float(res.residual),
                 float(res.tolerance), res.status, float(res.energy))


def status_of(out) -> str:
    """The outcome in words: converged, or which stage did not and why."""
    if not out.converged:
        last = out.stages[-1] if out.stages else None
        return (f"not converged in stage '{last.stage}': {last.status}" if last
                else "not converged: no stage was run")
    if not out.continuation_complete:
        bad = next(s for s in out.stages if not s.converged)
        return (f"converged, but the continuation stage '{bad.stage}' did not ({bad.status}); "
                "the final solve started from there")
    return "converged"


def midsurface_points(system, fr: dict, model) -> np.ndarray:
    """(n, 3) centreline vertices shifted by -+h/2 along the vertex normal (family 0: +, 1: -)."""
    family = {m.id: m.family for m in model.design.members}
    x = fr["x"].copy()
    n = np.zeros_like(x)
    np.add.at(n, system.edges[:, 0], fr["m1"])
    np.add.at(n, system.edges[:, 1], fr["m1"])
    n /= np.linalg.norm(n, axis=1)[:, None]
    h = model.section.thickness
    for r, mid in enumerate(model.member_ids):
        v0, k = system.rod_vertices[r]
        side = 0.5 if family[mid] == 0 else -0.5
        x[v0:v0 + k] += side * h * n[v0:v0 + k]
    return x


def support_gap(system, z: np.ndarray, fr: dict) -> float:
    """The largest distance (m) of a supported rod point from its support point (0 without
    supports that hold a point)."""
    anc = system.anchors
    held = anc["has_point"]
    if not np.any(held):
        return 0.0
    q = end_kinematics(system, z, fr, anc["end"][held])["q"]
    return float(np.max(np.linalg.norm(q - anc["point"][held], axis=1)))


def sim_document(out, design: FileRef | None = None, init: str | None = None, max_iter: int | None = None) -> Sim:
    """The :class:`~egg.contracts.sim.Sim` of an :class:`~egg.sim.simulate.Outcome`; ``design``
    is the design file simulated (its :class:`FileRef`), ``init`` (default: the outcome's start)
    and ``max_iter`` as run."""
    init = out.init if init is None else init
    model, system, res = out.model, out.system, out.result
    fr = frame_at(system, res.z, res.frames)
    con = system.connections
    nodes = []
    if len(con["ends"]):
        a = end_kinematics(system, res.z, fr, con["ends"][:, 0])
        b = end_kinematics(system, res.z, fr, con["ends"][:, 1])
        gaps = connection_gaps(system, res.z, fr)
        by_index = {v: k for k, v in model.connection_ends.items()}
        normals = a["m"] / np.linalg.norm(a["m"], axis=1)[:, None]
        nodes = [Node(by_index[i], 0.5 * (a["q"][i] + b["q"][i]), normals[i], float(gaps[i]))
                 for i in range(len(con["ends"]))]
    centerlines = {mid: res.rod_points(r).copy() for r, mid in enumerate(model.member_ids)}
    dist = surface_distances(res.positions(), model.surface_vertices, model.surface_faces)
    # the grid's mid-surface: each centreline moved h/2 back towards the other family along
    # its normal (the centrelines themselves sit h/2 off the surface by construction)
    mid = midsurface_points(system, fr, model)
    dist_mid = surface_distances(mid, model.surface_vertices, model.surface_faces)
    stress = tuple(MemberStress(**s) for s in member_stresses(system, res.z, res.frames, names=model.member_ids))
    sliding = []
    ends = system.ends
    for cid, i in model.connection_ends.items():
        for col in (0, 1):
            e = con["ends"][i, col]
            if ends["u_dof"][e] >= 0:
                r = ends["rod"][e]
                e0, ne = system.rod_edges[r]
                edge = float(np.mean(system.rest[e0:e0 + ne]))
                sliding.append(Sliding(cid, model.member_ids[r], float(res.z[ends["u_dof"][e]] * edge),
                                       (float(ends["lo"][e] * edge), float(ends["hi"][e] * edge))))
    st = model.structure
    settings = Settings(
        gravity=np.asarray(system.gravity, float), scale=model.scale, material=model.material,
        width=model.section.width, thickness=model.section.thickness, friction_mu=model.friction_mu,
        friction_eps=st.friction_eps, friction_preset=model.friction_preset, points_per_member=model.points,
        anchored_connections=tuple(model.anchored), connection_stiffness=st.connection_stiffness,
        support_stiffness=st.support_stiffness, init=init, max_iter=max_iter)
    return Sim(
        design=design, converged=out.converged, iterations=out.iterations, energy=float(res.energy),
        settings=settings, nodes=tuple(nodes), centerlines=centerlines,
        deviation=Deviation(**deviation_stats(dist, model.scale, model.section.width)), stress=stress,
        continuation_complete=out.continuation_complete,
        energy_parts={k: float(v) for k, v in res.parts.items()}, residual_force=float(res.residual),
        tolerance=float(res.tolerance), status=status_of(out), stages=tuple(out.stages), seconds=out.seconds,
        deviation_midsurface=Deviation(**deviation_stats(dist_mid, model.scale, model.section.width)),
        breaking=tuple(s.member for s in stress if s.breaks), sliding=tuple(sliding),
        support_gap=support_gap(system, res.z, fr))
