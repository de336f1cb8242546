"""design.json (``egg.design/1``): the layout, as ``egg layout`` writes it and every later stage
reads it (docs/formats.md).

Geometry in metres and radians. Member ``i`` of family 0 runs from side 0 to side 2, of family 1
from side 3 to side 1; ``s``/``s_plane`` are arc lengths from a member's start on the surface and
in the plane (TOG 2020 conditions (i) and (ii)); a notch runs on lamella ``member`` from ``start``
(the planar position, the contract's ``"from"``) to ``end`` (the surface position, ``"to"``).

:func:`read` checks the whole document and reports every problem in one line;
:func:`write` writes it atomically; :meth:`Design.mm` is fabrication's millimetre view.
:func:`cylinder_grid` builds an exact design on a cylinder without the layout engine (for tests
and benchmarks), through the same dataclasses and the same writer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..files import write_json
from ..tolerances import LengthTolerance, tol
from .audit import Audit
from .document import TOOLKIT, FileRef, load, rounded

SCHEMA = "egg.design/1"
FIX = "regenerate it with `egg layout`"
#: the fields of the contract; other fields are kept in ``Design.extra`` and written back
FIELDS = ("schema", "toolkit", "units", "surface", "corners", "alpha", "alpha_range", "alpha_domain_deg",
          "plane_corners", "spacing", "notch_tolerance", "members", "connections", "notches", "supports",
          "lamella", "checks", "warnings", "alpha_intervals")
REQUIRED = ("schema", "units", "surface", "corners", "alpha", "alpha_range", "members", "connections",
            "notches", "supports", "lamella")


@dataclass(frozen=True)
class SurfaceRecord:
    """The input mesh: ``path`` (a file, or ``example:NAME``), ``sha256`` of its bytes, vertex and
    face counts, and the loading options (``units``, ``component``, ``refine`` in metres,
    ``smooth`` Taubin iterations) that :func:`egg.surface.load_recorded` needs to reload it exactly."""

    path: str
    sha256: str
    vertices: int
    faces: int
    units: str = "m"
    component: str | None = None
    refine: float | None = None
    smooth: int | None = None

    def to_dict(self) -> dict:
        return {"path": self.path, "sha256": self.sha256, "vertices": self.vertices, "faces": self.faces,
                "units": self.units, "component": self.component, "refine": self.refine, "smooth": self.smooth}

    @classmethod
    def from_dict(cls, value, a: Audit) -> "SurfaceRecord":
        """The record from its JSON object; problems go to ``a``. ``vertices``/``faces`` are counts."""
        s = a.mapping(value, "surface")
        refine = s.get("refine")
        return cls(path=a.text(s.get("path"), "surface.path"), sha256=str(s.get("sha256", "")),
                   vertices=a.integer(s.get("vertices"), "surface.vertices"),
                   faces=a.integer(s.get("faces"), "surface.faces"), units=str(s.get("units", "m")),
                   component=s.get("component"),
                   refine=None if refine is None else a.number(refine, "surface.refine", positive=True),
                   smooth=None if s.get("smooth") is None else a.integer(s.get("smooth"), "surface.smooth"))


@dataclass(frozen=True)
class Member:
    """A lamella. ``length`` (m, the same on surface and plane: condition (i)); ``surface`` (n, 3)
    m, its geodesic on the design surface; ``plane`` (2, 2) m, its straight planar state; ``u``
    (2,) m, boundary coordinates of its ends; ``connections`` ids in order along it."""

    id: int
    family: int
    boundary: bool
    length: float
    surface: np.ndarray
    plane: np.ndarray
    u: tuple[float, float] | None = None
    connections: tuple[int, ...] = ()


@dataclass(frozen=True)
class Connection:
    """A crossing of members ``members = (g, h)``: ``point`` (3,) m on the surface, ``point_plane``
    (2,) m, arc lengths ``s``/``s_plane`` (2,) m on (g, h), and the unit surface ``normal``."""

    id: int
    members: tuple[int, int]
    point: np.ndarray
    point_plane: np.ndarray
    s: np.ndarray
    s_plane: np.ndarray
    boundary: bool
    normal: np.ndarray | None = None

    def index_of(self, member: int) -> int:
        """0 for g, 1 for h."""
        return self.members.index(member)


@dataclass(frozen=True)
class Notch:
    """The slot on lamella ``member`` at ``connection``, from ``start`` (planar position, m) to
    ``end`` (surface position, m), both arc lengths from the member's start."""

    connection: int
    member: int
    start: float
    end: float


