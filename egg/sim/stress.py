"""Peak bending stress per lamella, sigma = E kappa h / 2 (SCF 2020, Section 5, eq. for sigma_B).

kappa is the pointwise curvature about the easy axis, the integrated vertex curvature kappa1
divided by the Voronoi length. The in-plane bending stress E kappa2 w / 2 is reported too
(geodesic lamellas have almost none); a lamella "breaks" when its peak stress sigma exceeds the
material's bending strength.
"""

from __future__ import annotations

import numpy as np

from .energy import frame_at
from .rods import bend_twist_state


def vertex_curvatures(system, z: np.ndarray, frames) -> np.ndarray:
    """(b, 2) pointwise curvatures (1/m) about the easy and stiff axes at interior vertices."""
    fr = frame_at(system, z, frames)
    st = bend_twist_state(fr["t"], fr["length"], fr["m1"], fr["m2"], system.bend_edges)
    return st["kappa"] / system.voronoi[:, None]


def member_stresses(system, z, frames, names=None) -> list[dict]:
    """Per rod: peak sigma (Pa) easy-axis and in-plane, strength, utilisation, breaks."""
    kappa = vertex_curvatures(system, z, frames)
    out = []
    start = 0
    for r, (v0, nv) in enumerate(system.rod_vertices):
        nb = max(nv - 2, 0)
        k = kappa[start:start + nb]
        start += nb
        sec = system.sections[r]
        sig = sec.E * np.abs(k[:, 0]) * sec.thickness / 2 if nb else np.zeros(0)
        sig2 = sec.E * np.abs(k[:, 1]) * sec.width / 2 if nb else np.zeros(0)
        peak = float(sig.max()) if nb else 0.0
        strength = float(sec.bending_strength)
        out.append({
            "member": names[r] if names is not None else r,
            "sigma_max": peak,
            "sigma_in_plane_max": float(sig2.max()) if nb else 0.0,
            "kappa_max": float(np.abs(k[:, 0]).max()) if nb else 0.0,
            "strength": strength,
            "utilisation": peak / strength if np.isfinite(strength) else 0.0,
            "breaks": bool(peak > strength),
        })
    return out


def vertex_stress(system, z, frames) -> np.ndarray:
    """(n,) easy-axis bending stress (Pa) at every vertex (0 at rod ends), for pictures."""
    kappa = vertex_curvatures(system, z, frames)
    sig = np.zeros(system.n_vertices)
    E = np.array([system.sections[r].E for r in range(len(system.sections))])
    h = np.array([system.sections[r].thickness for r in range(len(system.sections))])
    rod_of_vertex = np.concatenate([np.full(nv, r) for r, (_, nv) in enumerate(system.rod_vertices)])
    mid = system.bends[:, 1]
    sig[mid] = E[rod_of_vertex[mid]] * np.abs(kappa[:, 0]) * h[rod_of_vertex[mid]] / 2
    return sig
