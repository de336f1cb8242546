"""Concrete support blocks with inclined tops, their moulds (STL) and plywood formwork (DXF).

A support is a point p and the unit normal n of the surface's tangent plane there (CONTRACTS).
The block stands on horizontal ground; its top face is the plane through p - t n (the grid's
lower face, t = lamella thickness: the design surface lies between the two lamellas) with
normal n, so the grid rests on a contact area inclined like the surface (SCF 2020, Sec. 6:
"supports ... have inclined contact areas"). With n = (nx, ny, nz), nz > 0, the top is
z = z_c + a (x - px) + b (y - py), a = -nx/nz, b = -ny/nz. Wedge angles: slope along x
atan(a), along y atan(b), tilt acos(nz). A cast-in anchor (threaded rod) along n at p is the
fixing of the grid's screw. All lengths mm, the design's frame rotated into none (x, y as in
design.json, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from egg.errors import EggValueError

from .geometry import Circle, Feature, Poly
from .labels import text_outlines
from .presets import Concrete


@dataclass
class Block:
    index: int
    connection: int
    point: np.ndarray        # (3,) mm, the support point on the design surface
    normal: np.ndarray       # (3,) unit, nz > 0
    side: float              # footprint edge (mm)
    corners_xy: np.ndarray   # (4, 2) mm, footprint corners
    heights: np.ndarray      # (4,) mm, block height at each corner above the ground
    ground_z: float
    top_point: np.ndarray    # (3,) where the anchor leaves the top face

    @property
    def slope_x_deg(self) -> float:
        return math.degrees(math.atan(-self.normal[0] / self.normal[2]))

    @property
    def slope_y_deg(self) -> float:
        return math.degrees(math.atan(-self.normal[1] / self.normal[2]))

    @property
    def tilt_deg(self) -> float:
        return math.degrees(math.acos(min(1.0, self.normal[2])))

    def vertices(self) -> np.ndarray:
        """(8, 3) block corners: 4 on the ground, then 4 on the inclined top (mm)."""
        bottom = np.column_stack([self.corners_xy, np.full(4, self.ground_z)])
        top = np.column_stack([self.corners_xy, self.ground_z + self.heights])
        return np.vstack([bottom, top])

    def volume_mm3(self) -> float:
        # a prism cut by a plane: area times mean corner height (exact for a planar top)
        return self.side ** 2 * float(np.mean(self.heights))


def plan_blocks(design, conc: Concrete) -> list[Block]:
    """One block per support; the ground lies ``min_height`` below the lowest top corner."""
    side = max(conc.footprint_min_mm, conc.footprint_per_width * design.width_mm)
    raw = []
    for i, s in enumerate(design.supports):
        n = np.asarray(s.normal, float)
        if n[2] < 0:
            n = -n
        if math.degrees(math.acos(min(1.0, n[2]))) > conc.max_tilt_deg:
            raise EggValueError(
                f"support {i} (connection {s.connection}) has a tangent plane tilted "
                f"{math.degrees(math.acos(n[2])):.0f} deg from horizontal, more than {conc.max_tilt_deg:.0f} deg a "
                "cast block can carry; move the support to a flatter boundary connection")
        p = np.asarray(s.point_mm, float)
        top = p - design.thickness_mm * n
        h = side / 2
        corners = np.array([[top[0] - h, top[1] - h], [top[0] + h, top[1] - h], [top[0] + h, top[1] + h], [top[0] - h, top[1] + h]])
        z = top[2] - (n[0] * (corners[:, 0] - top[0]) + n[1] * (corners[:, 1] - top[1])) / n[2]
        raw.append((i, s, n, p, corners, z, top))
    if not raw:
        return []
    ground = min(float(z.min()) for *_, z, _ in raw) - conc.min_height_mm
    return [Block(i, s.connection, p, n, side, corners, z - ground, ground, top) for i, s, n, p, corners, z, top in raw]


def placement(b: Block) -> dict:
    """Where and how block ``b`` stands on site, in the design's frame (mm, z up).

    The footprint is a square with edges along the design's x and y axes, centred under the
    anchor's exit point; corner k of ``corners_xy_mm`` carries ``corner_heights_mm[k]``. The top
    face falls towards ``downhill_azimuth_deg`` (from +x towards +y).
    """
    cx, cy = (float(v) for v in b.corners_xy.mean(0))
    return {
        "centre_xy_mm": [round(cx, 3), round(cy, 3)], "ground_z_mm": round(float(b.ground_z), 3),
        "top_point_mm": [round(float(v), 3) for v in b.top_point],
        "corner_0_xy_mm": [round(float(v), 3) for v in b.corners_xy[0]],
        "edges": "footprint edges along the design's x and y axes; corner 0 is the one at the smallest x and y",
        "downhill_azimuth_deg": round(math.degrees(math.atan2(b.normal[1], b.normal[0])), 3) if b.tilt_deg > 1e-9 else None,
        "height_at_anchor_mm": round(float(b.top_point[2] - b.ground_z), 3),
    }


def mould_height(b: Block, conc: Concrete) -> float:
    """Height (mm) of the printed mould: the tallest corner plus the floor."""
    return float(b.heights.max()) + conc.mould_floor_mm


def mould_warnings(b: Block, conc: Concrete) -> list[str]:
    """A block taller than it is wide (it may tip while cast or placed) or a mould taller than a
    printer makes (``conc.printer_max_mm``)."""
    out = []
    h, w = float(b.heights.max()), b.side
    if h > w:
        out.append(f"block {b.index} is {h:.0f} mm tall on a {w:.0f} mm footprint (taller than wide): brace it while "
                   "it cures and when placed, or raise the ground under it")
    if mould_height(b, conc) > conc.printer_max_mm:
        out.append(f"the mould of block {b.index} is {mould_height(b, conc):.0f} mm tall, more than a printer makes "
                   f"({conc.printer_max_mm:.0f} mm): cast it in the plywood formwork instead")
    return out


def block_mesh(b: Block):
    """The block as a closed trimesh (convex hull of its 8 corners), mm."""
    import trimesh

    return trimesh.convex.convex_hull(b.vertices())


def anchor_mesh(b: Block, conc: Concrete):
    """The cast-in anchor rod along the normal, half in the block (mm)."""
    import trimesh

    L = 2 * conc.anchor_depth_mm
    cyl = trimesh.creation.cylinder(radius=conc.anchor_d_mm / 2, height=L, sections=32)
    z = np.array([0, 0, 1.0])
    rot = trimesh.geometry.align_vectors(z, b.normal)
    cyl.apply_transform(rot)
    cyl.apply_translation(b.top_point)
    return cyl


def has_boolean_engine() -> bool:
    try:
        import manifold3d  # noqa: F401
    except ImportError:
        return False
    return True


def mould_mesh(b: Block, conc: Concrete):
    """An open-top mould to cast the block upside down (the inclined face is the mould floor).

    In the mould frame z' = (ground_z + f + H) - z (H = max corner height, f = floor thickness)
    the cavity floor is the block's top face and the rim is its ground face (poured and struck
    flat). With the manifold3d boolean engine the mould is box - cavity - anchor bore, so the
    floor holds the anchor rod along the normal; without it the same mould is built explicitly,
    watertight, without the bore (drill it at the anchor STL's position).
    """
    if has_boolean_engine():
        return _mould_boolean(b, conc)
    return _mould_explicit(b, conc)


def _mould_boolean(b: Block, conc: Concrete):
    import trimesh

    H = float(b.heights.max())
    f, w = conc.mould_floor_mm, conc.mould_wall_mm
    c = b.corners_xy - b.corners_xy.mean(0)
    top = f + H
    outer = trimesh.creation.box(extents=(b.side + 2 * w, b.side + 2 * w, top))
    outer.apply_translation((0, 0, top / 2))
    cavity = trimesh.convex.convex_hull(np.vstack([np.column_stack([c, top - b.heights]),
                                                   np.column_stack([c, np.full(4, top + 1.0)])]))
    n = np.array([b.normal[0], b.normal[1], -b.normal[2]])   # the normal, mirrored with z
    p = np.array([*(b.top_point[:2] - b.corners_xy.mean(0)), top - (b.top_point[2] - b.ground_z)])
    L = 2 * (top / max(abs(n[2]), 0.1) + conc.anchor_depth_mm + 20.0)  # pierces the whole floor
    bore = trimesh.creation.cylinder(radius=conc.anchor_d_mm / 2 + 0.2, height=L, sections=32)
    bore.apply_transform(trimesh.geometry.align_vectors([0, 0, 1.0], n))
    bore.apply_translation(p)
    return trimesh.boolean.difference([outer, cavity, bore], engine="manifold")


def _mould_explicit(b: Block, conc: Concrete):
    import trimesh

    H = float(b.heights.max())
    f, w = conc.mould_floor_mm, conc.mould_wall_mm
    c = b.corners_xy - b.corners_xy.mean(0)
    # cavity: rim at z = f + H, floor at z = f + H - heights
    rim = np.column_stack([c, np.full(4, f + H)])
    floor = np.column_stack([c, f + H - b.heights])
    oc = c * ((b.side / 2 + w) / (b.side / 2))
    outer_top = np.column_stack([oc, np.full(4, f + H)])
    outer_bot = np.column_stack([oc, np.zeros(4)])
    V = np.vstack([outer_bot, outer_top, rim, floor])  # 0-3, 4-7, 8-11, 12-15
    F = [[0, 2, 1], [0, 3, 2]]  # outer bottom (down)
    for i in range(4):
        j = (i + 1) % 4
        F += [[i, j, 4 + j], [i, 4 + j, 4 + i]]            # outer walls
        F += [[4 + i, 4 + j, 8 + j], [4 + i, 8 + j, 8 + i]]  # rim ring
        F += [[8 + i, 8 + j, 12 + j], [8 + i, 12 + j, 12 + i]]  # cavity walls (facing in)
    F += [[12, 13, 14], [12, 14, 15]]  # cavity floor (up)
    mesh = trimesh.Trimesh(V, np.array(F), process=True)
    mesh.fix_normals()
    return mesh


def formwork_features(b: Block, conc: Concrete, gap: float = 10.0) -> list[Feature]:
    """Flat plywood formwork parts (mm) laid out side by side: 4 walls and the inclined floor.

    Walls are trapezoids with the block's corner heights (the two long walls overlap the short
    ones by the board thickness t); the floor board is the inclined top face, true size,
    with the anchor hole. Casting upside down, as for the printed mould.
    """
    t = conc.formwork_t_mm
    feats, x = [], 0.0
    h = b.heights
    for i in range(4):
        j = (i + 1) % 4
        L = b.side + (2 * t if i % 2 == 0 else 0.0)
        pts = [[x, 0], [x + L, 0], [x + L, h[j] + t], [x, h[i] + t]]
        feats.append(Feature("CUT", Poly.of(pts), {"kind": "formwork", "part": f"wall {i + 1}"}))
        feats += [Feature("ENGRAVE", p, {"kind": "label"}) for p in text_outlines(f"B{b.index} W{i + 1}", x + L / 2, 12.0, 8.0)]
        x += L + gap
    # floor = the top face in true size: edges along x and y are stretched by 1/cos(slope)
    ax = b.side * math.sqrt(1 + (b.normal[0] / b.normal[2]) ** 2)
    ay = b.side * math.sqrt(1 + (b.normal[1] / b.normal[2]) ** 2)
    cosang = (b.normal[0] * b.normal[1]) / (b.normal[2] ** 2) / math.sqrt((1 + (b.normal[0] / b.normal[2]) ** 2) * (1 + (b.normal[1] / b.normal[2]) ** 2))
    ang = math.acos(max(-1.0, min(1.0, cosang)))  # angle between the top face's edges
    e1 = np.array([ax, 0.0])
    e2 = ay * np.array([math.cos(ang), math.sin(ang)])
    o = np.array([x, 0.0])
    feats.append(Feature("CUT", Poly.of([o, o + e1, o + e1 + e2, o + e2]), {"kind": "formwork", "part": "floor"}))
    centre = o + (e1 + e2) / 2
    feats.append(Feature("HOLES", Circle(float(centre[0]), float(centre[1]), conc.anchor_d_mm / 2 + 0.5), {"kind": "anchor"}))
    feats += [Feature("ENGRAVE", p, {"kind": "label"}) for p in text_outlines(f"B{b.index} FLOOR", centre[0], centre[1] + 25, 8.0)]
    return feats