@dataclass(frozen=True)
class Support:
    """A support at ``connection``: ``point`` (3,) m and the unit ``normal`` of the tangent plane."""

    connection: int
    point: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class Lamella:
    """The cross-section: ``width`` and ``thickness`` in metres, ``material`` an id of
    egg/data/materials.toml."""

    width: float
    thickness: float
    material: str


@dataclass(frozen=True)
class Design:
    """An ``egg.design/1`` document. ``corners`` (4, 3) m; ``alpha`` rad at corner 0;
    ``alpha_range`` (lo, hi) rad, the feasible interval holding ``alpha``; ``alpha_intervals``
    every feasible interval (rad, increasing; older documents: just ``alpha_range``);
    ``notch_tolerance`` m; ``checks`` and ``warnings`` as the layout
    reported them; ``extra`` holds fields beyond the contract, written back unchanged."""

    surface: SurfaceRecord
    corners: np.ndarray
    alpha: float
    alpha_range: tuple[float, float]
    members: tuple[Member, ...]
    connections: tuple[Connection, ...]
    notches: tuple[Notch, ...]
    supports: tuple[Support, ...]
    lamella: Lamella
    plane_corners: np.ndarray | None = None
    spacing: str = "uniform"
    notch_tolerance: float = tol.notch
    checks: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    toolkit: str = TOOLKIT
    extra: dict = field(default_factory=dict)
    #: where it was read from (None for a design made in memory)
    source: FileRef | None = None
    alpha_intervals: tuple[tuple[float, float], ...] = ()

    def member(self, member_id: int) -> Member:
        return self.member_by_id[member_id]

    @property
    def length_tolerance(self) -> LengthTolerance:
        """Condition (i)'s accepted mismatch as the layout recorded it (``checks.length_tolerance``;
        documents without it: ``tol.length_rel_fallback`` of the length)."""
        return _length_tolerance(self.checks, Audit("design", FIX))

    @property
    def member_by_id(self) -> dict[int, Member]:
        return {m.id: m for m in self.members}

    @property
    def connection_by_id(self) -> dict[int, Connection]:
        return {c.id: c for c in self.connections}

    def to_dict(self) -> dict:
        """The JSON document (numbers rounded to 1e-9, i.e. nanometres)."""
        lo, hi = self.alpha_range
        doc = {
            "schema": SCHEMA, "toolkit": self.toolkit, "units": "m",
            "surface": self.surface.to_dict(),
            "corners": rounded(self.corners),
            "alpha": float(self.alpha), "alpha_range": [float(lo), float(hi)],
            "alpha_domain_deg": [round(math.degrees(lo), 3), round(math.degrees(hi), 3)],
            "plane_corners": None if self.plane_corners is None else rounded(self.plane_corners),
            "spacing": self.spacing, "notch_tolerance": float(self.notch_tolerance),
            "members": [{
                "id": m.id, "family": m.family, "boundary": m.boundary, "length": float(m.length),
                "u": None if m.u is None else [float(m.u[0]), float(m.u[1])],
                "surface": rounded(m.surface), "plane": rounded(m.plane), "connections": list(m.connections),
            } for m in self.members],
            "connections": [{
                "id": c.id, "members": list(c.members), "point": rounded(c.point), "point_plane": rounded(c.point_plane),
                "s": rounded(c.s), "s_plane": rounded(c.s_plane), "boundary": c.boundary,
                "normal": None if c.normal is None else rounded(c.normal),
            } for c in self.connections],
            "notches": [{"connection": n.connection, "member": n.member, "from": float(n.start), "to": float(n.end)}
                        for n in self.notches],
            "supports": [{"connection": s.connection, "point": rounded(s.point), "normal": rounded(s.normal)}
                         for s in self.supports],
            "lamella": {"width": float(self.lamella.width), "thickness": float(self.lamella.thickness),
                        "material": self.lamella.material},
            "checks": self.checks, "warnings": list(self.warnings),
            "alpha_intervals": [[float(x), float(y)] for x, y in (self.alpha_intervals or (self.alpha_range,))],
        }
        return {**doc, **self.extra}

    def mm(self) -> "DesignMM":
        """Fabrication's view: the same design with every length in millimetres."""
        k = 1000.0
        members = {m.id: MemberMM(m.id, m.family, m.boundary, m.length * k,
                                  (tuple(m.plane[0] * k), tuple(m.plane[-1] * k)), m.connections)
                   for m in self.members}
        connections = {c.id: ConnectionMM(c.id, c.members, tuple(c.s_plane * k), tuple(c.s * k),
                                          tuple(c.point * k), tuple(c.point_plane * k),
                                          None if c.normal is None else tuple(c.normal), c.boundary)
                       for c in self.connections}
        notches = [NotchMM(i, n.connection, n.member, n.start * k, n.end * k) for i, n in enumerate(self.notches)]
        supports = [SupportMM(s.connection, tuple(s.point * k), tuple(s.normal)) for s in self.supports]
        zmin = min((float(np.min(m.surface[:, 2])) for m in self.members), default=0.0) * k
        src = self.source or FileRef("<memory>", "")
        return DesignMM(src.path, src.sha256, members, connections, notches, supports,
                        self.lamella.width * k, self.lamella.thickness * k, self.lamella.material, zmin, self)


