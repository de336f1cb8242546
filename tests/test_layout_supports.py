"""Supports from the fitted normal curvature (issue 12, item 4): on an irregular mesh of a
Gaussian bump z = A exp(-r^2 / S^2) the support of the boundary member over the bump lands on
the connection where the analytic normal curvature is largest, and the fitted value there
agrees with the closed form."""

import numpy as np
import pytest

from egg import curvature, layout, polylines, surface
from egg import supports as sup

A, S, CENTRE = 0.06, 0.15, (0.35, 0.08)  # a bump beside side 0 (y = 0) of the patch [0, 1] x [0, 0.8]


def _height(x, y):
    return A * np.exp(-((x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2) / S**2)


def _normal_curvature(p, t):
    """|kappa_n| = |II(t, t)| / I(t, t) of the graph z = h(x, y) at points ``p`` along ``t``:
    II = (h_xx tx^2 + 2 h_xy tx ty + h_yy ty^2) / sqrt(1 + h_x^2 + h_y^2) (do Carmo 3.3)."""
    x, y, e = p[:, 0] - CENTRE[0], p[:, 1] - CENTRE[1], _height(p[:, 0], p[:, 1])
    hx, hy = -2 * x / S**2 * e, -2 * y / S**2 * e
    hxx, hyy = (4 * x * x / S**4 - 2 / S**2) * e, (4 * y * y / S**4 - 2 / S**2) * e
    hxy = 4 * x * y / S**4 * e
    second = (hxx * t[:, 0] ** 2 + 2 * hxy * t[:, 0] * t[:, 1] + hyy * t[:, 1] ** 2) / np.sqrt(1 + hx * hx + hy * hy)
    return np.abs(second / np.einsum("ij,ij->i", t, t))


def _irregular_bump(nx=111, ny=91, jitter=0.35, seed=0):
    """The bump on a grid whose vertices are moved by up to ``jitter`` of a grid step (slivers)."""
    u, w = np.meshgrid(np.linspace(-0.05, 1.05, nx), np.linspace(-0.05, 0.85, ny))
    step = 1.1 / (nx - 1)
    rng = np.random.default_rng(seed)
    u, w = u + jitter * step * rng.uniform(-1, 1, u.shape), w + jitter * step * rng.uniform(-1, 1, w.shape)
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return surface.from_arrays(np.stack([u.ravel(), w.ravel(), _height(u, w).ravel()], axis=1),
                               np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]))


def test_issue12_support_lands_on_the_analytic_curvature_maximum_of_a_bump():
    surf = _irregular_bump()
    corners = [(x, y, float(_height(x, y))) for x, y in ((0, 0), (1, 0), (1, 0.8), (0, 0.8))]
    result = layout.layout(surf, corners, members=(12, 12))
    chosen = {s.connection for s in result.supports}
    radius = curvature.fit_radius(surf, float(result.check.patch.lengths.mean()))
    side0 = max((m for m in result.members if m.boundary), key=lambda m: np.ptp(m.surface[:, 2]))
    on = sorted((c.s[0] if c.g == side0.id else c.s[1], c.id, tuple(c.point))
                for c in result.connections if side0.id in (c.g, c.h))
    s = np.array([x for x, _, _ in on])
    points = np.array([p for _, _, p in on])
    _, seg = polylines.point_at(side0.surface, s)
    tangent = side0.surface[seg + 1] - side0.surface[seg]
    analytic = _normal_curvature(points, tangent)
    top = 1 + int(np.argmax(analytic[1:-1]))  # the inner connection of largest analytic curvature
    assert on[top][1] in chosen
    assert [cid for k, (_, cid, _) in enumerate(on) if 0 < k < len(on) - 1 and cid in chosen] == [on[top][1]]
    fitted = sup.curvature_along(side0.surface, s, surf.normals_at(points), radius)
    assert fitted[top] == pytest.approx(analytic[top], rel=0.1)
    assert np.max(np.abs(fitted - analytic)) < 0.1 * analytic[top]
