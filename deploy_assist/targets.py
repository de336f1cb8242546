"""What the deployed grid should look like: target nodes, normals, supports and neighbours.

The target is either the simulated deployed nodes of sim.json (egg.sim/1, ``nodes``) or, without
a simulation, the design surface points of design.json (egg.design/1, ``connections[].point``).
Normals come from the sim node (``normal``, the screw axis) or else from the design connection.
Neighbours are consecutive connections along a member (``members[].connections``), which is
what "neighbouring nodes" means to a crew walking along a lamella.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egg.errors import EggValueError
from egg.files import read_json


@dataclass
class Target:
    """Target nodes. ``ids`` (n,) connection ids; ``points``/``normals`` (n, 3) metres/unit;
    ``supports`` connection ids; ``neighbours`` id -> set of ids; ``tag_of`` id -> tag id."""

    ids: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    supports: list[int]
    neighbours: dict[int, set[int]]
    tag_of: dict[int, int]
    thickness: float = 0.0
    design_ref: dict = field(default_factory=dict)
    target_ref: dict = field(default_factory=dict)

    def index(self) -> dict[int, int]:
        return {int(c): k for k, c in enumerate(self.ids)}

    @property
    def node_of_tag(self) -> dict[int, int]:
        return {t: c for c, t in self.tag_of.items()}


def file_ref(path: str | Path | None) -> dict | None:
    """``{"path", "sha256"}`` of a file (None for no file)."""
    if path is None:
        return None
    data = Path(path).read_bytes()
    return {"path": str(path), "sha256": hashlib.sha256(data).hexdigest()}


def target_from_design(design: dict, sim: dict | None = None, tag_map: dict[int, int] | None = None) -> Target:
    """Build the :class:`Target` from a design dict and an optional sim dict."""
    if design.get("schema", "").split("/")[0] != "egg.design":
        raise EggValueError("the design is not an egg.design document; pass the design.json written by `egg layout`")
    conns = design.get("connections") or []
    if not conns:
        raise EggValueError("the design has no connections; regenerate it with `egg layout`")
    ids = np.array([int(c["id"]) for c in conns])
    points = np.array([c["point"] for c in conns], float)
    normals = np.array([c.get("normal", [0.0, 0.0, 1.0]) for c in conns], float)
    if sim is not None:
        if sim.get("schema", "").split("/")[0] != "egg.sim":
            raise EggValueError("the target is not an egg.sim document; pass the sim.json written by `egg simulate`")
        by_id = {int(n["connection"]): n for n in sim.get("nodes", [])}
        missing = [int(c) for c in ids if int(c) not in by_id]
        if missing:
            raise EggValueError(f"sim.json has no nodes for connections {missing[:8]}; simulate this design again")
        points = np.array([by_id[int(c)]["point"] for c in ids], float)
        normals = np.array([by_id[int(c)].get("normal", normals[k]) for k, c in enumerate(ids)], float)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    neighbours: dict[int, set[int]] = {int(c): set() for c in ids}
    for m in design.get("members", []):
        seq = [int(c) for c in m.get("connections", [])]
        for u, v in zip(seq[:-1], seq[1:]):
            if u in neighbours and v in neighbours:
                neighbours[u].add(v)
                neighbours[v].add(u)
    supports = [int(s["connection"]) for s in design.get("supports", [])]
    tag_of = {int(c): int(c) for c in ids}
    if tag_map:
        tag_of.update({int(k): int(v) for k, v in tag_map.items()})
    thickness = float(design.get("lamella", {}).get("thickness", 0.0))
    return Target(ids, points, normals, supports, neighbours, tag_of, thickness)


def load_target(design_path, sim_path=None, tag_map_path=None) -> Target:
    """Read design.json (+ sim.json, + the tag id map written by `egg deploy tags`)."""
    design = read_json(design_path)
    sim = read_json(sim_path) if sim_path else None
    tag_map = None
    if tag_map_path:
        doc = read_json(tag_map_path)
        tag_map = {int(k): int(v) for k, v in doc.get("tags", {}).items()}
    target = target_from_design(design, sim, tag_map)
    target.design_ref = file_ref(design_path)
    target.target_ref = file_ref(sim_path) if sim_path else target.design_ref
    return target