# -- fabrication's millimetre view -------------------------------------------------------------

@dataclass(frozen=True)
class ConnectionMM:
    """A crossing in mm; ``s_plane_mm``/``s_mm`` are indexed like ``members`` (g, h)."""

    id: int
    members: tuple[int, int]
    s_plane_mm: tuple[float, float]
    s_mm: tuple[float, float]
    point_mm: tuple[float, float, float]
    point_plane_mm: tuple[float, float]
    normal: tuple[float, float, float] | None
    boundary: bool

    def index_of(self, member: int) -> int:
        return self.members.index(member)


@dataclass(frozen=True)
class NotchMM:
    """The slot on lamella ``member`` at ``connection`` from ``from_mm`` (planar) to ``to_mm``;
    ``index`` is its position in the design's notch list."""

    index: int
    connection: int
    member: int
    from_mm: float
    to_mm: float


@dataclass(frozen=True)
class SupportMM:
    connection: int
    point_mm: tuple[float, float, float]
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class MemberMM:
    id: int
    family: int
    boundary: bool
    length_mm: float
    plane_mm: tuple[tuple[float, float], tuple[float, float]]
    connections: tuple[int, ...]


@dataclass(frozen=True)
class DesignMM:
    """The fabrication view of a design, all lengths in mm (``design`` is the metre original)."""

    path: str
    sha256: str
    members: dict[int, MemberMM]
    connections: dict[int, ConnectionMM]
    notches: list[NotchMM]
    supports: list[SupportMM]
    width_mm: float
    thickness_mm: float
    material: str
    surface_min_z_mm: float
    design: Design = field(repr=False, compare=False)

    def planar_angle(self, connection: int) -> float:
        """Angle (rad, in (0, pi/2]) between the two lamellas in the planar state."""
        c = self.connections[connection]
        d = [np.subtract(*self.members[m].plane_mm[::-1]) for m in c.members]
        cosang = abs(np.dot(d[0], d[1])) / (np.linalg.norm(d[0]) * np.linalg.norm(d[1]))
        return math.acos(min(1.0, cosang))


# -- reading and writing -----------------------------------------------------------------------

def read(path: str | Path) -> Design:
    """Read and check design.json; every problem is reported at once in one line."""
    doc, ref = load(path, SCHEMA, FIX)
    return replace(from_dict(doc, str(path)), source=ref)


def write(path: str | Path, design: Design) -> Path:
    """Write ``design`` atomically to ``path``."""
    return write_json(path, design.to_dict())


