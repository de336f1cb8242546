"""sim.json (``egg.sim/1``): the simulated deployed grid, as ``egg simulate`` writes it and
``egg deploy check`` reads it for its target (docs/sim.md, docs/formats.md).

SI units throughout: lengths in metres, forces in newtons, energies in joules, stresses in
pascals, gravity in m/s^2. :func:`read` checks the whole document and reports every problem in
one line; :func:`write` writes it atomically. The simulator makes a :class:`Sim` with
:func:`egg.sim.run_simulate` (the real writer; on :func:`egg.contracts.design.cylinder_grid` it
takes about a second, which is what tests use).

For a deployment target, :attr:`Sim.node_ids`, :attr:`Sim.node_points` and
:attr:`Sim.node_normals` give the simulated connections as arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, FileRef, load

SCHEMA = "egg.sim/1"
FIX = "re-run `egg simulate` on the design"
#: the fields of the contract; other fields are kept in ``Sim.extra`` and written back
FIELDS = ("schema", "toolkit", "version", "design", "converged", "continuation_complete", "iterations",
          "energy", "energy_parts", "residual_force", "tolerance", "status", "stages", "seconds", "settings",
          "nodes", "centerlines", "deviation", "deviation_midsurface", "stress", "breaking", "sliding",
          "support_gap", "pictures")
REQUIRED = ("schema", "design", "converged", "iterations", "energy", "settings", "nodes", "centerlines",
            "deviation", "stress")


@dataclass(frozen=True)
class Node:
    """The simulated deployed position of a connection: ``point`` (3,) m, the midpoint of the
    screw between the two lamellas; ``normal`` (3,) unit, the screw axis (the lower lamella's
    normal); ``gap`` m, how far the screw's two ends are from one lamella thickness apart."""

    connection: int
    point: np.ndarray
    normal: np.ndarray
    gap: float = 0.0


@dataclass(frozen=True)
class Stage:
    """One continuation stage: ``load`` the gravity fraction (0..1), ``residual_force`` and
    ``tolerance`` in N, ``energy`` in J."""

    stage: str
    load: float
    converged: bool
    iterations: int
    residual_force: float
    tolerance: float
    status: str
    energy: float

    def to_dict(self) -> dict:
        return {"stage": self.stage, "load": self.load, "converged": self.converged,
                "iterations": self.iterations, "residual_force": json_float(self.residual_force),
                "tolerance": json_float(self.tolerance), "status": self.status, "energy": json_float(self.energy)}


@dataclass(frozen=True)
class Deviation:
    """Distances of centreline vertices to the (scaled) design surface: ``mean``, ``max``, ``rms``
    in m; ``nrmse`` = rms / scale factor (SCF 2020, Section 5), m; ``points`` how many; and
    ``mean_per_width``/``max_per_width`` the same divided by the lamella width (dimensionless)."""

    nrmse: float
    mean: float
    max: float
    rms: float = math.nan
    points: int = 0
    mean_per_width: float | None = None
    max_per_width: float | None = None

    def to_dict(self) -> dict:
        out = {"nrmse": json_float(self.nrmse), "mean": json_float(self.mean), "max": json_float(self.max), "rms": json_float(self.rms),
               "points": self.points}
        if self.mean_per_width is not None:
            out["mean_per_width"] = json_float(self.mean_per_width)
            out["max_per_width"] = json_float(self.max_per_width)
        return out


@dataclass(frozen=True)
class MemberStress:
    """Peak bending stress of a lamella, ``sigma_max = E kappa h / 2`` in Pa (easy axis);
    ``sigma_in_plane_max`` Pa (stiff axis, for information); ``kappa_max`` 1/m; ``strength`` the
    material's bending strength, Pa; ``utilisation`` = sigma_max / strength; ``breaks`` when > 1."""

    member: int
    sigma_max: float
    strength: float
    sigma_in_plane_max: float = 0.0
    kappa_max: float = 0.0
    utilisation: float = 0.0
    breaks: bool = False

    def to_dict(self) -> dict:
        return {"member": self.member, "sigma_max": json_float(self.sigma_max),
                "sigma_in_plane_max": json_float(self.sigma_in_plane_max), "kappa_max": json_float(self.kappa_max),
                "strength": json_float(self.strength), "utilisation": json_float(self.utilisation), "breaks": self.breaks}


