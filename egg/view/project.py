"""A project folder's documents, read through their contracts (egg/contracts) for the viewer.

Where they are looked for (the first that exists wins), relative to the folder:

- design: ``design.json`` (required);
- simulation: ``sim.json``, ``sim/sim.json``, ``*/sim.json``;
- fabrication: ``fab/job.json``, ``job.json``, ``*/job.json`` (the first of schema egg.fab/1);
- deployment check: ``report.json``, ``report/report.json``, ``deploy/report.json``, ``*/report.json``.

A document that is there but cannot be read is bad input (one line, exit 2); one that is not
there leaves its layer out. The surface mesh is reloaded from the file design.json records
(:func:`egg.sim.model.design_surface`); when it cannot be found, the page has no surface layer
and says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..contracts import design as design_contract
from ..contracts import fabjob as fab_contract
from ..contracts import report as report_contract
from ..contracts import sim as sim_contract
from ..errors import EggError, EggFileError

SIM_PLACES = ("sim.json", "sim/sim.json", "*/sim.json")
FAB_PLACES = ("fab/job.json", "job.json", "*/job.json")
REPORT_PLACES = ("report.json", "report/report.json", "deploy/report.json", "*/report.json")


@dataclass(frozen=True)
class Project:
    """The documents of one folder: ``design`` (a Design), ``surface`` (vertices (n, 3) m, faces
    (k, 3)) or None, ``sim``, ``fab``, ``report`` or None each; ``paths`` kind -> file read;
    ``notes`` what the page should say (a missing mesh, a document made from another design)."""

    folder: Path
    design: design_contract.Design
    surface: tuple[np.ndarray, np.ndarray] | None
    sim: sim_contract.Sim | None
    fab: fab_contract.FabJob | None
    report: report_contract.Report | None
    paths: dict
    notes: tuple[str, ...]


def first(folder: Path, places, accept=lambda p: True) -> Path | None:
    """The first existing file of ``places`` (names or globs relative to ``folder``) that
    ``accept`` takes, in the order given (globs sorted)."""
    for place in places:
        for path in sorted(folder.glob(place)) if "*" in place else [folder / place]:
            if path.is_file() and accept(path):
                return path
    return None


def load_project(folder: str | Path) -> Project:
    """Read every document of ``folder`` that is there (see the module's docstring)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EggFileError(f"{folder}: no such folder; give the folder that holds design.json (e.g. a demo's --out)")
    design_path = folder / "design.json"
    if not design_path.is_file():
        raise EggFileError(f"{folder}: there is no design.json; run `egg layout` into it or give another folder")
    design = design_contract.read(design_path)
    paths, notes = {"design": design_path}, []
    sim_path = first(folder, SIM_PLACES)
    fab_path = first(folder, FAB_PLACES, fab_contract.is_fab_job)
    report_path = first(folder, REPORT_PLACES)
    sim = sim_contract.read(sim_path) if sim_path else None
    fab = fab_contract.read(fab_path) if fab_path else None
    report = report_contract.read(report_path) if report_path else None
    for kind, path, doc in (("sim", sim_path, sim), ("fab", fab_path, fab), ("report", report_path, report)):
        if path is None:
            notes.append(f"no {kind} document found")
            continue
        paths[kind] = path
        ref = getattr(doc, "design", None)
        if ref is not None and ref.sha256 and design.source is not None and ref.sha256 != design.source.sha256:
            notes.append(f"{path.relative_to(folder)} was made from another design.json (sha256 differs)")
    try:
        from ..sim.model import design_surface

        surface = design_surface(design)
    except EggError as exc:
        surface = None
        notes.append(f"no surface layer: {exc}")
    return Project(folder, design, surface, sim, fab, report, paths, tuple(notes))


def sim_distances(sim: sim_contract.Sim, surface: tuple[np.ndarray, np.ndarray] | None) -> dict:
    """Distances (m) of the simulated centreline points and nodes to the design surface scaled by
    the simulation's factor f (SCF 2020, Section 5): {"centerlines": {member: (n,)}, "nodes":
    {connection: float}}; empty without a surface."""
    if surface is None:
        return {}
    from ..sim.deviation import surface_distances

    verts, faces = surface[0] * sim.settings.scale, surface[1]
    mids = [mid for mid, pts in sim.centerlines.items() if len(pts)]
    chunks = [sim.centerlines[mid] for mid in mids] + [sim.node_points]
    dist = surface_distances(np.concatenate(chunks), verts, faces)
    ends = np.cumsum([len(c) for c in chunks])[:-1]
    parts = np.split(dist, ends)
    return {"centerlines": dict(zip(mids, parts[:-1])), "nodes": dict(zip(sim.node_ids.tolist(), parts[-1].tolist()))}