def from_dict(doc: dict, where: str = "design.json") -> Design:
    """Check a design dict (as JSON gives it) and make a :class:`Design`.

    Checked: the contract's fields and types, finite numbers, integer ids, unique ids, members
    and connections that refer to each other, positions within their member (to
    ``tol.fab_position``; planar positions and notches also to condition (i)'s accepted length
    mismatch as recorded in ``checks.length_tolerance``, and no more), unit normals, a positive
    lamella section.
    """
    a = Audit(where, FIX)
    a.require_fields(doc, REQUIRED)
    a.require(doc.get("units") == "m", f"units is {doc.get('units')!r}; design.json is in metres")
    surface = SurfaceRecord.from_dict(doc["surface"], a)
    corners = a.array(doc["corners"], (4, 3), "corners")
    alpha = a.number(doc["alpha"], "alpha")
    rng = a.listing(doc["alpha_range"], "alpha_range")
    alpha_range = (a.number(rng[0], "alpha_range[0]"), a.number(rng[1], "alpha_range[1]")) if len(rng) == 2 \
        else (a.add("alpha_range must be [lo, hi]") or (math.nan, math.nan))
    intervals = tuple((float(x), float(y)) for x, y in a.array(doc.get("alpha_intervals", [alpha_range]), (-1, 2),
                                                                 "alpha_intervals"))
    members = tuple(_member(m, i, a) for i, m in enumerate(a.listing(doc["members"], "members")))
    connections = tuple(_connection(c, i, a) for i, c in enumerate(a.listing(doc["connections"], "connections")))
    notches = tuple(_notch(n, i, a) for i, n in enumerate(a.listing(doc["notches"], "notches")))
    supports = tuple(_support(s, i, a) for i, s in enumerate(a.listing(doc["supports"], "supports")))
    lam = a.mapping(doc["lamella"], "lamella")
    lamella = Lamella(a.number(lam.get("width"), "lamella.width", positive=True),
                      a.number(lam.get("thickness"), "lamella.thickness", positive=True),
                      a.text(lam.get("material", ""), "lamella.material"))
    a.require(bool(members), "has no members")
    checks = a.mapping(doc.get("checks") or {}, "checks")
    members = _cross_check(members, connections, notches, supports, _length_tolerance(checks, a), a)
    a.raise_if_any()
    pc = doc.get("plane_corners")
    return Design(
        surface=surface, corners=corners, alpha=alpha, alpha_range=alpha_range, members=members,
        connections=connections, notches=notches, supports=supports, lamella=lamella,
        plane_corners=None if pc is None else a.array(pc, (4, 2), "plane_corners"),
        spacing=str(doc.get("spacing", "uniform")),
        notch_tolerance=a.number(doc.get("notch_tolerance", tol.notch), "notch_tolerance", nonnegative=True),
        checks=dict(checks), warnings=tuple(str(w) for w in doc.get("warnings") or ()),
        toolkit=str(doc.get("toolkit", doc.get("version", ""))),
        extra={k: v for k, v in doc.items() if k not in FIELDS and k != "version"}, alpha_intervals=intervals)


def _member(m, i: int, a: Audit) -> Member:
    m = a.mapping(m, f"members[{i}]")
    name = f"members[{i}]"
    u = m.get("u")
    return Member(
        id=a.integer(m.get("id"), f"{name}.id"),
        family=a.integer(m.get("family"), f"{name}.family"),
        boundary=a.flag(m.get("boundary"), f"{name}.boundary"),
        length=a.number(m.get("length"), f"{name}.length", positive=True),
        surface=a.array(m.get("surface"), (-1, 3), f"{name}.surface"),
        plane=a.array(m.get("plane"), (2, 2), f"{name}.plane"),
        u=None if u is None else tuple(a.array(u, (2,), f"{name}.u")),
        connections=tuple(a.integer(c, f"{name}.connections[{k}]") for k, c in
                          enumerate(a.listing(m.get("connections", []), f"{name}.connections"))))


def _connection(c, i: int, a: Audit) -> Connection:
    c = a.mapping(c, f"connections[{i}]")
    name = f"connections[{i}]"
    pair = a.listing(c.get("members"), f"{name}.members")
    members = (tuple(a.integer(x, f"{name}.members") for x in pair) if len(pair) == 2
               else (a.add(f"{name}.members must name two members") or (-1, -1)))
    normal = c.get("normal")
    return Connection(
        id=a.integer(c.get("id"), f"{name}.id"), members=members,
        point=a.array(c.get("point"), (3,), f"{name}.point"),
        point_plane=a.array(c.get("point_plane"), (2,), f"{name}.point_plane"),
        s=a.array(c.get("s"), (2,), f"{name}.s"), s_plane=a.array(c.get("s_plane"), (2,), f"{name}.s_plane"),
        boundary=a.flag(c.get("boundary"), f"{name}.boundary"),
        normal=None if normal is None else a.array(normal, (3,), f"{name}.normal"))


def _notch(n, i: int, a: Audit) -> Notch:
    n = a.mapping(n, f"notches[{i}]")
    return Notch(a.integer(n.get("connection"), f"notches[{i}].connection"),
                 a.integer(n.get("member"), f"notches[{i}].member"),
                 a.number(n.get("from"), f"notches[{i}].from"), a.number(n.get("to"), f"notches[{i}].to"))