@dataclass(frozen=True)
class Sliding:
    """Where a sliding connection end came to rest on ``member``: ``s`` m from the member's start,
    within ``bounds`` (lo, hi) m, the notch (padded by the notch tolerance)."""

    connection: int
    member: int
    s: float
    bounds: tuple[float, float]

    def to_dict(self) -> dict:
        return {"connection": self.connection, "member": self.member, "s": self.s, "bounds": list(self.bounds)}


@dataclass(frozen=True)
class Settings:
    """What was simulated: ``gravity`` (3,) m/s^2; ``scale`` factor f of geometry and section;
    ``material`` id; the scaled cross-section ``width``/``thickness`` m; pseudo-friction
    ``friction_mu``, ``friction_eps`` (dimensionless) and the ``friction_preset`` named;
    ``points_per_member`` (vertices on the longest member); ``anchored_connections`` ids;
    penalty weights ``connection_stiffness``/``support_stiffness`` (multiples of the rods'
    stiffness); ``init`` the start used: "surface", "flat" or "warm" (an earlier state); ``max_iter``
    Newton iterations per stage."""

    gravity: np.ndarray
    scale: float
    material: str
    width: float
    thickness: float
    friction_mu: float
    friction_eps: float
    friction_preset: str
    points_per_member: int
    anchored_connections: tuple[int, ...]
    connection_stiffness: float
    support_stiffness: float
    init: str = "surface"
    max_iter: int | None = None

    def to_dict(self) -> dict:
        return {"gravity": [float(g) for g in self.gravity], "scale": self.scale, "material": self.material,
                "cross_section": {"width": self.width, "thickness": self.thickness},
                "friction": {"mu": self.friction_mu, "eps": self.friction_eps, "preset": self.friction_preset},
                "points_per_member": self.points_per_member,
                "anchored_connections": list(self.anchored_connections),
                "penalties": {"connection_stiffness": self.connection_stiffness,
                              "support_stiffness": self.support_stiffness},
                "init": self.init, "max_iter": self.max_iter}


