"""Lamella drawings: strip outline, holes, notch slots, splices and engraved labels (mm).

Each member becomes one straight strip of the design's width (its planar state, condition (i)
of SCF 2020: the same length as on the surface) plus an end allowance at both real ends. In the
strip's own frame ``u`` is the arc length from the member's start (CONTRACTS ``s_plane``) and
``v`` runs across the strip (``|v| <= width/2``). A hole sits at every planar connection position
``s_plane``; at a notch the hole becomes an obround slot from ``from`` to ``to`` with the hole's
width. A member longer than the panel is split into pieces; a glued splice plate of the same
section covers each butt joint, placed where no connection (or the crossing lamella) lies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, Point
from shapely.geometry import box as sbox

from egg.contracts.design import DesignMM
from egg.errors import EggValueError

from .geometry import Circle, Feature, Poly, Slot
from .labels import arrow_outline, text_outlines, text_size


@dataclass
class Part:
    """A flat part in its own frame: u in [u0, u1] (mm) along the grain, v in [-w/2, w/2]."""

    key: str            # unique name, e.g. "M12", "M12.2", "S12.1" (splice plate), "N7" (sticker)
    kind: str           # "lamella" | "splice" | "sticker"
    member: int | None
    u0: float
    u1: float
    width: float
    features: list[Feature] = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        return self.u1 - self.u0

    @property
    def outline(self) -> Poly:
        h = self.width / 2
        return Poly.of([[self.u0, -h], [self.u1, -h], [self.u1, h], [self.u0, h]])


@dataclass(frozen=True)
class LamellaOptions:
    """Drawing options (mm). ``splice_len_factor`` x width is the splice plate length."""

    end_allowance: float = 15.0
    max_piece_length: float = 2480.0
    label_height: float | None = None
    splice_len_factor: float = 6.0
    min_piece: float = 100.0
    clearance: float = 2.0


def hole_features(design: DesignMM, member: int, hole_d: float) -> list[Feature]:
    """Holes and slots of ``member`` in strip coordinates (u = arc length from its start)."""
    notched = {n.connection: n for n in design.notches if n.member == member}
    out = []
    for cid in design.members[member].connections:
        c = design.connections[cid]
        if cid in notched:
            n = notched[cid]
            out.append(Feature("HOLES", Slot(n.from_mm, 0.0, n.to_mm, 0.0, hole_d / 2),
                               {"kind": "slot", "connection": cid, "notch": n.index, "member": member,
                                "from_mm": n.from_mm, "to_mm": n.to_mm}))
        else:
            u = c.s_plane_mm[c.index_of(member)]
            out.append(Feature("HOLES", Circle(u, 0.0, hole_d / 2),
                               {"kind": "hole", "connection": cid, "member": member, "u_mm": u}))
    return out


def contact_intervals(design: DesignMM, member: int, hole_d: float, clearance: float) -> list[tuple[float, float]]:
    """Intervals of u (mm) covered by a hole, a slot or the crossing lamella (no splice there)."""
    width = design.width_mm
    out = []
    notched = {n.connection: n for n in design.notches if n.member == member}
    for cid in design.members[member].connections:
        c = design.connections[cid]
        u = c.s_plane_mm[c.index_of(member)]
        lo, hi = u, u
        if cid in notched:
            lo, hi = min(notched[cid].from_mm, notched[cid].to_mm), max(notched[cid].from_mm, notched[cid].to_mm)
        half = max(hole_d / 2, width / (2 * max(math.sin(design.planar_angle(cid)), 0.3)))
        out.append((lo - half - clearance, hi + half + clearance))
    return sorted(out)


def _free(p0: float, p1: float, blocked: list[tuple[float, float]]) -> bool:
    return all(b1 <= p0 or b0 >= p1 for b0, b1 in blocked)


def split_positions(total_lo: float, total_hi: float, blocked, max_len: float, plate: float,
                    min_piece: float) -> tuple[list[float], float]:
    """Joint positions u (mm) so that no piece exceeds ``max_len`` and no plate meets ``blocked``.

    Returns (joints, plate length used). Greedy: each piece as long as the panel allows (so the
    short remainders fill the strips' leftovers in the cutting-stock step).
    """
    total = total_hi - total_lo
    if total <= max_len:
        return [], plate
    for plate_len in (plate, 0.75 * plate, 0.5 * plate, 0.34 * plate):
        for n in range(math.ceil(total / max_len), math.ceil(total / max_len) + 4):
            joints, start, ok = [], total_lo, True
            for k in range(1, n):
                cands = np.arange(start + min_piece, min(start + max_len, total_hi - min_piece) + 1e-9, 1.0)
                cands = [p for p in cands if _free(p - plate_len / 2, p + plate_len / 2, blocked)]
                if not cands:
                    ok = False
                    break
                p = max(cands)  # longest first piece: the short rest packs well with others
                joints.append(float(p))
                start = p
            if ok and total_hi - start <= max_len:
                return joints, plate_len
    raise EggValueError(
        f"cannot place splice joints away from the connections on a {total:.0f} mm lamella with pieces of at "
        f"most {max_len:.0f} mm; use a longer panel (--panel) or a design with fewer connections")


def _label_fits(region, shapes) -> bool:
    return all(not region.intersects(s) for s in shapes)


def _place_text(text: str, u_pref: float, h: float, part: Part, blocked_shapes, direction: int = 1,
                max_shift: float = 400.0):
    """First u near ``u_pref`` (searching along ``direction``) where ``text`` fits; None otherwise."""
    tw, th = text_size(text, h)
    inner = sbox(part.u0 + 1.0, -part.width / 2 + 0.8, part.u1 - 1.0, part.width / 2 - 0.8)
    for shift in np.arange(0.0, max_shift, 1.0):
        u = u_pref + direction * shift
        region = sbox(u, -th / 2 - 0.5, u + tw, th / 2 + 0.5) if direction > 0 else sbox(u - tw, -th / 2 - 0.5, u, th / 2 + 0.5)
        if inner.contains(region) and _label_fits(region, blocked_shapes):
            return (u if direction > 0 else u - tw), tw
    return None


def _shape_geom(shape):
    if isinstance(shape, Circle):
        return Point(shape.cx, shape.cy).buffer(shape.r)
    if isinstance(shape, Slot):
        return LineString([(shape.x0, shape.y0), (shape.x1, shape.y1)]).buffer(shape.r) if (shape.x0, shape.y0) != (shape.x1, shape.y1) else Point(shape.x0, shape.y0).buffer(shape.r)
    from shapely.geometry import Polygon
    return Polygon(shape.points) if shape.closed else LineString(shape.points)


def add_labels(part: Part, conn_labels: bool = True, label_height: float | None = None) -> int:
    """Engrave member/piece id, 'UP' face, direction arrow and connection ids; returns #omitted."""
    h = label_height or min(0.35 * part.width, 6.0)
    gap = 1.0
    blocked = [_shape_geom(f.shape).buffer(gap) for f in part.features if f.layer == "HOLES"]
    omitted = 0
    if conn_labels:
        for f in [f for f in part.features if f.layer == "HOLES"]:
            text = f"C{f.meta['connection']}"
            b = f.shape.bounds()
            placed = False
            for hh in (h, 0.7 * h, 0.5 * h):  # smaller text where connections crowd
                for u_pref, d in ((b[2] + gap, 1), (b[0] - gap, -1)):
                    spot = _place_text(text, u_pref, hh, part, blocked, d, max_shift=3 * hh)
                    if spot:
                        u, tw = spot
                        polys = text_outlines(text, u, 0.0, hh, anchor="left")
                        part.features += [Feature("ENGRAVE", p, {"kind": "label", "text": text}) for p in polys]
                        blocked.append(sbox(u, -hh / 2, u + tw, hh / 2).buffer(gap))
                        placed = True
                        break
                if placed:
                    break
            omitted += not placed
    name = part.info.get("label", part.key)
    text = f"{name} UP"
    for hh in (h, 0.7 * h, 0.5 * h):
        roomy = [b.buffer(0.4 * hh) for b in blocked]  # keep the member label apart from connection ids
        spot = _place_text(text, part.u0 + 3.0, hh, part, roomy, 1, max_shift=max(part.length - 10, 1))
        if spot:
            break
    if spot:
        u, tw = spot
        part.features += [Feature("ENGRAVE", p, {"kind": "label", "text": text}) for p in text_outlines(text, u, 0.0, hh, anchor="left")]
        blocked.append(sbox(u, -hh / 2, u + tw, hh / 2).buffer(gap))
        spot2 = _place_text("-->", u + tw + 2 * gap, hh, part, blocked, 1, max_shift=max(part.length - 10, 1))
        if spot2:
            ua, alen = spot2  # the arrow takes the free box found for a "-->" of this height
            part.features.append(Feature("ENGRAVE", arrow_outline(ua + alen / 2, 0.0, alen, 0.8 * hh), {"kind": "arrow", "text": "direction"}))
        else:
            omitted += 1
    else:
        omitted += 1
    return omitted


def build_lamellas(design: DesignMM, hole_d: float, opts: LamellaOptions) -> tuple[list[Part], list[Part], dict]:
    """Pieces of every member and the splice plates; returns (pieces, plates, stats)."""
    width = design.width_mm
    pieces, plates = [], []
    omitted = 0
    for mid in sorted(design.members):
        m = design.members[mid]
        holes = hole_features(design, mid, hole_d)
        lo, hi = -opts.end_allowance, m.length_mm + opts.end_allowance
        blocked = contact_intervals(design, mid, hole_d, opts.clearance)
        joints, plate_len = split_positions(lo, hi, blocked, opts.max_piece_length,
                                            opts.splice_len_factor * width, opts.min_piece)
        bounds = [lo, *joints, hi]
        n = len(bounds) - 1
        for k in range(n):
            key = f"M{mid}" if n == 1 else f"M{mid}.{k + 1}"
            part = Part(key=key, kind="lamella", member=mid, u0=bounds[k], u1=bounds[k + 1], width=width,
                        info={"label": key if n == 1 else f"M{mid} {k + 1}/{n}", "piece": k + 1, "pieces": n,
                              "joint_start": k > 0, "joint_end": k < n - 1})
            part.features = [f for f in holes if bounds[k] <= f.shape.bounds()[0] and f.shape.bounds()[2] <= bounds[k + 1]]
            omitted += add_labels(part, label_height=opts.label_height)
            pieces.append(part)
        for k, p in enumerate(joints):
            key = f"S{mid}.{k + 1}"
            plate = Part(key=key, kind="splice", member=mid, u0=-plate_len / 2, u1=plate_len / 2, width=width,
                         info={"label": f"S{mid}.{k + 1}", "joint_u_mm": p, "between": [f"M{mid}.{k + 1}", f"M{mid}.{k + 2}"]})
            omitted += add_labels(plate, conn_labels=False, label_height=opts.label_height)
            plates.append(plate)
    total = sum(p.length for p in pieces)
    if width > 0 and any(p.length > opts.max_piece_length + 1e-6 for p in pieces):
        raise EggValueError("internal: a lamella piece is longer than the panel")  # pragma: no cover
    return pieces, plates, {"labels_omitted": omitted, "total_length_mm": total, "pieces": len(pieces),
                            "splice_plates": len(plates)}