def _support(s, i: int, a: Audit) -> Support:
    s = a.mapping(s, f"supports[{i}]")
    normal = a.array(s.get("normal"), (3,), f"supports[{i}].normal")
    norm = float(np.linalg.norm(normal))
    if a.require(norm > 1e-9 or not np.isfinite(norm), f"supports[{i}].normal is zero") and abs(norm - 1) > 1e-6:
        normal = normal / norm
    return Support(a.integer(s.get("connection"), f"supports[{i}].connection"),
                   a.array(s.get("point"), (3,), f"supports[{i}].point"), normal)


def _length_tolerance(checks: dict, a: Audit) -> LengthTolerance:
    """``checks.length_tolerance`` (``{"relative", "absolute"}``: a member of length L matches
    condition (i) within max(relative L, absolute), absolute in m); documents written before it
    was recorded: the fixed ``tol.length_rel_fallback``."""
    rec = checks.get("length_tolerance")
    if rec is None:
        return LengthTolerance()
    rec = a.mapping(rec, "checks.length_tolerance")
    return LengthTolerance(
        a.number(rec.get("relative"), "checks.length_tolerance.relative", tol.length_rel_fallback, nonnegative=True),
        a.number(rec.get("absolute", 0.0), "checks.length_tolerance.absolute", 0.0, nonnegative=True))


def _cross_check(members, connections, notches, supports, length_tolerance: LengthTolerance,
                 a: Audit) -> tuple[Member, ...]:
    """Ids unique, references resolved, positions inside their members (planar positions within
    ``length_tolerance`` beyond the end). Members that list no connections get them in order of
    planar position."""
    ids = [m.id for m in members]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        a.add(f"member id {dup} is used twice")
    cids = [c.id for c in connections]
    for dup in sorted({x for x in cids if cids.count(x) > 1}):
        a.add(f"connection id {dup} is used twice")
    by_id, conns = {m.id: m for m in members}, {c.id: c for c in connections}
    if -1 in by_id or -1 in conns:  # an id was unreadable: references to it would only add noise
        return members
    for m in members:
        a.require(m.family in (0, 1), f"member {m.id} has family {m.family}, not 0 or 1")
    slack = tol.fab_position
    for c in connections:
        for k, mid in enumerate(c.members):
            if mid == -1 or not a.require(mid in by_id, f"connection {c.id} names member {mid}, which does not exist"):
                continue
            length = by_id[mid].length
            if not math.isfinite(length):
                continue  # already reported on the member
            # the planar member is as long as the geodesic only within condition (i)'s accepted
            # tolerance (as recorded), so its far end may lie that much beyond
            plane_slack = slack + length_tolerance.of(length)
            for name, s, room in (("s_plane", c.s_plane[k], plane_slack), ("s", c.s[k], slack)):
                a.require(-slack <= s <= length + room,
                          f"connection {c.id} lies at {name} = {1e3 * s:.4f} mm, outside member {mid} "
                          f"(length {1e3 * length:.4f} mm)")
    for n in notches:
        c = conns.get(n.connection)
        if not a.require(c is not None and n.member in c.members,
                         f"notch at connection {n.connection} on member {n.member}: they do not meet"):
            continue
        length = by_id[n.member].length
        room = slack + length_tolerance.of(length)  # a notch spans planar positions too
        a.require(not math.isfinite(length) or -slack <= min(n.start, n.end) and max(n.start, n.end) <= length + room,
                  f"notch at connection {n.connection} runs {1e3 * n.start:.3f}..{1e3 * n.end:.3f} mm, "
                  f"outside member {n.member}")
    for s in supports:
        a.require(s.connection in conns, f"support at connection {s.connection}, which does not exist")
    out = []
    for m in members:
        for cid in m.connections:
            a.require(cid in conns and m.id in conns[cid].members,
                      f"member {m.id} lists connection {cid}, which does not join it")
        if not m.connections:
            own = sorted((c for c in connections if m.id in c.members), key=lambda c: c.s_plane[c.index_of(m.id)])
            m = replace(m, connections=tuple(c.id for c in own))
        out.append(m)
    return tuple(out)



# -- a builder for tests and benchmarks --------------------------------------------------------