@dataclass(frozen=True)
class Sim:
    """An ``egg.sim/1`` document. ``design`` the design.json it simulated (path + sha256; None
    for a design made in memory); ``converged`` the final state is an equilibrium of the full
    problem; ``continuation_complete`` every stage converged; ``iterations`` Newton iterations
    in all; ``energy`` J and ``energy_parts`` J per term; ``residual_force``/``tolerance`` N;
    ``status`` the outcome in words; ``seconds`` wall time; ``centerlines`` member id -> (n, 3) m;
    ``deviation`` of the centrelines and ``deviation_midsurface`` of the grid's mid-surface;
    ``stress`` per member; ``breaking`` ids of members whose stress exceeds the strength;
    ``support_gap`` m, the largest distance of a supported point from its support (the
    supports hold by stiff springs: a gap beyond a lamella thickness is a lost support contact);
    ``pictures`` name -> file; ``extra`` fields beyond the contract, written back unchanged."""

    design: FileRef | None
    converged: bool
    iterations: int
    energy: float
    settings: Settings
    nodes: tuple[Node, ...]
    centerlines: dict[int, np.ndarray]
    deviation: Deviation
    stress: tuple[MemberStress, ...]
    continuation_complete: bool = True
    energy_parts: dict[str, float] = field(default_factory=dict)
    residual_force: float = math.nan
    tolerance: float = math.nan
    status: str = ""
    stages: tuple[Stage, ...] = ()
    seconds: float = 0.0
    deviation_midsurface: Deviation | None = None
    breaking: tuple[int, ...] = ()
    sliding: tuple[Sliding, ...] = ()
    support_gap: float = math.nan
    pictures: dict[str, str] = field(default_factory=dict)
    toolkit: str = TOOLKIT
    extra: dict = field(default_factory=dict)
    #: where it was read from (None for a document made in memory)
    source: FileRef | None = None

    @property
    def node_ids(self) -> np.ndarray:
        """(k,) int connection ids of :attr:`nodes`, in order."""
        return np.array([n.connection for n in self.nodes], dtype=np.int64)

    @property
    def node_points(self) -> np.ndarray:
        """(k, 3) float simulated node positions, metres, in the order of :attr:`node_ids`."""
        return np.array([n.point for n in self.nodes], float).reshape(-1, 3)

    @property
    def node_normals(self) -> np.ndarray:
        """(k, 3) float unit screw axes, in the order of :attr:`node_ids`."""
        return np.array([n.normal for n in self.nodes], float).reshape(-1, 3)

    @property
    def node_by_connection(self) -> dict[int, Node]:
        return {n.connection: n for n in self.nodes}

    @property
    def peak_stress(self) -> float:
        """The largest ``sigma_max`` of all members, Pa (0 without members)."""
        return max((s.sigma_max for s in self.stress), default=0.0)

    def with_pictures(self, pictures: dict[str, str]) -> "Sim":
        return replace(self, pictures=dict(pictures))

    def to_dict(self) -> dict:
        """The JSON document (non-finite numbers written as null)."""
        design = self.design.to_dict() if self.design is not None else {"path": None, "sha256": None}
        doc = {
            "schema": SCHEMA, "toolkit": self.toolkit, "version": self.toolkit.removeprefix("egg "),
            "design": design, "converged": self.converged, "continuation_complete": self.continuation_complete,
            "iterations": self.iterations, "energy": json_float(self.energy),
            "energy_parts": {k: json_float(v) for k, v in self.energy_parts.items()},
            "residual_force": json_float(self.residual_force), "tolerance": json_float(self.tolerance), "status": self.status,
            "stages": [s.to_dict() for s in self.stages], "seconds": self.seconds,
            "settings": self.settings.to_dict(),
            "nodes": [{"connection": n.connection, "point": _list(n.point), "normal": _list(n.normal),
                       "gap": json_float(n.gap)} for n in self.nodes],
            "centerlines": {str(k): _list(v) for k, v in self.centerlines.items()},
            "deviation": self.deviation.to_dict(),
            "deviation_midsurface": None if self.deviation_midsurface is None else self.deviation_midsurface.to_dict(),
            "stress": [s.to_dict() for s in self.stress], "breaking": list(self.breaking),
            "sliding": [s.to_dict() for s in self.sliding], "support_gap": json_float(self.support_gap),
        }
        if self.pictures:
            doc["pictures"] = dict(self.pictures)
        return {**doc, **self.extra}


def read(path: str | Path) -> Sim:
    """Read and check sim.json; every problem is reported at once in one line."""
    doc, ref = load(path, SCHEMA, FIX)
    return replace(from_dict(doc, str(path)), source=ref)


def write(path: str | Path, sim: Sim) -> Path:
    """Write ``sim`` atomically to ``path``."""
    return write_json(path, sim.to_dict())


