"""The simulation pipeline: design -> model -> continuation -> equilibrium -> sim.json.

Continuation (TOG 2020, Section 5, "brings the flat grid to the anchored state"):

1. ``init="surface"`` (default) starts every lamella on its geodesic of the design surface and
   solves the anchored grid without gravity; ``init="flat"`` starts from the planar (flat)
   layout placed over the supports and pulls the supports from there to their design position
   and tangent plane in ``flat_steps`` steps (each an equilibrium), pre-bent towards the design.
2. Gravity is then applied in load steps 0 -> 1; a step that fails is halved (down to 1/64),
   each step starting from the last equilibrium.

The outcome says honestly whether every stage converged (residual force and iterations).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..progress import report
from .connections import connection_gaps, end_kinematics
from .deviation import deviation_stats, surface_distances
from .energy import frame_at
from .model import GridModel, from_design
from .solver import Result, SolverOptions, solve
from .stress import member_stresses


@dataclass
class Outcome:
    model: GridModel
    system: object
    result: Result
    stages: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def converged(self) -> bool:
        """The final state is an equilibrium of the full problem (the last stage converged)."""
        return bool(self.stages) and self.stages[-1]["converged"] and self.stages[-1]["load"] == (
            1.0 if np.any(self.system.gravity) else 0.0)

    @property
    def continuation_complete(self) -> bool:
        """Every continuation stage converged (the path was followed all the way)."""
        return all(s["converged"] for s in self.stages)

    @property
    def iterations(self) -> int:
        return int(sum(s["iterations"] for s in self.stages))


def _stage(stages, name, res, load):
    stages.append({"stage": name, "load": load, "converged": bool(res.converged),
                   "iterations": int(res.iterations), "residual_force": float(res.residual),
                   "tolerance": float(res.tolerance), "status": res.status,
                   "energy": float(res.energy)})


def equilibrium(system, options=SolverOptions(), gravity: bool = True, progress=None,
                z0=None, frames=None, stages=None) -> tuple[Result, list]:
    """Solve without gravity, then ramp gravity in adaptive load steps. Returns (result, stages)."""
    stages = [] if stages is None else stages
    res = solve(system, z0=z0, frames=frames, options=options, load=0.0)
    _stage(stages, "anchored, no gravity", res, 0.0)
    report(progress, "simulate: equilibrium", 1, 3 if gravity else 1)
    if not gravity or not np.any(system.gravity) or not res.converged:
        return res, stages
    load, step = 0.0, 1.0
    last = res
    while load < 1.0 - 1e-12:
        target = min(1.0, load + step)
        trial = solve(system, z0=last.z, frames=last.frames, options=options, load=target)
        if trial.converged:
            _stage(stages, "gravity", trial, target)
            last, load = trial, target
            step = min(2 * step, 1.0)
            report(progress, "simulate: equilibrium", 2, 3)
        else:
            step /= 2
            if step < 1.0 / 64:
                _stage(stages, "gravity", trial, target)
                return trial, stages
    report(progress, "simulate: equilibrium", 3, 3)
    return last, stages


def simulate(design: dict, scale: float = 1.0, gravity: bool = False, material: str | None = None,
             friction="paper", points: int = 50, options: SolverOptions = SolverOptions(),
             init: str = "surface", flat_steps: int = 8, progress=None) -> Outcome:
    """Simulate the deployed grid of ``design`` (egg.design/1) and return the outcome."""
    t0 = time.perf_counter()
    report(progress, "simulate: model", 0, 1)
    model = from_design(design, scale=scale, gravity=gravity, material=material,
                        friction=friction, points=points)
    system = model.structure.build()
    report(progress, "simulate: model", 1, 1)
    stages: list = []
    z0 = frames = None
    if init == "flat":
        from .flat import flat_continuation

        z0, frames = flat_continuation(model, system, options, flat_steps, stages, progress)
    res, stages = equilibrium(system, options, gravity, progress, z0=z0, frames=frames, stages=stages)
    return Outcome(model, system, res, stages, time.perf_counter() - t0)


def _status(out: Outcome) -> str:
    if not out.converged:
        last = out.stages[-1] if out.stages else {"stage": "none", "status": "not run"}
        return f"not converged in stage '{last['stage']}': {last['status']}"
    if not out.continuation_complete:
        bad = next(s for s in out.stages if not s["converged"])
        return (f"converged, but the continuation stage '{bad['stage']}' did not ({bad['status']}); "
                "the final solve started from there")
    return "converged"


def midsurface_points(system, fr: dict, model) -> np.ndarray:
    """(n, 3) centreline vertices shifted by -+h/2 along the vertex normal (family 0: +, 1: -)."""
    design = {m["id"]: m for m in model.design["members"]}
    x = fr["x"].copy()
    n = np.zeros_like(x)
    np.add.at(n, system.edges[:, 0], fr["m1"])
    np.add.at(n, system.edges[:, 1], fr["m1"])
    n /= np.linalg.norm(n, axis=1)[:, None]
    h = model.section.thickness
    for r, mid in enumerate(model.member_ids):
        v0, k = system.rod_vertices[r]
        side = 0.5 if design[mid]["family"] == 0 else -0.5
        x[v0:v0 + k] += side * h * n[v0:v0 + k]
    return x


def sim_document(out: Outcome, design_path: str | Path | None = None) -> dict:
    """The sim.json document (egg.sim/1) of an outcome."""
    model, system, res = out.model, out.system, out.result
    fr = frame_at(system, res.z, res.frames)
    con = system.connections
    nodes = []
    if len(con["ends"]):
        a = end_kinematics(system, res.z, fr, con["ends"][:, 0])
        b = end_kinematics(system, res.z, fr, con["ends"][:, 1])
        gaps = connection_gaps(system, res.z, fr)
        by_index = {v: k for k, v in model.connection_ends.items()}
        for i in range(len(con["ends"])):
            nodes.append({"connection": by_index[i], "point": (0.5 * (a["q"][i] + b["q"][i])).tolist(),
                          "normal": a["m"][i].tolist(), "gap": float(gaps[i])})
    centerlines = {str(mid): res.rod_points(r).tolist() for r, mid in enumerate(model.member_ids)}
    pts = res.positions()
    dist = surface_distances(pts, model.surface_vertices, model.surface_faces)
    dev = deviation_stats(dist, model.scale, model.section.width)
    # the grid's mid-surface: each centreline moved h/2 back towards the other family along
    # its normal (the centrelines themselves sit h/2 off the surface by construction)
    mid = midsurface_points(system, fr, model)
    dev_mid = deviation_stats(surface_distances(mid, model.surface_vertices, model.surface_faces),
                              model.scale, model.section.width)
    stress = member_stresses(system, res.z, res.frames, names=model.member_ids)
    sliding = []
    ends = system.ends
    for cid, i in model.connection_ends.items():
        for k, col in enumerate((0, 1)):
            e = con["ends"][i, col]
            if ends["u_dof"][e] >= 0:
                r = ends["rod"][e]
                u = res.z[ends["u_dof"][e]]
                l = float(np.mean(system.rest[system.rod_edges[r][0]: system.rod_edges[r][0] + system.rod_edges[r][1]]))
                sliding.append({"connection": cid, "member": model.member_ids[r],
                                "s": float(u * l), "bounds": [float(ends["lo"][e] * l), float(ends["hi"][e] * l)]})
    design_ref = {"path": str(design_path) if design_path else None, "sha256": None}
    if design_path and Path(design_path).is_file():
        design_ref["sha256"] = hashlib.sha256(Path(design_path).read_bytes()).hexdigest()
    return {
        "schema": "egg.sim/1", "version": __version__, "design": design_ref,
        "converged": out.converged, "continuation_complete": out.continuation_complete,
        "iterations": out.iterations, "energy": float(res.energy),
        "energy_parts": {k: float(v) for k, v in res.parts.items()},
        "residual_force": float(res.residual), "tolerance": float(res.tolerance),
        "status": _status(out),
        "stages": out.stages, "seconds": out.seconds,
        "settings": {**model.settings, "gravity": system.gravity.tolist(),
                     "penalties": {"connection_stiffness": model.structure.connection_stiffness,
                                   "support_stiffness": model.structure.support_stiffness}},
        "nodes": nodes, "centerlines": centerlines, "deviation": dev, "deviation_midsurface": dev_mid,
        "stress": stress,
        "breaking": [s["member"] for s in stress if s["breaks"]], "sliding": sliding,
    }
