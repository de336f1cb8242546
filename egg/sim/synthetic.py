"""Synthetic designs in the egg.design/1 form, built without the layout engine.

A grid on a circular cylinder (a developable surface): geodesics are straight lines of the
unrolled plane, so two families of lines at +-45 degrees in the unrolled plane are an exact
elastic geodesic grid whose planar state is the unrolled one (s = s_plane, no notches needed).
Used by the tests, the benchmarks and as a stand-in when no layout is at hand.
"""

from __future__ import annotations

import numpy as np

from .. import __version__


def cylinder_mesh(radius: float, width: float, n: int = 41):
    """Triangle mesh of the cylinder patch (axis y, crown at z = 0), metres."""
    half = 0.75 * width
    a = np.linspace(-half, half, n)
    y = np.linspace(-half, half, n)
    A, Y = np.meshgrid(a, y, indexing="ij")
    verts = np.stack([radius * np.sin(A / radius), Y, radius * (np.cos(A / radius) - 1.0)], -1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    q = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return verts, faces


def _to_surface(p, q, radius, width):
    a = (p - q) / np.sqrt(2.0)
    y = (p + q) / np.sqrt(2.0) - width / np.sqrt(2.0)
    pts = np.stack([radius * np.sin(a / radius), y, radius * (np.cos(a / radius) - 1.0)], -1)
    nrm = np.stack([np.sin(a / radius), 0 * a, np.cos(a / radius)], -1)
    return pts, nrm


def cylinder_design(n_members: int = 6, width: float = 0.4, radius: float = 0.35,
                    lamella_width: float = 0.01, thickness: float = 0.001,
                    material: str = "poplar-plywood", points: int = 41,
                    notch_slack: float = 0.0) -> dict:
    """A square grid of n_members x n_members lamellas of length ``width`` on a cylinder.

    ``notch_slack`` (m) > 0 adds notches of that length on every inner connection of family 1
    (the hole sits ``notch_slack`` before the surface position), to exercise sliding.
    """
    n = n_members
    grid = np.linspace(0.0, width, n)
    members, connections, notches = [], [], []
    for fam in (0, 1):
        for i in range(n):
            par = np.linspace(0.0, width, points)
            p, q = (par, np.full_like(par, grid[i])) if fam == 0 else (np.full_like(par, grid[i]), par)
            pts, _ = _to_surface(p, q, radius, width)
            mid = fam * n + i
            conns = [i * n + j for j in range(n)] if fam == 0 else [j * n + i for j in range(n)]
            members.append({
                "id": mid, "family": fam, "boundary": i in (0, n - 1), "length": width,
                "surface": pts.tolist(), "plane": [[0.0, grid[i]], [width, grid[i]]] if fam == 0 else [[grid[i], 0.0], [grid[i], width]],
                "connections": conns,
            })
    for i in range(n):
        for j in range(n):
            cid = i * n + j
            pt, nrm = _to_surface(np.array([grid[j]]), np.array([grid[i]]), radius, width)
            boundary = i in (0, n - 1) or j in (0, n - 1)
            s = [float(grid[j]), float(grid[i])]
            s_plane = list(s)
            if notch_slack > 0 and not boundary:
                s_plane[1] = s[1] - notch_slack
                notches.append({"connection": cid, "member": n + j, "from": s_plane[1], "to": s[1]})
            connections.append({
                "id": cid, "members": [i, n + j], "point": pt[0].tolist(), "point_plane": [s[0], s[1]],
                "s": s, "s_plane": s_plane, "boundary": boundary, "normal": nrm[0].tolist(),
            })
    verts, faces = cylinder_mesh(radius, width)
    corners_ids = [0, n - 1, n * n - 1, (n - 1) * n]
    low = [c for c in connections if c["boundary"] and c["point"][2] < -0.5 * radius * (1 - np.cos(width / np.sqrt(2) / radius))]
    support_ids = sorted(set(corners_ids) | {c["id"] for c in low})
    supports = [{"connection": cid, "point": connections[cid]["point"], "normal": connections[cid]["normal"]}
                for cid in support_ids]
    return {
        "schema": "egg.design/1", "version": __version__, "units": "m",
        "surface": {"path": "synthetic:cylinder", "sha256": "", "vertices": verts.tolist(), "faces": faces.tolist()},
        "corners": [connections[c]["point"] for c in corners_ids],
        "alpha": np.pi / 2, "alpha_range": [np.pi / 2, np.pi / 2],
        "members": members, "connections": connections, "notches": notches, "supports": supports,
        "lamella": {"width": lamella_width, "thickness": thickness, "material": material},
        "notch_tolerance": 0.0005,
    }