def cylinder_grid(folder: str | Path, n_members: int = 6, width: float = 0.4, radius: float = 0.35,
                  lamella_width: float = 0.01, thickness: float = 0.001, material: str = "poplar-plywood",
                  points: int = 41, notch_slack: float = 0.0, mesh_n: int = 41) -> Design:
    """An exact elastic geodesic grid on a circular cylinder (axis y, crown at z = 0), in metres.

    The cylinder is developable, so the geodesics are straight lines of the unrolled plane: two
    families of ``n_members`` lines at +-45 degrees there, each ``width`` long, are an exact EGG
    whose planar state is the unrolled one (s = s_plane). The mesh is written to
    ``folder/cylinder-R{radius}.ply`` and recorded like a surface file given to ``egg layout``.
    ``notch_slack`` (m) > 0 moves the planar hole of every inner connection on family 1 by that
    much, with a notch covering it, to exercise sliding.
    """
    import trimesh

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    half = 0.75 * width
    ang, y = np.meshgrid(np.linspace(-half, half, mesh_n), np.linspace(-half, half, mesh_n), indexing="ij")
    verts = np.stack([radius * np.sin(ang / radius), y, radius * (np.cos(ang / radius) - 1.0)], -1).reshape(-1, 3)
    idx = np.arange(mesh_n * mesh_n).reshape(mesh_n, mesh_n)
    q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    mesh_path = folder / f"cylinder-R{radius:g}.ply"
    from ..files import write_atomic

    write_atomic(mesh_path, trimesh.Trimesh(verts, faces, process=False).export(file_type="ply"))
    ref = FileRef.of(mesh_path)

    def on_surface(p, q):
        a, yy = (p - q) / math.sqrt(2.0), (p + q) / math.sqrt(2.0) - width / math.sqrt(2.0)
        pts = np.stack([radius * np.sin(a / radius), yy, radius * (np.cos(a / radius) - 1.0)], -1)
        return pts, np.stack([np.sin(a / radius), 0 * a, np.cos(a / radius)], -1)

    n, grid = n_members, np.linspace(0.0, width, n_members)
    members = []
    for fam in (0, 1):
        for i in range(n):
            par = np.linspace(0.0, width, points)
            p, qq = (par, np.full_like(par, grid[i])) if fam == 0 else (np.full_like(par, grid[i]), par)
            plane = [[0.0, grid[i]], [width, grid[i]]] if fam == 0 else [[grid[i], 0.0], [grid[i], width]]
            conns = tuple(i * n + j for j in range(n)) if fam == 0 else tuple(j * n + i for j in range(n))
            members.append(Member(fam * n + i, fam, i in (0, n - 1), width, on_surface(p, qq)[0],
                                  np.array(plane), (0.0, 0.0), conns))
    connections, notches = [], []
    for i in range(n):
        for j in range(n):
            cid, boundary = i * n + j, i in (0, n - 1) or j in (0, n - 1)
            pt, nrm = on_surface(np.array([grid[j]]), np.array([grid[i]]))
            s = np.array([grid[j], grid[i]])
            s_plane = s.copy()
            if notch_slack > 0 and not boundary:
                s_plane[1] = s[1] - notch_slack
                notches.append(Notch(cid, n + j, float(s_plane[1]), float(s[1])))
            connections.append(Connection(cid, (i, n + j), pt[0], s.copy(), s, s_plane, boundary, nrm[0]))
    corner_ids = [0, n - 1, n * n - 1, (n - 1) * n]
    sag = -0.5 * radius * (1 - math.cos(width / math.sqrt(2) / radius))
    support_ids = sorted(set(corner_ids) | {c.id for c in connections if c.boundary and c.point[2] < sag})
    supports = [Support(cid, connections[cid].point, connections[cid].normal) for cid in support_ids]
    return Design(
        surface=SurfaceRecord(str(mesh_path.resolve()), ref.sha256, len(verts), len(faces)),
        corners=np.array([connections[c].point for c in corner_ids]), alpha=math.pi / 2,
        alpha_range=(math.pi / 2, math.pi / 2), members=tuple(members), connections=tuple(connections),
        notches=tuple(notches), supports=tuple(supports), lamella=Lamella(lamella_width, thickness, material),
        plane_corners=np.array([[0, 0], [width, 0], [width, width], [0, width]], float), spacing="uniform",
        notch_tolerance=tol.notch, warnings=("synthetic design: an exact grid on a cylinder (egg.contracts.design."
                                             "cylinder_grid)",))
