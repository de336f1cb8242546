"""Read design.json (egg.design/1) for fabrication and convert metres to millimetres once.

Only the fields fabrication needs are checked; every problem found is reported in one line that
names the field and the fix. Positions along a member are arc lengths from its start (CONTRACTS:
``s``, ``s_plane``, notch ``from``/``to``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egg.errors import EggFileError, EggValueError

M_TO_MM = 1000.0


@dataclass(frozen=True)
class Connection:
    """A crossing. ``s_plane_mm``/``s_mm`` are indexed like ``members`` (g, h)."""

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
class Notch:
    """The slot on lamella ``member`` at ``connection`` from ``from_mm`` (planar) to ``to_mm``."""

    index: int
    connection: int
    member: int
    from_mm: float
    to_mm: float


@dataclass(frozen=True)
class Support:
    connection: int
    point_mm: tuple[float, float, float]
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class Member:
    id: int
    family: int
    boundary: bool
    length_mm: float
    plane_mm: tuple[tuple[float, float], tuple[float, float]]
    connections: tuple[int, ...]


@dataclass
class FabDesign:
    """The fabrication view of a design, all lengths in mm."""

    path: str
    sha256: str
    members: dict[int, Member]
    connections: dict[int, Connection]
    notches: list[Notch]
    supports: list[Support]
    width_mm: float
    thickness_mm: float
    material: str
    surface_min_z_mm: float = 0.0
    raw: dict = field(default_factory=dict, repr=False)

    def planar_angle(self, connection: int) -> float:
        """Angle (rad, in (0, pi/2]) between the two lamellas in the planar state."""
        c = self.connections[connection]
        d = [np.subtract(*self.members[m].plane_mm[::-1]) for m in c.members]
        cosang = abs(np.dot(d[0], d[1])) / (np.linalg.norm(d[0]) * np.linalg.norm(d[1]))
        return math.acos(min(1.0, cosang))


def _num(value, where: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise EggValueError(f"design.json: {where} is {value!r}, not a number; regenerate the design with egg layout") from None
    if not math.isfinite(out):
        raise EggValueError(f"design.json: {where} is not finite; regenerate the design with egg layout")
    return out


def _vec(value, n: int, where: str) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise EggValueError(f"design.json: {where} must be a list of {n} numbers; regenerate the design with egg layout")
    return tuple(_num(v, where) for v in value)


def read_document(path: str | Path) -> tuple[dict, str]:
    """The design document and the sha256 of its bytes (egg.design.read when available)."""
    import hashlib
    import json

    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such design file; run `egg layout ... --out {path}` first or check the path")
    data = path.read_bytes()
    try:
        from egg import design as egg_design  # the layout engine's validated reader

        doc = egg_design.read(path)
    except (ImportError, AttributeError):
        try:
            doc = json.loads(data)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise EggFileError(f"{path}: not valid JSON ({exc}); regenerate it with egg layout") from None
    return doc, hashlib.sha256(data).hexdigest()


def from_document(doc: dict, path: str = "<memory>", sha256: str = "") -> FabDesign:
    """Check the fields fabrication needs and convert them to mm dataclasses."""
    if not isinstance(doc, dict) or not str(doc.get("schema", "")).startswith("egg.design/"):
        raise EggValueError(f"{path}: not an egg.design document (schema {doc.get('schema') if isinstance(doc, dict) else None!r}); pass the design.json written by egg layout")
    if doc.get("units", "m") != "m":
        raise EggValueError(f"{path}: units {doc.get('units')!r}; design.json must be in metres")
    for key in ("members", "connections", "notches", "supports", "lamella"):
        if key not in doc:
            raise EggValueError(f"{path}: field {key!r} is missing; regenerate the design with egg layout")
    lam = doc["lamella"]
    width = _num(lam.get("width"), "lamella.width") * M_TO_MM
    thick = _num(lam.get("thickness"), "lamella.thickness") * M_TO_MM
    if width <= 0 or thick <= 0:
        raise EggValueError(f"{path}: lamella width and thickness must be positive; fix lamella in the design")
    members: dict[int, Member] = {}
    for i, m in enumerate(doc["members"]):
        mid = int(m.get("id", i))
        length = _num(m.get("length"), f"members[{i}].length") * M_TO_MM
        if length <= 0:
            raise EggValueError(f"{path}: member {mid} has length {length} mm; regenerate the design")
        plane = m.get("plane")
        if not isinstance(plane, list) or len(plane) < 2:
            raise EggValueError(f"{path}: members[{i}].plane must hold the two planar end points")
        p0 = _vec(plane[0], 2, f"members[{i}].plane[0]")
        p1 = _vec(plane[-1], 2, f"members[{i}].plane[-1]")
        members[mid] = Member(
            id=mid, family=int(m.get("family", 0)), boundary=bool(m.get("boundary", False)),
            length_mm=length, plane_mm=(tuple(v * M_TO_MM for v in p0), tuple(v * M_TO_MM for v in p1)),
            connections=tuple(int(c) for c in m.get("connections", ())),
        )
    connections: dict[int, Connection] = {}
    for i, c in enumerate(doc["connections"]):
        cid = int(c.get("id", i))
        mem = c.get("members")
        if not isinstance(mem, list) or len(mem) != 2 or any(int(x) not in members for x in mem):
            raise EggValueError(f"{path}: connections[{i}].members must name two existing members")
        sp = _vec(c.get("s_plane"), 2, f"connections[{i}].s_plane")
        s = _vec(c.get("s", c.get("s_plane")), 2, f"connections[{i}].s")
        normal = c.get("normal")
        connections[cid] = Connection(
            id=cid, members=(int(mem[0]), int(mem[1])),
            s_plane_mm=tuple(v * M_TO_MM for v in sp), s_mm=tuple(v * M_TO_MM for v in s),
            point_mm=tuple(v * M_TO_MM for v in _vec(c.get("point", [0, 0, 0]), 3, f"connections[{i}].point")),
            point_plane_mm=tuple(v * M_TO_MM for v in _vec(c.get("point_plane", [0, 0]), 2, f"connections[{i}].point_plane")),
            normal=_vec(normal, 3, f"connections[{i}].normal") if normal is not None else None,
            boundary=bool(c.get("boundary", False)),
        )
    # members without an explicit connection list: sort their connections by planar position
    for mid, m in list(members.items()):
        if not m.connections:
            own = [c for c in connections.values() if mid in c.members]
            own.sort(key=lambda c: c.s_plane_mm[c.index_of(mid)])
            members[mid] = Member(**{**m.__dict__, "connections": tuple(c.id for c in own)})
    for mid, m in members.items():
        for cid in m.connections:
            if cid not in connections or mid not in connections[cid].members:
                raise EggValueError(f"{path}: member {mid} lists connection {cid}, which does not join it; regenerate the design")
            sp = connections[cid].s_plane_mm[connections[cid].index_of(mid)]
            if not -1e-6 <= sp <= m.length_mm + 1e-6:
                raise EggValueError(f"{path}: connection {cid} lies at {sp:.1f} mm, outside member {mid} (length {m.length_mm:.1f} mm); regenerate the design")
    notches = []
    for i, n in enumerate(doc["notches"]):
        cid, mid = int(n.get("connection")), int(n.get("member"))
        if cid not in connections or mid not in connections[cid].members:
            raise EggValueError(f"{path}: notches[{i}] names connection {cid} and member {mid}, which do not meet")
        a = _num(n.get("from"), f"notches[{i}].from") * M_TO_MM
        b = _num(n.get("to"), f"notches[{i}].to") * M_TO_MM
        L = members[mid].length_mm
        if not (-1e-6 <= a <= L + 1e-6 and -1e-6 <= b <= L + 1e-6):
            raise EggValueError(f"{path}: notches[{i}] runs {a:.1f}..{b:.1f} mm, outside member {mid}")
        notches.append(Notch(index=i, connection=cid, member=mid, from_mm=a, to_mm=b))
    supports = []
    for i, s in enumerate(doc["supports"]):
        nrm = np.array(_vec(s.get("normal"), 3, f"supports[{i}].normal"))
        if np.linalg.norm(nrm) < 1e-9:
            raise EggValueError(f"{path}: supports[{i}].normal is zero; regenerate the design")
        nrm = nrm / np.linalg.norm(nrm)
        supports.append(Support(
            connection=int(s.get("connection", -1)),
            point_mm=tuple(v * M_TO_MM for v in _vec(s.get("point"), 3, f"supports[{i}].point")),
            normal=tuple(float(v) for v in nrm),
        ))
    zmin = 0.0
    verts = doc.get("surface", {}).get("vertices") if isinstance(doc.get("surface"), dict) else None
    if isinstance(verts, list) and verts and isinstance(verts[0], list):
        zmin = float(np.min(np.asarray(verts, float)[:, 2])) * M_TO_MM
    elif connections:
        zmin = min(c.point_mm[2] for c in connections.values())
    return FabDesign(path=str(path), sha256=sha256, members=members, connections=connections,
                     notches=notches, supports=supports, width_mm=width, thickness_mm=thick,
                     material=str(lam.get("material", "")), surface_min_z_mm=zmin, raw=doc)


def load(path: str | Path) -> FabDesign:
    doc, sha = read_document(path)
    return from_document(doc, str(path), sha)