def from_dict(doc: dict, where: str = "sim.json") -> Sim:
    """Check a sim dict (as JSON gives it) and make a :class:`Sim`.

    Checked: the contract's fields and types, integer ids, finite node points and centrelines,
    unit node normals (normalised), unique node connections.
    """
    a = Audit(where, FIX)
    a.require_fields(doc, REQUIRED)
    ref = a.mapping(doc["design"], "design")
    design = None if ref.get("path") is None else FileRef(a.text(ref.get("path"), "design.path"),
                                                           str(ref.get("sha256") or ""))
    nodes = tuple(_node(n, i, a) for i, n in enumerate(a.listing(doc["nodes"], "nodes")))
    ids = [n.connection for n in nodes]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        a.add(f"nodes list connection {dup} twice")
    centerlines = {}
    for key, pts in a.mapping(doc["centerlines"], "centerlines").items():
        if not (isinstance(key, str) and key.lstrip("-").isdigit()):
            a.add(f"centerlines key {key!r} is not a member id")
            continue
        centerlines[int(key)] = a.array(pts, (-1, 3), f"centerlines[{key}]")
    stress = tuple(_stress(s, i, a) for i, s in enumerate(a.listing(doc["stress"], "stress")))
    stages = tuple(_stage(s, i, a) for i, s in enumerate(a.listing(doc.get("stages") or [], "stages")))
    sliding = tuple(_sliding(s, i, a) for i, s in enumerate(a.listing(doc.get("sliding") or [], "sliding")))
    mid = doc.get("deviation_midsurface")
    sim = Sim(
        design=design, converged=a.flag(doc["converged"], "converged"),
        iterations=a.integer(doc["iterations"], "iterations", 0), energy=optional_number(a, doc["energy"], "energy"),
        settings=_settings(a.mapping(doc["settings"], "settings"), a), nodes=nodes, centerlines=centerlines,
        deviation=_deviation(doc["deviation"], "deviation", a), stress=stress,
        continuation_complete=a.flag(doc.get("continuation_complete", True), "continuation_complete"),
        energy_parts={str(k): optional_number(a, v, f"energy_parts.{k}")
                      for k, v in a.mapping(doc.get("energy_parts") or {}, "energy_parts").items()},
        residual_force=optional_number(a, doc.get("residual_force"), "residual_force"),
        tolerance=optional_number(a, doc.get("tolerance"), "tolerance"), status=a.text(doc.get("status", ""), "status"),
        stages=stages, seconds=optional_number(a, doc.get("seconds", 0.0), "seconds"),
        deviation_midsurface=None if mid is None else _deviation(mid, "deviation_midsurface", a),
        breaking=tuple(a.integer(b, f"breaking[{i}]") for i, b in
                       enumerate(a.listing(doc.get("breaking") or [], "breaking"))),
        sliding=sliding, support_gap=optional_number(a, doc.get("support_gap"), "support_gap"),
        pictures={str(k): str(v) for k, v in a.mapping(doc.get("pictures") or {}, "pictures").items()},
        toolkit=str(doc.get("toolkit", doc.get("version", ""))),
        extra={k: v for k, v in doc.items() if k not in FIELDS})
    a.raise_if_any()
    return sim


def _node(n, i: int, a: Audit) -> Node:
    n = a.mapping(n, f"nodes[{i}]")
    normal = a.array(n.get("normal", [0.0, 0.0, 1.0]), (3,), f"nodes[{i}].normal")
    norm = float(np.linalg.norm(normal))
    if a.require(norm > 1e-9 or not np.isfinite(norm), f"nodes[{i}].normal is zero") and abs(norm - 1) > 1e-6:
        normal = normal / norm
    return Node(a.integer(n.get("connection"), f"nodes[{i}].connection"),
                a.array(n.get("point"), (3,), f"nodes[{i}].point"), normal,
                optional_number(a, n.get("gap", 0.0), f"nodes[{i}].gap"))


def _stage(s, i: int, a: Audit) -> Stage:
    s = a.mapping(s, f"stages[{i}]")
    name = f"stages[{i}]"
    return Stage(a.text(s.get("stage", ""), f"{name}.stage"), optional_number(a, s.get("load", 0.0), f"{name}.load"),
                 a.flag(s.get("converged"), f"{name}.converged"),
                 a.integer(s.get("iterations", 0), f"{name}.iterations", 0),
                 optional_number(a, s.get("residual_force"), f"{name}.residual_force"),
                 optional_number(a, s.get("tolerance"), f"{name}.tolerance"), a.text(s.get("status", ""), f"{name}.status"),
                 optional_number(a, s.get("energy"), f"{name}.energy"))


