"""Small hand-built designs that follow CONTRACTS.md (egg.design/1), for tests and benchmarks.

A flat parallelogram grid: family 0 runs along e0 = (1, 0), family 1 along
e1 = (cos alpha, sin alpha). The "surface" is the plane z = 0, but inner connections get a
surface arc position ``s`` shifted from ``s_plane`` by a smooth made-up amount so that notches
exist (a real layout gets them from the geodesics). Lengths in metres, like design.json.
"""

from __future__ import annotations

import math

import numpy as np


def grid_design(n_g: int = 5, n_h: int = 6, spacing: float = 0.25, alpha: float = math.radians(75),
                width: float = 0.03, thickness: float = 0.003, material: str = "poplar-plywood",
                notch_amp: float = 0.012, tolerance: float = 0.001, tilt_deg: float = 20.0,
                overhang: float = 0.0) -> dict:
    """An egg.design/1 dict of an ``n_g`` x ``n_h`` grid (metres, radians)."""
    e0 = np.array([1.0, 0.0])
    e1 = np.array([math.cos(alpha), math.sin(alpha)])
    len_g = (n_h - 1) * spacing + 2 * overhang
    len_h = (n_g - 1) * spacing + 2 * overhang
    members, connections, notches = [], [], []
    for i in range(n_g):
        start = i * spacing * e1 - overhang * e0
        members.append({"id": i, "family": 0, "boundary": i in (0, n_g - 1), "length": len_g,
                        "plane": [start.tolist(), (start + len_g * e0).tolist()],
                        "connections": [i * n_h + j for j in range(n_h)]})
    for j in range(n_h):
        start = j * spacing * e0 - overhang * e1
        members.append({"id": n_g + j, "family": 1, "boundary": j in (0, n_h - 1), "length": len_h,
                        "plane": [start.tolist(), (start + len_h * e1).tolist()],
                        "connections": [i * n_h + j for i in range(n_g)]})
    for m in members:
        (x0, y0), (x1, y1) = m["plane"]
        m["surface"] = [[x0, y0, 0.0], [x1, y1, 0.0]]
    for i in range(n_g):
        for j in range(n_h):
            cid = i * n_h + j
            p = i * spacing * e1 + j * spacing * e0
            sp = [j * spacing + overhang, i * spacing + overhang]
            boundary = i in (0, n_g - 1) or j in (0, n_h - 1)
            s = list(sp)
            if not boundary:
                s[0] += notch_amp * math.sin(1.3 * i + 0.7 * j + 0.4)
                s[1] += notch_amp * math.cos(0.9 * i - 1.1 * j + 0.2)
            connections.append({"id": cid, "members": [i, n_g + j], "point": [p[0], p[1], 0.0],
                                "point_plane": p.tolist(), "s": s, "s_plane": sp, "boundary": boundary,
                                "normal": [0.0, 0.0, 1.0]})
            if not boundary:
                for k, mid in enumerate((i, n_g + j)):
                    if abs(s[k] - sp[k]) > tolerance:
                        notches.append({"connection": cid, "member": mid, "from": sp[k], "to": s[k]})
    corners = [0, n_h - 1, n_g * n_h - 1, (n_g - 1) * n_h]
    supports = []
    for k, cid in enumerate(corners):
        t, phi = math.radians(tilt_deg) * (0.5 + 0.5 * k / 3), k * math.pi / 2 + 0.3
        normal = [math.sin(t) * math.cos(phi), math.sin(t) * math.sin(phi), math.cos(t)]
        supports.append({"connection": cid, "point": connections[cid]["point"], "normal": normal})
    pts = np.array([c["point"] for c in connections])
    lo, hi = pts.min(0), pts.max(0)
    verts = [[lo[0], lo[1], 0.0], [hi[0], lo[1], 0.0], [hi[0], hi[1], 0.0], [lo[0], hi[1], 0.0]]
    return {
        "schema": "egg.design/1", "units": "m", "version": "synthetic",
        "surface": {"path": "synthetic:plane", "sha256": "", "vertices": verts, "faces": [[0, 1, 2], [0, 2, 3]]},
        "corners": [connections[c]["point"] for c in corners], "alpha": alpha, "alpha_range": [alpha - 0.1, alpha + 0.1],
        "members": members, "connections": connections, "notches": notches, "supports": supports,
        "lamella": {"width": width, "thickness": thickness, "material": material},
        "notch_tolerance": tolerance,
    }
