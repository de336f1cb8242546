"""What the deployed grid should look like: target nodes, normals, supports and neighbours.

The target is either the simulated deployed nodes of sim.json (egg.sim/1, ``nodes``) or, without
a simulation, the design surface points of design.json (egg.design/1, ``connections[].point``).
Normals come from the sim node (``normal``, the screw axis) or else from the design connection.
Neighbours are consecutive connections along a member (``members[].connections``), which is
what "neighbouring nodes" means to a crew walking along a lamella.

Every document is read through its contract: :func:`egg.contracts.design.read`,
:func:`egg.contracts.tags.read` and, for sim.json, :func:`read_sim_nodes` below.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egg.contracts import design as design_contract
from egg.contracts import tags as tags_contract
from egg.contracts.audit import Audit
from egg.contracts.design import Design
from egg.contracts.document import FileRef, load
from egg.errors import EggValueError

SIM_SCHEMA = "egg.sim/1"
SIM_FIX = "simulate this design again with `egg simulate`"


@dataclass(frozen=True)
class SimNode:
    """A simulated deployed node: ``point`` (3,) m and the unit ``normal`` (screw axis) or None."""

    connection: int
    point: np.ndarray
    normal: np.ndarray | None = None


# switch to egg.contracts.sim.read once it lands
def read_sim_nodes(path: str | Path) -> tuple[dict[int, SimNode], FileRef]:
    """The ``nodes`` of sim.json (``connection``, ``point`` m, optional ``normal``), checked with
    every problem reported at once, and the file's reference. An adapter until the simulation
    stage's contract module ``egg.contracts.sim`` lands."""
    doc, ref = load(path, SIM_SCHEMA, SIM_FIX)
    a = Audit(str(path), SIM_FIX)
    out: dict[int, SimNode] = {}
    for i, n in enumerate(a.listing(doc.get("nodes"), "nodes")):
        n = a.mapping(n, f"nodes[{i}]")
        normal = n.get("normal")
        node = SimNode(a.integer(n.get("connection"), f"nodes[{i}].connection"),
                       a.array(n.get("point"), (3,), f"nodes[{i}].point"),
                       None if normal is None else a.array(normal, (3,), f"nodes[{i}].normal"))
        out[node.connection] = node
    a.require(bool(out), "has no nodes")
    a.raise_if_any()
    return out, ref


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


def target_from_design(design: Design, sim: dict[int, SimNode] | None = None,
                       tag_map: dict[int, int] | None = None) -> Target:
    """Build the :class:`Target` from a design, optional simulated nodes (connection id ->
    :class:`SimNode`) and an optional tag map (connection id -> tag id; default: the same id)."""
    conns = design.connections
    if not conns:
        raise EggValueError("the design has no connections; regenerate it with `egg layout`")
    ids = np.array([c.id for c in conns])
    points = np.array([c.point for c in conns], float)
    normals = np.array([c.normal if c.normal is not None else (0.0, 0.0, 1.0) for c in conns], float)
    if sim is not None:
        missing = [int(c) for c in ids if int(c) not in sim]
        if missing:
            raise EggValueError(f"sim.json has no nodes for connections {missing[:8]}; simulate this design again")
        points = np.array([sim[int(c)].point for c in ids], float)
        normals = np.array([sim[int(c)].normal if sim[int(c)].normal is not None else normals[k]
                            for k, c in enumerate(ids)], float)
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
                  float(design.lamella.thickness), design.source)


def load_target(design_path: str | Path, sim_path: str | Path | None = None,
                tag_map_path: str | Path | None = None) -> Target:
    """Read design.json (+ sim.json, + the tag id map written by `egg deploy tags`)."""
    design = design_contract.read(design_path)
    sim, sim_ref = read_sim_nodes(sim_path) if sim_path else (None, None)
    tag_map = tags_contract.read(tag_map_path).tags if tag_map_path else None
    target = target_from_design(design, sim, tag_map)
    target.target_ref = sim_ref or target.design_ref
    return target
