"""Built-in example surfaces, made procedurally (no downloads), in metres.

Each example is a design surface plus the patch corners and member counts a designer would
start from. ``egg examples`` lists them; ``egg layout example:NAME`` uses them.

- ``pavilion``: two bumps over a 0.85 x 0.57 m footprint, 0.15 m high, shaped like the desktop
  model of SCF 2020 (Figure 1, left).
- ``saddle``: the hyperbolic paraboloid z = (x^2 - y^2) / (2 R), negative K = -1/R^2 at the centre.
- ``dome``: a spherical cap of radius 1 m (constant K = 1 m^-2); the sides are great circles.
- ``archway``: an arch over a passage whose crown rises towards both ends (negative K).
- ``peak``: a central peak that no shortest geodesic between opposite sides crosses.
- ``cylinder``: a developable half-cylinder, useful to see the criterion degenerate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import EggValueError


@dataclass(frozen=True)
class Example:
    name: str
    description: str
    #: (nu, nv) -> (u, v) grid mapped to 3D points
    shape: Callable[[np.ndarray, np.ndarray], np.ndarray]
    #: parameter rectangle (u0, u1, v0, v1) and default grid resolution (nu, nv)
    domain: tuple[float, float, float, float]
    resolution: tuple[int, int]
    #: default patch corners (4 points in metres, in order around the patch)
    corners: tuple[tuple[float, float, float], ...]
    members: tuple[int, int] = (12, 12)


def _height(fn):
    def shape(u, v):
        return np.stack([u, v, fn(u, v)], axis=-1)

    return shape


def _bumps(u, v):
    # Two elliptic Gaussian bumps (the second 10% lower) over the patch [0, 0.85] x [0, 0.57],
    # broad enough that pi/sqrt(K_max) exceeds the members.
    sx, sy = 0.17, 0.20
    return np.exp(-((u - 0.25) ** 2 / (2 * sx**2) + (v - 0.285) ** 2 / (2 * sy**2))) + 0.9 * np.exp(
        -((u - 0.60) ** 2 / (2 * sx**2) + (v - 0.285) ** 2 / (2 * sy**2)))


_BUMPS_MAX = float(_bumps(*np.meshgrid(np.linspace(0, 0.85, 341), np.linspace(0, 0.57, 229))).max())


def _pavilion(u, v):
    """Height (m) of the pavilion: the bumps scaled to a 0.15 m peak."""
    return 0.15 * _bumps(u, v) / _BUMPS_MAX


def _saddle(u, v, radius=1.0):
    return (u**2 - v**2) / (2 * radius)


def _dome(u, v, radius=1.0):
    # Spherical cap through (u, v) angles: u is longitude, v latitude (radians), radius 1 m.
    return np.stack([radius * np.cos(v) * np.sin(u), radius * np.sin(v),
                     radius * np.cos(v) * np.cos(u) - radius * 0.6], axis=-1)


def _archway(u, v):
    span, rise = 0.5, 0.45
    crown = rise * (1 + 0.35 * (v / 0.45) ** 2)
    return np.stack([u, v, crown * np.cos(0.5 * np.pi * u / span)], axis=-1)


def _peak(u, v):
    return 0.15 * np.exp(-(u**2 + v**2) / (2 * 0.1**2))


def _cylinder(u, v, radius=0.4):
    return np.stack([radius * np.sin(u), v, radius * np.cos(u)], axis=-1)


def _sphere_point(lon, lat, radius=1.0):
    return tuple(float(c) for c in _dome(np.array(lon), np.array(lat), radius))


EXAMPLES = {
    "pavilion": Example(
        "pavilion", "two bumps over 0.85 x 0.57 m, 0.15 m high (the SCF 2020 desktop model)",
        _height(_pavilion), (-0.05, 0.90, -0.05, 0.62), (192, 136),
        ((0.0, 0.0, 0.0), (0.85, 0.0, 0.0), (0.85, 0.57, 0.0), (0.0, 0.57, 0.0))),
    "saddle": Example(
        "saddle", "hyperbolic paraboloid z = (x^2 - y^2) / 2 m, 1 x 1 m",
        _height(_saddle), (-0.5, 0.5, -0.5, 0.5), (161, 161),
        ((-0.4, -0.4, 0.0), (0.4, -0.4, 0.0), (0.4, 0.4, 0.0), (-0.4, 0.4, 0.0))),
    "dome": Example(
        "dome", "spherical cap, radius 1 m (K = 1 m^-2), great-circle sides",
        _dome, (-0.55, 0.55, -0.55, 0.55), (161, 161),
        tuple(_sphere_point(lon, lat) for lon, lat in ((-0.4, -0.4), (0.4, -0.4), (0.4, 0.4), (-0.4, 0.4)))),
    "archway": Example(
        "archway", "an arch of 1 m span whose crown rises towards both ends (negative K)",
        _archway, (-0.5, 0.5, -0.45, 0.45), (161, 145),
        ((-0.45, -0.4, 0.0), (0.45, -0.4, 0.0), (0.45, 0.4, 0.0), (-0.45, 0.4, 0.0))),
    "peak": Example(
        "peak", "a central peak (0.15 m high) that shortest geodesics avoid: `egg check` shows the gap",
        _height(_peak), (-0.5, 0.5, -0.5, 0.5), (141, 141),
        ((-0.45, -0.45, 0.0), (0.45, -0.45, 0.0), (0.45, 0.45, 0.0), (-0.45, 0.45, 0.0)), (12, 12)),
    "cylinder": Example(
        "cylinder", "half-cylinder of radius 0.4 m: developable, so no EGG layout exists",
        _cylinder, (-1.3, 1.3, -0.5, 0.5), (161, 81),
        ((-0.4 * np.sin(1.0), -0.4, 0.4 * np.cos(1.0)), (0.4 * np.sin(1.0), -0.4, 0.4 * np.cos(1.0)),
         (0.4 * np.sin(1.0), 0.4, 0.4 * np.cos(1.0)), (-0.4 * np.sin(1.0), 0.4, 0.4 * np.cos(1.0)))),
}
# fix the archway corners onto the surface (z from the shape)
for _name in ("archway",):
    _ex = EXAMPLES[_name]
    _pts = tuple(tuple(float(c) for c in _ex.shape(np.array(p[0]), np.array(p[1]))) for p in _ex.corners)
    EXAMPLES[_name] = Example(_ex.name, _ex.description, _ex.shape, _ex.domain, _ex.resolution, _pts, _ex.members)


def get(name: str) -> Example:
    if name not in EXAMPLES:
        raise EggValueError(f"unknown example {name!r}; choose one of {', '.join(EXAMPLES)} (see `egg examples`)")
    return EXAMPLES[name]


def grid_mesh(shape, domain, resolution):
    """Triangulate a parametric surface over a rectangle: ``(vertices (n,3), faces (m,3))``.

    Quads are split along alternating diagonals so the mesh has no preferred direction.
    """
    nu, nv = resolution
    u, v = np.meshgrid(np.linspace(domain[0], domain[1], nu), np.linspace(domain[2], domain[3], nv), indexing="ij")
    vertices = shape(u, v).reshape(-1, 3)
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    flip = ((np.arange(nu - 1)[:, None] + np.arange(nv - 1)[None, :]) % 2).astype(bool)
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    faces = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    return vertices, faces


def mesh(name: str, resolution: tuple[int, int] | None = None):
    """Vertices and faces of example ``name`` (optionally at another grid resolution)."""
    ex = get(name)
    return grid_mesh(ex.shape, ex.domain, resolution or ex.resolution)