def _deviation(d, name: str, a: Audit) -> Deviation:
    d = a.mapping(d, name)
    per = d.get("mean_per_width")
    return Deviation(a.number(d.get("nrmse"), f"{name}.nrmse", nonnegative=True),
                     a.number(d.get("mean"), f"{name}.mean", nonnegative=True),
                     a.number(d.get("max"), f"{name}.max", nonnegative=True),
                     optional_number(a, d.get("rms"), f"{name}.rms"), a.integer(d.get("points", 0), f"{name}.points", 0),
                     None if per is None else optional_number(a, per, f"{name}.mean_per_width"),
                     None if per is None else optional_number(a, d.get("max_per_width"), f"{name}.max_per_width"))


def _stress(s, i: int, a: Audit) -> MemberStress:
    s = a.mapping(s, f"stress[{i}]")
    name = f"stress[{i}]"
    return MemberStress(a.integer(s.get("member"), f"{name}.member"),
                        optional_number(a, s.get("sigma_max"), f"{name}.sigma_max"),
                        optional_number(a, s.get("strength"), f"{name}.strength"),
                        optional_number(a, s.get("sigma_in_plane_max", 0.0), f"{name}.sigma_in_plane_max"),
                        optional_number(a, s.get("kappa_max", 0.0), f"{name}.kappa_max"),
                        optional_number(a, s.get("utilisation", 0.0), f"{name}.utilisation"),
                        a.flag(s.get("breaks", False), f"{name}.breaks"))


def _sliding(s, i: int, a: Audit) -> Sliding:
    s = a.mapping(s, f"sliding[{i}]")
    name = f"sliding[{i}]"
    lo, hi = a.array(s.get("bounds"), (2,), f"{name}.bounds")
    return Sliding(a.integer(s.get("connection"), f"{name}.connection"), a.integer(s.get("member"), f"{name}.member"),
                   a.number(s.get("s"), f"{name}.s"), (float(lo), float(hi)))


def _settings(s: dict, a: Audit) -> Settings:
    sec = a.mapping(s.get("cross_section") or {}, "settings.cross_section")
    fr = a.mapping(s.get("friction") or {}, "settings.friction")
    pen = a.mapping(s.get("penalties") or {}, "settings.penalties")
    max_iter = s.get("max_iter")
    return Settings(
        gravity=a.array(s.get("gravity", [0.0, 0.0, 0.0]), (3,), "settings.gravity"),
        scale=a.number(s.get("scale"), "settings.scale", positive=True),
        material=a.text(s.get("material"), "settings.material"),
        width=a.number(sec.get("width"), "settings.cross_section.width", positive=True),
        thickness=a.number(sec.get("thickness"), "settings.cross_section.thickness", positive=True),
        friction_mu=optional_number(a, fr.get("mu"), "settings.friction.mu"),
        friction_eps=optional_number(a, fr.get("eps"), "settings.friction.eps"),
        friction_preset=str(fr.get("preset", "")),
        points_per_member=a.integer(s.get("points_per_member", 0), "settings.points_per_member", 0),
        anchored_connections=tuple(a.integer(c, "settings.anchored_connections") for c in
                                   a.listing(s.get("anchored_connections") or [], "settings.anchored_connections")),
        connection_stiffness=optional_number(a, pen.get("connection_stiffness"), "settings.penalties.connection_stiffness"),
        support_stiffness=optional_number(a, pen.get("support_stiffness"), "settings.penalties.support_stiffness"),
        init=str(s.get("init", "surface")),
        max_iter=None if max_iter is None else a.integer(max_iter, "settings.max_iter", 0))


def optional_number(a: Audit, value, name: str) -> float:
    """A number that may be null (written for a non-finite value): NaN then."""
    return math.nan if value is None else a.number(value, name)


def json_float(x) -> float | None:
    """A float for JSON; NaN and infinities become null (JSON has no such numbers)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _list(x) -> list:
    return np.asarray(x, dtype=float).tolist()
