"""The planar patch: a planar quad with straight sides of the geodesic side lengths.

With the four side lengths fixed, the quad has one degree of freedom, the angle alpha_bar at
corner 0 between side 0 and side 3 (SCF 2020, Section 3.2; ``alpha`` in design.json). Corner 0
sits at the origin and side 0 runs along +x; the quad is counter-clockwise.
"""

from __future__ import annotations

import numpy as np


def corners(lengths: np.ndarray, alpha) -> np.ndarray:
    """Planar corners ``(..., 4, 2)`` for side lengths ``(4,)`` (m) and angles ``alpha`` (rad).

    Returns NaN where no convex quad with these sides and angle exists.
    """
    l0, l1, l2, l3 = lengths
    alpha = np.asarray(alpha, dtype=float)
    p0 = np.zeros(alpha.shape + (2,))
    p1 = np.broadcast_to(np.array([l0, 0.0]), p0.shape).copy()
    p3 = np.stack([l3 * np.cos(alpha), l3 * np.sin(alpha)], axis=-1)
    # corner 2: intersection of the circles |p - p1| = l1 and |p - p3| = l2, on the far side
    d_vec = p3 - p1
    d = np.linalg.norm(d_vec, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (l1**2 - l2**2 + d**2) / (2 * d)
        h = np.sqrt(l1**2 - a**2)
        e = d_vec / d[..., None]
        perp = np.stack([e[..., 1], -e[..., 0]], axis=-1)  # right of p1 -> p3, away from p0
        p2 = p1 + a[..., None] * e + h[..., None] * perp
    quad = np.stack([p0, p1, p2, p3], axis=-2)
    quad[~is_convex(quad)] = np.nan
    return quad


def is_convex(quad: np.ndarray) -> np.ndarray:
    """True where the quad ``(..., 4, 2)`` is strictly convex and counter-clockwise."""
    edges = np.roll(quad, -1, axis=-2) - quad
    nxt = np.roll(edges, -1, axis=-2)
    cross = edges[..., 0] * nxt[..., 1] - edges[..., 1] * nxt[..., 0]
    with np.errstate(invalid="ignore"):
        return np.all(cross > 0, axis=-1)


#: smallest planar corner angle of a usable grid (rad): below it lamellas run nearly parallel
MIN_CORNER_ANGLE = np.radians(20.0)
#: largest planar corner angle of a usable grid (rad): above it the two members meeting at the
#: corner run nearly straight on, and the grid's corner folds flat (the mirror of the lower limit)
MAX_CORNER_ANGLE = np.pi - MIN_CORNER_ANGLE


def corner_angles(quad: np.ndarray) -> np.ndarray:
    """Interior angles ``(..., 4)`` of a convex counter-clockwise quad (rad)."""
    out = np.roll(quad, -1, axis=-2) - quad
    back = np.roll(quad, 1, axis=-2) - quad
    cross = out[..., 0] * back[..., 1] - out[..., 1] * back[..., 0]
    return np.arctan2(cross, np.sum(out * back, axis=-1))


def usable(quads: np.ndarray, min_angle: float = MIN_CORNER_ANGLE, max_angle: float = MAX_CORNER_ANGLE) -> np.ndarray:
    """True where the quads ``(..., 4, 2)`` exist (convex) and every corner angle lies in
    [``min_angle``, ``max_angle``] (rad)."""
    with np.errstate(invalid="ignore"):
        angles = corner_angles(quads)
        return np.isfinite(quads[..., 2, 0]) & np.all((angles >= min_angle) & (angles <= max_angle), axis=-1)


def alpha_range(lengths: np.ndarray, samples: int = 2001, min_angle: float = MIN_CORNER_ANGLE) -> tuple[float, float]:
    """The interval of alpha (rad) for which the planar quad exists, is convex and has no
    corner angle below ``min_angle`` (the range the feasibility scan samples; the scan applies
    the upper limit too, through :func:`usable`)."""
    alphas = np.linspace(1e-4, np.pi - 1e-4, samples)
    ok = usable(corners(lengths, alphas), min_angle, np.pi)
    if not ok.any():
        return (np.nan, np.nan)
    return float(alphas[ok][0]), float(alphas[ok][-1])


def diagonals(quad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar diagonals (e_bar, f_bar): corner 0 to 2 and corner 1 to 3 (m)."""
    e = np.linalg.norm(quad[..., 2, :] - quad[..., 0, :], axis=-1)
    f = np.linalg.norm(quad[..., 3, :] - quad[..., 1, :], axis=-1)
    return e, f


def area(quad: np.ndarray) -> np.ndarray:
    """Area of the quad (m^2), shoelace formula."""
    x, y = quad[..., 0], quad[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)
