"""What the deployed grid should look like: target nodes, normals, supports and neighbours.

The target is either the simulated deployed nodes of sim.json (egg.sim/1, ``nodes``) or, without
a simulation, the design surface points of design.json (egg.design/1, ``connections[].point``).
Normals come from the sim node (``normal``, the screw axis) or else from the design connection.
Neighbours are consecutive connections along a member (``members[].connections``), which is
what "neighbouring nodes" means to a crew walking along a lamella.

Every document is read through its contract: :func:`egg.contracts.design.read`,
:func:`egg.contracts.sim.read` and :func:`egg.contracts.tags.read`. A simulation at a scale
factor f is compared as it was simulated (its nodes and its scaled lamella thickness).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egg.contracts import design as design_contract
from egg.contracts import sim as sim_contract
from egg.contracts import tags as tags_contract
from egg.contracts.design import Design
from egg.contracts.document import FileRef
from egg.contracts.sim import Sim
from egg.errors import EggValueError


@dataclass
class Target:
    """Target nodes. ``ids`` (n,) connection ids; ``points``/``normals`` (n, 3) metres/unit;
    ``supports`` connection ids; ``neighbours`` id -> set of ids; ``tag_of`` id -> tag id;
    ``thickness`` the lamella thickness (m)."""

    ids: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    supports: list[int]
    neighbours: dict[int, set[int]]
    tag_of: dict[int, int]
    thickness: float = 0.0
    design_ref: FileRef | None = None
    target_ref: FileRef | None = None

    def index(self) -> dict[int, int]:
        return {int(c): k for k, c in enumerate(self.ids)}

    @property
    def node_of_tag(self) -> dict[int, int]:
        return {t: c for c, t in self.tag_of.items()}


def target_from_design(design: Design, sim: Sim | None = None, tag_map: dict[int, int] | None = None) -> Target:
    """Build the :class:`Target` from a design, an optional simulation of it (its nodes become
    the target points and normals) and an optional tag map (connection id -> tag id; default:
    the same id)."""
    conns = design.connections
    if not conns:
        raise EggValueError("the design has no connections; regenerate it with `egg layout`")
    ids = np.array([c.id for c in conns])
    points = np.array([c.point for c in conns], float)
    normals = np.array([c.normal if c.normal is not None else (0.0, 0.0, 1.0) for c in conns], float)
    thickness = float(design.lamella.thickness)
    if sim is not None:
        nodes = sim.node_by_connection
        missing = [int(c) for c in ids if int(c) not in nodes]
        if missing:
            raise EggValueError(f"sim.json has no nodes for connections {missing[:8]}; simulate this design again")
        points = np.array([nodes[int(c)].point for c in ids], float)
        normals = np.array([nodes[int(c)].normal for c in ids], float)
        thickness = float(sim.settings.thickness)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    neighbours: dict[int, set[int]] = {int(c): set() for c in ids}
    for m in design.members:
        for u, v in zip(m.connections[:-1], m.connections[1:]):
            if u in neighbours and v in neighbours:
                neighbours[u].add(v)
                neighbours[v].add(u)
    tag_of = {int(c): int(c) for c in ids}
    if tag_map:
        unknown = sorted(set(tag_map) - set(tag_of))
        if unknown:
            raise EggValueError(f"the tag map names connections {unknown[:8]} that the design does not have; "
                                "pass the tag map written for this design by `egg deploy tags`")
        tag_of.update(tag_map)
    return Target(ids, points, normals, [s.connection for s in design.supports], neighbours, tag_of,
                  thickness, design.source)


def load_target(design_path: str | Path, sim_path: str | Path | None = None,
                tag_map_path: str | Path | None = None) -> Target:
    """Read design.json (+ sim.json, + the tag id map written by `egg deploy tags`)."""
    design = design_contract.read(design_path)
    sim = sim_contract.read(sim_path) if sim_path else None
    tags = tags_contract.read(tag_map_path) if tag_map_path else None
    if tags is not None and tags.design is not None and design.source is not None \
            and tags.design.sha256 and design.source.sha256 and tags.design.sha256 != design.source.sha256:
        raise EggValueError(f"{tag_map_path}: this tag map was made for another design ({tags.design.path}); pass "
                            f"the tag map written for {design_path} by `egg deploy tags {design_path}`")
    target = target_from_design(design, sim, tags.tags if tags is not None else None)
    target.target_ref = sim.source if sim is not None else target.design_ref
    return target
