"""The simulation pipeline: design -> model -> continuation -> equilibrium -> sim.json.

Continuation (TOG 2020, Section 5, "brings the flat grid to the anchored state"):

1. ``init="surface"`` starts every lamella on its geodesic of the design surface and solves the
   anchored grid without gravity; ``init="flat"`` deploys the planar (flat) layout along the
   paper's path (:mod:`egg.sim.flat`): pre-bent, two diagonal corners anchored and pulled apart
   to their design position, then the grid fixed on its supports, each stage an equilibrium
   (first tried in ``flat_steps`` steps, default 1). ``init="auto"`` (default) deploys from flat when the
   pseudo-friction mu is above :data:`FLAT_ABOVE_MU` (the paper's 0.1) and the design has at
   least 3 supports, and starts on the surface otherwise: at mu <= 0.1 both starts reach the
   same state (measured on the pavilion: 1e-5 mm apart at mu = 0 and 0.1), above it the
   state depends on the path (21 mm apart at mu = 1) and the deployment is the physical one.
   sim.json records the start used (``settings.init``) and every stage of the path (``stages``).
2. Gravity is then applied in load steps 0 -> 1; a step that fails is halved (down to 1/64),
   each step starting from the last equilibrium.

The outcome says honestly whether every stage converged (residual force and iterations).
:func:`run_simulate` is ``egg simulate`` as a library call.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..contracts import design as design_contract
from ..contracts.design import Design
from ..contracts.sim import SCHEMA, Sim
from ..errors import EggValueError
from ..outputs import check_output
from ..progress import report
from ..tolerances import tol
from .document import sim_document, stage_of
from .model import GridModel, check_settings, from_design
from .solver import Result, SolverOptions, solve

INITS = ("auto", "surface", "flat")
#: above this pseudo-friction mu the default start (``init="auto"``) is the deployment from flat
FLAT_ABOVE_MU = 0.1


def start_of(init: str, mu: float, design: Design) -> str:
    """The start a simulation uses: ``init`` itself, or for "auto" "flat" when mu is above
    :data:`FLAT_ABOVE_MU` and the design has at least 3 supports (to place the flat grid),
    else "surface"."""
    if init not in INITS:
        raise EggValueError(f"init {init!r} is not one of {', '.join(INITS)}; use --init auto")
    if init != "auto":
        return init
    return "flat" if mu > FLAT_ABOVE_MU and len(design.supports) >= 3 else "surface"


@dataclass
class Outcome:
    """A simulation as run: the model, its compiled system, the final solver result, the
    continuation ``stages`` (:class:`egg.contracts.sim.Stage`), the wall time in seconds and
    the start used ("surface" or "flat", see :func:`start_of`, or "warm": an earlier state)."""

    model: GridModel
    system: object
    result: Result
    stages: list = field(default_factory=list)
    seconds: float = 0.0
    init: str = "surface"

    @property
    def converged(self) -> bool:
        """The final state is an equilibrium of the full problem (the last stage converged)."""
        return bool(self.stages) and self.stages[-1].converged and self.stages[-1].load == (
            1.0 if np.any(self.system.gravity) else 0.0)

    @property
    def continuation_complete(self) -> bool:
        """Every continuation stage converged (the path was followed all the way)."""
        return all(s.converged for s in self.stages)

    @property
    def iterations(self) -> int:
        return int(sum(s.iterations for s in self.stages))


def equilibrium(system, options=SolverOptions(), gravity: bool = True, progress=None,
                z0=None, frames=None, stages=None, warm: bool = False) -> tuple[Result, list]:
    """Solve without gravity, then ramp gravity in adaptive load steps. Returns (result, stages).
    ``warm``: z0 is an equilibrium of a similar model; with gravity it is first solved at full
    load directly (one stage when that converges)."""
    stages = [] if stages is None else stages
    if warm and gravity and np.any(system.gravity):
        res = solve(system, z0=z0, frames=frames, options=options, load=1.0)
        if res.converged:
            stages.append(stage_of("gravity, from the warm start", res, 1.0))
            return res, stages
    res = solve(system, z0=z0, frames=frames, options=options, load=0.0)
    stages.append(stage_of("anchored, no gravity", res, 0.0))
    report(progress, "simulate: equilibrium", 1, 3 if gravity else 1)
    if not gravity or not np.any(system.gravity) or not res.converged:
        return res, stages
    load, step = 0.0, 1.0
    last = res
    path = replace(options, gtol=max(options.gtol, tol.sim_path_force_rel))  # below full load
    while load < 1.0 - tol.sim_continuation_done:
        target = min(1.0, load + step)
        final = target >= 1.0 - tol.sim_continuation_done
        trial = solve(system, z0=last.z, frames=last.frames, options=options if final else path, load=target)
        if trial.converged:
            stages.append(stage_of("gravity", trial, target))
            last, load = trial, target
            step = min(2 * step, 1.0)
            report(progress, "simulate: equilibrium", 2, 3)
        else:
            step /= 2
            if step < 1.0 / 64:
                stages.append(stage_of("gravity", trial, target))
                return trial, stages
    report(progress, "simulate: equilibrium", 3, 3)
    return last, stages


def simulate(design: Design, scale: float = 1.0, gravity: bool = False, material: str | None = None,
             friction="paper", points: int = 50, options: SolverOptions = SolverOptions(),
             init: str = "auto", flat_steps: int = 1, progress=None,
             surface: tuple[np.ndarray, np.ndarray] | None = None, model: GridModel | None = None,
             initial: Result | None = None) -> Outcome:
    """Simulate the deployed grid of ``design`` and return the outcome (see the module doc).
    ``model``: the design's :func:`~egg.sim.model.from_design` with these settings, if built.
    ``initial``: a warm start, the :class:`~egg.sim.solver.Result` of an earlier simulation of a
    model with the same DOFs (``outcome.result``; same members, vertex counts, connections and
    notches, e.g. a slightly changed design): its state and reference frames replace the start
    (``init`` is then ignored and recorded as "warm"), and the anchored solve and gravity ramp
    run from there."""
    start_of(init, 0.0, design)
    t0 = time.perf_counter()
    report(progress, "simulate: model", 0, 1)
    if model is None:
        model = from_design(design, scale=scale, gravity=gravity, material=material,
                            friction=friction, points=points, surface=surface)
    init = start_of(init, model.friction_mu, design)
    system = model.structure.build()
    report(progress, "simulate: model", 1, 1)
    stages: list = []
    z0 = frames = None
    if initial is not None:
        if np.shape(initial.z) != (system.ndof,):
            raise EggValueError(f"the warm start has {np.size(initial.z)} DOFs, this model {system.ndof}; start "
                                "without initial= (the designs differ in members, points or notches)")
        z0, frames, init = initial.z, initial.frames, "warm"
    elif init == "flat":
        from .flat import flat_continuation

        z0, frames = flat_continuation(model, system, options, flat_steps, stages, progress)
    res, stages = equilibrium(system, options, gravity, progress, z0=z0, frames=frames, stages=stages,
                              warm=initial is not None)
    return Outcome(model, system, res, stages, time.perf_counter() - t0, init)


def as_design(design: str | Path | Design) -> Design:
    """A :class:`Design`, read through the contract when given a path."""
    return design if isinstance(design, Design) else design_contract.read(design)


def inputs_of(design: Design) -> list[str]:
    """The files a run reads (design.json and its surface mesh): never replaced by its outputs."""
    return [p for p in ((design.source.path if design.source else None), design.surface.path) if p]


def relative_to_document(path: str | Path, document: str | Path | None) -> str:
    """``path`` relative to the folder of ``document`` when it lies inside it, else as given."""
    path = Path(path)
    if document is None or str(document) == "-":
        return str(path)
    base = Path(document).parent.resolve()
    full = path.resolve()
    return str(full.relative_to(base)) if full.is_relative_to(base) else str(path)


def run_simulate(design: str | Path | Design, *, gravity: bool = False, scale: float = 1.0,
                 material: str | None = None, friction: str | float = "paper", points: int = 50,
                 init: str = "auto", max_iter: int = 300, out: str | Path | None = None,
                 pictures: str | Path | None = None, force: bool = False, progress=None) -> Sim:
    """``egg simulate``: the static equilibrium of the deployed grid of ``design``.

    ``design``: design.json (a path) or a :class:`~egg.contracts.design.Design`. ``gravity``:
    self-weight along -z (9.80665 m/s^2); ``scale``: the factor f of geometry and cross-section
    (0 < f <= 100); ``material``: an id of egg/data/materials.toml (None: the design's);
    ``friction``: pseudo-friction mu (0..10) or a preset name (see
    :data:`egg.sim.sliding.FRICTION_PRESETS`); ``points``: vertices on the longest member
    (6..2000); ``init``: "auto", "surface" or "flat" (see :func:`start_of`); ``max_iter``: Newton
    iterations per stage.

    ``out``: sim.json to write (None: nothing written; ``-``: standard output; an existing file
    must be an egg.sim/1 document unless ``force``). ``pictures``: a folder for deviation.png and
    stress.png (None: none), owned through :class:`egg.outputs.OutputFolder` (``force`` writes
    beside files it did not write); when it is sim.json's folder, sim.json is one of its files.
    Returns the :class:`~egg.contracts.sim.Sim` (SI units), also when the solver did not converge
    (``converged`` False, ``status`` says why). Bad input raises a one-line
    :class:`~egg.errors.EggError` before any work, and nothing is written.
    """
    from contextlib import nullcontext

    from ..contracts.sim import write
    from ..outputs import OutputFolder, write_output_json

    check_settings(scale, points, friction, material, max_iter)
    d = as_design(design)
    start_of(init, 0.0, d)
    if out is not None:
        check_output(out, SCHEMA, force)
    t0 = time.perf_counter()
    model = from_design(d, scale=scale, gravity=gravity, material=material, friction=friction, points=points)
    folder = (OutputFolder(pictures, command="egg simulate", inputs=inputs_of(d), force=force)
              if pictures is not None else nullcontext())
    with folder:
        outcome = simulate(d, scale=scale, gravity=gravity, material=material, friction=friction, points=points,
                           options=SolverOptions(max_iter=max_iter), init=init, progress=progress, model=model)
        outcome.seconds = time.perf_counter() - t0
        sim = sim_document(outcome, d.source, init=outcome.init, max_iter=max_iter)
        inside = out is not None and pictures is not None and Path(out).parent.resolve() == Path(pictures).resolve()
        if pictures is not None:
            from .pictures import simulation_pictures

            files = simulation_pictures(outcome, sim, folder.path)
            sim = sim.with_pictures({k: relative_to_document(v, out) for k, v in files.items()})
        if inside:
            write(folder.path(Path(out).name), sim)
        elif out is not None:
            write_output_json(out, sim.to_dict(), force=force)
    return sim


def demo_step(out_dir: Path, design_path: Path, progress=None) -> dict:
    """The simulation step of ``egg demo`` (called with the demo folder and its design.json).

    Writes ``sim/sim.json`` (with gravity), ``sim/deviation.png`` and ``sim/stress.png`` under
    ``out_dir`` (a thin call of :func:`egg.sim.run_simulate`) and returns, for the HTML summary,
    ``{"sim.json": path, "figures": {label: value}, "pictures": [paths]}`` with paths relative
    to ``out_dir``.
    """
    folder = Path(out_dir) / "sim"
    sim = run_simulate(design_path, gravity=True, out=folder / "sim.json", pictures=folder, progress=progress)
    d = sim.deviation
    return {
        "sim.json": "sim/sim.json",
        "figures": {
            "converged": sim.converged if sim.converged else f"NO: {sim.status}",
            "Newton iterations": sim.iterations,
            "residual force (N)": f"{sim.residual_force:.2e} (tolerance {sim.tolerance:.2e})",
            "simulation time (s)": round(sim.seconds, 2),
            "mean / max deviation (mm)": f"{1e3 * d.mean:.2f} / {1e3 * d.max:.2f}",
            "NRMSE (mm)": round(1e3 * d.nrmse, 3),
            "peak bending stress (MPa)": round(sim.peak_stress / 1e6, 1),
            "material strength (MPa)": round(sim.stress[0].strength / 1e6, 1) if sim.stress else None,
            "breaking lamellas": ", ".join(map(str, sim.breaking)) or "none",
        },
        "pictures": [f"sim/{Path(v).name}" for v in sim.pictures.values()],
    }
