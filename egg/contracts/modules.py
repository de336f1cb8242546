"""A patch split into modules (``egg.modules/1``), as ``egg layout --split/--module-grid``
writes it (docs/layout.md; SCF 2020, Section 3.1).

Geometry in metres. Every module is a full :class:`~egg.contracts.design.Design`; it is also
written on its own as ``module_files[k]`` (beside this document) for the later stages. The
module corners form a grid ``module_grid.nodes[i][j]`` (i along side 0, j along side 3; module
k = j * A + i). Neighbours share their common boundary lamella (``shared_lamellas``) and the
supports on it (``shared_supports``). :func:`read` checks the whole document, the module designs
included, and reports every problem in one line; :func:`write` writes it atomically.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import EggValueError
from ..files import write_json
from . import design as design_contract
from .audit import Audit
from .check import Region, region_from_dict
from .design import Design, SurfaceRecord
from .document import TOOLKIT, FileRef, load, rounded

SCHEMA = "egg.modules/1"
FIX = "regenerate it with `egg layout --split` or `--module-grid`"
REQUIRED = ("schema", "units", "surface", "corners", "splits", "module_grid", "module_files", "modules",
            "shared_lamellas", "shared_supports", "coverage", "warnings")


@dataclass(frozen=True)
class Split:
    """A module boundary: the shortest geodesic from ``start`` (3,) m (the contract's ``"from"``)
    to ``end`` (3,) m (``"to"``), across the patch ``sides`` (0 and 2, or 3 and 1)."""

    start: np.ndarray
    end: np.ndarray
    sides: tuple[int, int]

    def to_dict(self) -> dict:
        return {"from": rounded(self.start), "to": rounded(self.end), "sides": list(self.sides)}


@dataclass(frozen=True)
class SharedLamella:
    """The common boundary member of ``modules`` (a, b): its ids ``members`` (in a, in b), the
    pairs of connection ids on it, and the largest distance ``max_offset`` (m) between them."""

    modules: tuple[int, int]
    members: tuple[int, int]
    connections: tuple[tuple[int, int], ...]
    max_offset: float

    def to_dict(self) -> dict:
        return {"modules": list(self.modules), "members": list(self.members),
                "connections": [list(p) for p in self.connections], "max_offset": self.max_offset}


@dataclass(frozen=True)
class SharedSupport:
    """A support of ``modules`` (a, b) at the same place: their ``connections`` ids and ``point`` (3,) m."""

    modules: tuple[int, int]
    connections: tuple[int, int]
    point: np.ndarray

    def to_dict(self) -> dict:
        return {"modules": list(self.modules), "connections": list(self.connections), "point": rounded(self.point)}


@dataclass(frozen=True)
class CoverageSummary:
    """Coverage of one patch: ``uncovered_share`` (0..1 of its area), the uncovered ``regions``
    and how many pairs of boundary points have two near-equal shortest geodesics."""

    uncovered_share: float
    regions: tuple[Region, ...]
    double_paths: int

    def to_dict(self) -> dict:
        return {"uncovered_share": self.uncovered_share, "regions": [r.to_dict() for r in self.regions],
                "double_paths": self.double_paths}


@dataclass(frozen=True)
class Modules:
    """An ``egg.modules/1`` document. ``corners`` (4, 3) m of the whole patch; ``grid_shape`` (A, B)
    modules along side 0 and side 3 and ``nodes`` (A + 1, B + 1, 3) m their corners;
    ``modules`` the module designs, written as ``module_files`` (names beside this document);
    ``coverage_single`` of the whole patch and ``coverage_modules`` per module."""

    surface: SurfaceRecord
    corners: np.ndarray
    splits: tuple[Split, ...]
    grid_shape: tuple[int, int]
    nodes: np.ndarray
    module_files: tuple[str, ...]
    modules: tuple[Design, ...]
    shared_lamellas: tuple[SharedLamella, ...]
    shared_supports: tuple[SharedSupport, ...]
    coverage_single: CoverageSummary
    coverage_modules: tuple[CoverageSummary, ...]
    warnings: tuple[str, ...] = ()
    toolkit: str = TOOLKIT
    extra: dict = field(default_factory=dict)
    #: where it was read from (None for a document made in memory)
    source: FileRef | None = None

    def to_dict(self) -> dict:
        doc = {
            "schema": SCHEMA, "toolkit": self.toolkit, "units": "m",
            "surface": self.surface.to_dict(),
            "corners": rounded(self.corners),
            "splits": [s.to_dict() for s in self.splits],
            "module_grid": {"shape": list(self.grid_shape), "nodes": rounded(self.nodes)},
            "module_files": list(self.module_files),
            "modules": [m.to_dict() for m in self.modules],
            "shared_lamellas": [s.to_dict() for s in self.shared_lamellas],
            "shared_supports": [s.to_dict() for s in self.shared_supports],
            "coverage": {"single_patch": self.coverage_single.to_dict(),
                         "modules": [c.to_dict() for c in self.coverage_modules]},
            "warnings": list(self.warnings),
        }
        return {**doc, **self.extra}


def read(path: str | Path) -> Modules:
    """Read and check an ``egg.modules/1`` document; every problem (of the module designs too) is
    reported at once in one line."""
    doc, ref = load(path, SCHEMA, FIX)
    return from_dict(doc, str(path), ref)


def write(path: str | Path, doc: Modules, module_designs: bool = True) -> Path:
    """Write ``doc`` atomically to ``path``; with ``module_designs`` also every module design to
    its ``module_files`` name beside it (each atomically, the modules first)."""
    path = Path(path)
    if module_designs:
        for name, module in zip(doc.module_files, doc.modules):
            design_contract.write(path.parent / name, module)
    return write_json(path, doc.to_dict())


def from_dict(doc: dict, where: str = "modules.json", source: FileRef | None = None) -> Modules:
    """Check a modules dict (as JSON gives it) and make a :class:`Modules`."""
    a = Audit(where, FIX)
    a.require_fields(doc, REQUIRED)
    a.require(doc.get("units") == "m", f"units is {doc.get('units')!r}; the modules document is in metres")
    designs = []
    listed = a.listing(doc["modules"], "modules")
    for k, m in enumerate(listed):
        try:
            designs.append(design_contract.from_dict(a.mapping(m, f"modules[{k}]"), f"modules[{k}]"))
        except EggValueError as exc:  # its problems, in its own words, without its fix
            a.add(str(exc).split(f"; {design_contract.FIX}")[0])
    grid = a.mapping(doc["module_grid"], "module_grid")
    shape = a.listing(grid.get("shape", []), "module_grid.shape")
    shape = (a.integer(shape[0], "module_grid.shape[0]"), a.integer(shape[1], "module_grid.shape[1]")) \
        if len(shape) == 2 else (a.add("module_grid.shape must be [A, B]") or (0, 0))
    nodes = a.array(grid.get("nodes"), (shape[0] + 1, shape[1] + 1, 3) if min(shape) > 0 else (-1, -1, 3),
                    "module_grid.nodes")
    files = tuple(a.text(f, f"module_files[{k}]") for k, f in enumerate(a.listing(doc["module_files"],
                                                                                   "module_files")))
    a.require(len(files) == len(listed), f"{len(files)} module_files for {len(listed)} modules")
    a.require(len(listed) == shape[0] * shape[1], f"{len(listed)} modules in a grid of {shape[0]} x {shape[1]}")
    for k, name in enumerate(files):
        a.require(bool(name) and Path(name).name == name and not name.startswith("."),
                  f"module_files[{k}] = {name!r} is not a plain file name")
    cov = a.mapping(doc["coverage"], "coverage")
    out = Modules(
        surface=SurfaceRecord.from_dict(doc["surface"], a),
        corners=a.array(doc["corners"], (4, 3), "corners"),
        splits=tuple(_split(s, f"splits[{k}]", a) for k, s in enumerate(a.listing(doc["splits"], "splits"))),
        grid_shape=shape, nodes=nodes, module_files=files, modules=tuple(designs),
        shared_lamellas=tuple(_shared_lamella(s, f"shared_lamellas[{k}]", a, len(listed))
                              for k, s in enumerate(a.listing(doc["shared_lamellas"], "shared_lamellas"))),
        shared_supports=tuple(_shared_support(s, f"shared_supports[{k}]", a)
                              for k, s in enumerate(a.listing(doc["shared_supports"], "shared_supports"))),
        coverage_single=_coverage(cov.get("single_patch"), "coverage.single_patch", a),
        coverage_modules=tuple(_coverage(c, f"coverage.modules[{k}]", a)
                               for k, c in enumerate(a.listing(cov.get("modules", []), "coverage.modules"))),
        warnings=tuple(str(w) for w in a.listing(doc["warnings"], "warnings")),
        toolkit=str(doc.get("toolkit", "")),
        extra={k: v for k, v in doc.items() if k not in REQUIRED + ("toolkit",)},
        source=source)
    a.raise_if_any()
    return out


def _pair(value, name: str, a: Audit) -> tuple[int, int]:
    items = a.listing(value, name)
    if len(items) != 2:
        a.add(f"{name} must be a pair")
        return (-1, -1)
    return (a.integer(items[0], f"{name}[0]"), a.integer(items[1], f"{name}[1]"))


def _split(value, name: str, a: Audit) -> Split:
    s = a.mapping(value, name)
    return Split(a.array(s.get("from"), (3,), f"{name}.from"), a.array(s.get("to"), (3,), f"{name}.to"),
                 _pair(s.get("sides"), f"{name}.sides", a))


def _shared_lamella(value, name: str, a: Audit, count: int) -> SharedLamella:
    s = a.mapping(value, name)
    modules = _pair(s.get("modules"), f"{name}.modules", a)
    a.require(all(0 <= m < count for m in modules), f"{name}.modules {list(modules)} names a module that does not exist")
    return SharedLamella(modules, _pair(s.get("members"), f"{name}.members", a),
                         tuple(_pair(p, f"{name}.connections[{k}]", a)
                               for k, p in enumerate(a.listing(s.get("connections"), f"{name}.connections"))),
                         a.number(s.get("max_offset"), f"{name}.max_offset", nonnegative=True))


def _shared_support(value, name: str, a: Audit) -> SharedSupport:
    s = a.mapping(value, name)
    return SharedSupport(_pair(s.get("modules"), f"{name}.modules", a),
                         _pair(s.get("connections"), f"{name}.connections", a),
                         a.array(s.get("point"), (3,), f"{name}.point"))


def _coverage(value, name: str, a: Audit) -> CoverageSummary:
    c = a.mapping(value, name)
    return CoverageSummary(a.number(c.get("uncovered_share"), f"{name}.uncovered_share", nonnegative=True),
                           tuple(region_from_dict(r, f"{name}.regions[{k}]", a)
                                 for k, r in enumerate(a.listing(c.get("regions", []), f"{name}.regions"))),
                           a.integer(c.get("double_paths"), f"{name}.double_paths", default=0))

