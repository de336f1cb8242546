"""A project folder's documents, read through their contracts (egg/contracts) for the viewer.

Where they are looked for, relative to the folder (:data:`PLACES`; the first that exists wins):

- design: ``design.json``, then ``*/design.json`` (required);
- simulation: ``sim.json``, ``sim/sim.json``, then ``*/sim.json``, ``**/sim.json``;
- fabrication: ``fab/job.json``, ``job.json``, then ``*/job.json``, ``**/job.json``;
- deployment check: ``report.json``, ``report/report.json``, ``deploy/report.json``, then
  ``*/report.json``, ``**/report.json``.

A document at one of the exact places that cannot be read is bad input (one line, exit 2); a
file found by a glob that is not such a document is passed over with a note; a document that is
not there leaves its layer out. The surface mesh is reloaded from the file design.json records
(:func:`egg.sim.model.design_surface`); when it cannot be found, the page has no surface layer
and says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..contracts import design as design_contract
from ..contracts import fabjob as fab_contract
from ..contracts import modules as modules_contract
from ..contracts import report as report_contract
from ..contracts import sim as sim_contract
from ..errors import EggError, EggFileError, EggValueError

#: where each document is looked for: exact places first (a document there that cannot be read
#: is bad input), then globs (a file there that is not such a document is passed over, with a note)
PLACES = {
    "design": (("design.json",), ("*/design.json",)),
    "sim": (("sim.json", "sim/sim.json"), ("*/sim.json", "**/sim.json")),
    "fab": (("fab/job.json", "job.json"), ("*/job.json", "**/job.json")),
    "report": (("report.json", "report/report.json", "deploy/report.json"), ("*/report.json", "**/report.json")),
}


def read_designs(path: Path) -> tuple[design_contract.Design, ...]:
    """The design(s) of a design file: one ``egg.design/1``, or the modules of an
    ``egg.modules/1`` (what ``egg layout --split`` writes), each read from its own module file
    beside it where that is there (so that the documents made from it match its sha256)."""
    try:
        return (design_contract.read(path),)
    except EggValueError as exc:
        try:
            doc = modules_contract.read(path)
        except EggError:
            raise exc from None
    beside = [Path(path).parent / name for name in doc.module_files]
    return tuple(design_contract.read(f) if f.is_file() else d for f, d in zip(beside, doc.modules))


READERS = {"design": read_designs, "sim": sim_contract.read, "fab": fab_contract.read,
           "report": report_contract.read}


@dataclass(frozen=True)
class Project:
    """The documents of one folder: ``designs`` (one Design, or the modules of a split patch), ``surface`` (vertices (n, 3) m, faces
    (k, 3)) or None, ``sim``, ``fab``, ``report`` or None each; ``paths`` kind -> file read;
    ``notes`` what the page should say (a missing mesh, a document made from another design)."""

    folder: Path
    designs: tuple[design_contract.Design, ...]
    surface: tuple[np.ndarray, np.ndarray] | None
    sim: sim_contract.Sim | None
    fab: fab_contract.FabJob | None
    report: report_contract.Report | None
    paths: dict
    notes: tuple[str, ...]


def find_document(folder: Path, kind: str, notes: list):
    """(document, path) of ``kind`` in ``folder`` (see :data:`PLACES`), or (None, None)."""
    exact, globs = PLACES[kind]
    for place in exact:
        if (folder / place).is_file():
            return READERS[kind](folder / place), folder / place
    seen = set()
    for place in globs:
        for path in sorted(folder.glob(place)):
            if not path.is_file() or path in seen:
                continue
            seen.add(path)
            try:
                return READERS[kind](path), path
            except EggError as exc:  # a file of that name that is not this document
                notes.append(f"{path.relative_to(folder)} passed over: {str(exc).split(': ', 1)[-1]}")
    return None, None


def load_project(folder: str | Path) -> Project:
    """Read every document of ``folder`` that is there (see the module's docstring). ``folder``
    may also be a design file: its folder is the project's then."""
    folder = Path(folder)
    notes: list[str] = []
    if folder.is_file():
        design_path, folder = folder, folder.parent
        designs = read_designs(design_path)
    elif folder.is_dir():
        designs, design_path = find_document(folder, "design", notes)
        if designs is None:
            raise EggFileError(f"{folder}: there is no design.json; run `egg layout` into it or give another folder")
    else:
        raise EggFileError(f"{folder}: no such folder; give the folder that holds design.json (e.g. a demo's --out)")
    paths, docs = {"design": design_path}, {}
    for kind in ("sim", "fab", "report"):
        docs[kind], path = find_document(folder, kind, notes)
        if path is None:
            continue  # the page lists the layer as missing
        paths[kind] = path
        ref = getattr(docs[kind], "design", None)
        known = {d.source.sha256 for d in designs if d.source is not None}
        if ref is not None and ref.sha256 and known and ref.sha256 not in known:
            notes.append(f"{path.relative_to(folder)} was made from another design.json (sha256 differs)")
    sim, fab, report = docs["sim"], docs["fab"], docs["report"]
    try:
        from ..sim.model import design_surface

        surface = design_surface(designs[0])
    except EggError as exc:
        surface = None
        notes.append(f"no surface layer: {exc}")
    return Project(folder, designs, surface, sim, fab, report, paths, tuple(notes))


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
