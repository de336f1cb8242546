"""PTFE stickers, one per notch, covering the lamella-to-lamella contact area (SCF 2020, Sec. 4:
"For every notch an individual PTFE-sticker was laser-cut from an adhesive foil").

A sticker sits on the notched lamella, in that lamella's frame (u = arc length along the member,
mm). Two strips of width w crossing at angle theta overlap in a rhombus whose extent along the
member is w (1 + |cos theta|) / sin theta; the connection slides from ``from`` to ``to``, so the
sticker spans [min(from, to) - e/2, max(from, to) + e/2] plus a margin. It is the lamella width
minus an inset, with the notch slot cut out (slightly wider) so the screw and shell pass.
"""

from __future__ import annotations

import math

import numpy as np

from egg.contracts.design import DesignMM

from .geometry import Feature, Slot
from .labels import text_outlines, text_size
from .lamellas import Part

MIN_ANGLE = math.radians(25.0)


def _surface_tangent(pts: np.ndarray, s_m: float) -> np.ndarray | None:
    """Unit tangent of the polyline ``pts`` (n, 3) m at arc length ``s_m`` (m)."""
    if pts.ndim != 2 or len(pts) < 2:
        return None
    seg = np.diff(pts, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(seg, axis=1))])
    i = int(np.clip(np.searchsorted(cum, s_m) - 1, 0, len(seg) - 1))
    n = np.linalg.norm(seg[i])
    return seg[i] / n if n > 0 else None


def crossing_angle(design: DesignMM, connection: int) -> float:
    """The smaller of the planar and the surface crossing angle (rad), at least 25 deg."""
    angles = [design.planar_angle(connection)]
    c = design.connections[connection]
    tang = [_surface_tangent(np.asarray(design.design.member(mid).surface, float), c.s_mm[k] / 1000.0)
            for k, mid in enumerate(c.members)]
    if all(t is not None for t in tang):
        angles.append(math.acos(min(1.0, abs(float(np.dot(tang[0], tang[1]))))))
    return max(MIN_ANGLE, min(angles))


def build_stickers(design: DesignMM, hole_d: float, inset: float = 0.5, margin: float = 1.0,
                   slot_clearance: float = 0.5) -> list[Part]:
    """One :class:`Part` (kind ``sticker``) per notch, in the notched member's u frame (mm)."""
    w = design.width_mm
    out = []
    for n in design.notches:
        theta = crossing_angle(design, n.connection)
        extent = w * (1 + abs(math.cos(theta))) / math.sin(theta)
        lo, hi = min(n.from_mm, n.to_mm), max(n.from_mm, n.to_mm)
        u0, u1 = lo - extent / 2 - margin, hi + extent / 2 + margin
        width = w - 2 * inset
        key = f"N{n.index}"
        part = Part(key=key, kind="sticker", member=n.member, u0=u0, u1=u1, width=width,
                    info={"notch": n.index, "connection": n.connection, "member": n.member,
                          "face": "top" if design.members[n.member].family == 0 else "bottom",
                          "from_mm": n.from_mm, "to_mm": n.to_mm, "angle_deg": math.degrees(theta)})
        part.features.append(Feature("HOLES", Slot(n.from_mm, 0.0, n.to_mm, 0.0, hole_d / 2 + slot_clearance),
                                     {"kind": "sticker_slot", "notch": n.index, "connection": n.connection}))
        text = f"N{n.index}"
        edge = hole_d / 2 + slot_clearance + 1.0
        for h in (min(0.3 * width, 3.0), min(0.2 * width, 2.0)):
            tw, _ = text_size(text, h)
            if u1 - (hi + edge) > tw + 1.0:      # after the slot
                x, anchor = hi + edge, "left"
            elif (lo - edge) - u0 > tw + 1.0:    # before the slot
                x, anchor = lo - edge, "right"
            else:
                continue
            part.features += [Feature("ENGRAVE", p, {"kind": "label", "text": text})
                              for p in text_outlines(text, x, 0.0, h, anchor=anchor)]
            break
        else:
            part.info["unlabelled"] = True
        out.append(part)
    return out
