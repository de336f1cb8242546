"""Polylines on the surface: arc length, points at arc length, nearest points, crossings.

Every geodesic in the toolkit is a polyline ``(n, 3) float, metres`` whose points lie on the mesh
(on edges or vertices, as geometry-central returns them), so two consecutive points share a face.
Two such polylines cross where one passes from one side of the other to the other side; the
side is the sign of the offset along the in-surface normal ``b = n x t`` of the nearest segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


def arclength(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``(n,)`` of a polyline ``(n, d)``, starting at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def length(points: np.ndarray) -> float:
    """Total length of a polyline (m)."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def point_at(points: np.ndarray, s: np.ndarray | float, cum: np.ndarray | None = None):
    """Points at arc lengths ``s`` (clamped to the polyline) and the segment index of each."""
    cum = arclength(points) if cum is None else cum
    s = np.clip(np.asarray(s, dtype=float), 0.0, cum[-1])
    seg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(points) - 2)
    span = np.maximum(cum[seg + 1] - cum[seg], 1e-300)
    t = ((s - cum[seg]) / span)[..., None]
    return points[seg] * (1 - t) + points[seg + 1] * t, seg


def truncate(points: np.ndarray, seg: int, end: np.ndarray) -> np.ndarray:
    """The polyline up to ``end``, which lies on segment ``seg`` (``points[seg]..points[seg+1]``)."""
    return np.vstack([points[: seg + 1], end[None, :]])


def reverse(points: np.ndarray) -> np.ndarray:
    return points[::-1].copy()


@dataclass
class SidedCurve:
    """A polyline on the surface that can tell on which side of it a point lies.

    ``inward`` is the unit in-surface normal of each segment, ``(n-1, 3)``: positive offsets
    are on its side. A ``closed`` curve repeats its first point at the end. Built by
    :func:`sided_curve`.
    """

    points: np.ndarray
    cum: np.ndarray
    inward: np.ndarray
    tree: cKDTree
    closed: bool = False

    @property
    def longest(self) -> float:
        """The longest segment (m)."""
        return float(np.max(np.diff(self.cum), initial=0.0))

    def project(self, query: np.ndarray, reach: float = np.inf):
        """Nearest points of the curve to ``query (k, 3)``.

        Returns ``(s, distance, offset)``: arc length of the nearest point, distance to it and
        the signed offset along ``inward`` (the side). Points whose nearest curve point (vertex)
        is ``reach`` (m) or farther are not projected: ``s`` NaN, ``distance`` inf, ``offset`` 0.
        """
        k = len(query)
        s, d, off = np.full(k, np.nan), np.full(k, np.inf), np.zeros(k)
        _, j = self.tree.query(query, distance_upper_bound=reach)
        near = j < len(self.points)
        if near.all():
            return self._project(query, j)
        if near.any():
            s[near], d[near], off[near] = self._project(query[near], j[near])
        return s, d, off

    def _project(self, query: np.ndarray, j: np.ndarray):
        """:meth:`project` of points whose nearest curve vertices are ``j``."""
        pts, n = self.points, len(self.points)
        if self.closed:  # the segments before and after vertex j, around the loop
            j = j % (n - 1)
            seg = np.concatenate([(j - 1) % (n - 1), j])
        else:
            seg = np.concatenate([np.clip(j - 1, 0, n - 2), np.clip(j, 0, n - 2)])
        q = np.concatenate([query, query])
        a = pts[seg]
        ab = pts[seg + 1] - a
        aq = q - a
        t = np.clip((aq * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
        rel = aq - t[:, None] * ab
        d = np.sqrt((rel * rel).sum(1))
        k = len(query)
        pick = np.where(d[:k] <= d[k:], np.arange(k), np.arange(k, 2 * k))
        s = self.cum[seg] + t * (self.cum[seg + 1] - self.cum[seg])
        off = (rel * self.inward[seg]).sum(1)[pick]
        # nearest point at a vertex shared by both candidate segments: the side is decided by
        # the pseudo-normal (sum of both inward normals), as for a corner of a polygon
        at_vertex = (seg[:k] != seg[k:]) & (np.abs(d[:k] - d[k:]) <= 1e-9 * d[k:] + 1e-15)
        if at_vertex.any():
            both = self.inward[seg[:k][at_vertex]] + self.inward[seg[k:][at_vertex]]
            off[at_vertex] = (rel[pick[at_vertex]] * both).sum(1)
        return s[pick], d[pick], off


def sided_curve(points: np.ndarray, normals: np.ndarray, sign: float = 1.0) -> SidedCurve:
    """Make a :class:`SidedCurve` from a polyline and the surface normals at its points.

    ``inward = sign * n x t`` per segment, with ``n`` the mean normal of the segment's ends.
    """
    t = np.diff(points, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    n = normals[:-1] + normals[1:]
    b = sign * np.cross(n, t)
    b /= np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-300)
    closed = len(points) > 2 and np.array_equal(points[0], points[-1])
    return SidedCurve(points, arclength(points), b, cKDTree(points), closed)


def first_crossings(paths: list[np.ndarray], curve: SidedCurve, eps: float = 0.0, stride: int = 8):
    """For each path, where it first crosses ``curve`` (changes side, either way).

    Returns one entry per path, ``None`` or ``(i, t, s_curve)``: the crossing lies on segment
    ``i-1 .. i`` of the path at fraction ``t``, and at arc length ``s_curve`` on the curve. Only
    genuine crossings count: both path points must lie within one segment length of the curve
    (far from it, the side of the nearest point can flip where that point jumps). The side is
    tested on every ``stride``-th point of each path (and its last point): a crossing counts
    only inside a stretch between two such points whose sides differ, the first genuine side
    change there. The points of all paths are projected together, the coarse ones first.
    """
    count = np.array([len(p) for p in paths])
    result: list = [None] * len(paths)
    if count.sum() == 0:
        return result
    points = np.concatenate(paths)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])  # index of each path's first point
    owner = np.repeat(np.arange(len(paths)), count)
    local = np.arange(len(points)) - first[owner]
    seg = np.zeros(len(points))  # seg[w]: length of the path segment w-1 .. w (0 at a path's start)
    seg[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1)
    seg[local == 0] = 0.0
    # a genuine crossing has both ends within 1.01 segment lengths of the curve, so the coarse
    # points around it lie within (stride + 1) path segments of it and one curve segment of a
    # curve vertex: points farther away need no projection
    reach = (stride + 1) * 1.01 * float(seg.max()) + curve.longest + 1e-12
    # the side of every coarse point (each stride-th point of a path, and its last one) ...
    last = (count - 1)[owner]
    coarse = (local % stride == 0) | (local == last)
    side = np.zeros(len(points), dtype=bool)
    side[coarse] = curve.project(points[coarse], reach)[2] > eps
    # ... tells the stretches lo .. hi between coarse points that change side: the segments
    # w-1 .. w inside them (w >= 1) are the candidates, whose points are projected exactly
    w = np.nonzero(local > 0)[0]
    lo = first[owner[w]] + (local[w] - 1) // stride * stride
    hi = first[owner[w]] + np.minimum(-(-local[w] // stride) * stride, last[w])
    w = w[side[lo] != side[hi]]
    if len(w) == 0:
        return result
    wanted = np.zeros(len(points), dtype=bool)  # the points at both ends of the candidate segments
    wanted[w - 1] = wanted[w] = True
    exact = np.flatnonzero(wanted)
    s, d = np.full(len(points), np.nan), np.full(len(points), np.inf)
    s[exact], d[exact], off = curve.project(points[exact], reach)
    side[exact] = off > eps
    reach_w = seg[w] * 1.01 + 1e-12
    genuine = (side[w - 1] != side[w]) & (d[w] <= reach_w) & (d[w - 1] <= reach_w)
    w = w[genuine]
    if len(w) == 0:
        return result
    first_of_path = np.r_[True, owner[w][1:] != owner[w][:-1]]  # w is sorted: the first per path
    w = w[first_of_path]
    ks = owner[w]
    t, s_curve = _segment_crossings(points[w - 1], points[w], curve, 0.5 * (s[w - 1] + s[w]))
    for k, i, tk, sk in zip(ks, local[w], t, s_curve):
        result[k] = int(i), float(tk), float(sk)
    return result


def _segment_crossings(a: np.ndarray, b: np.ndarray, curve: SidedCurve, s_guess: np.ndarray):
    """Exact crossings of the path segments ``a-b (m, 3)`` with the curve near arc lengths
    ``s_guess (m,)``.

    Both polylines run through the mesh faces, so where they cross they share a face and the
    two straight segments meet (to rounding) in 3D: take the closest pair of points between a-b
    and the 7 curve segments around ``s_guess``. Returns (t on a-b, arc length on the curve),
    each ``(m,)``.
    """
    last = len(curve.points) - 2
    j0 = np.clip(np.searchsorted(curve.cum, s_guess) - 1, 0, last)
    js = np.clip(j0[:, None] + np.arange(-3, 4), 0, last)  # (m, 7); repeats at the ends change no minimum
    c0 = curve.points[js]
    u, v = b - a, curve.points[js + 1] - c0
    w0 = a[:, None, :] - c0
    uu, uv, vv = (u * u).sum(1)[:, None], np.einsum("mjk,mk->mj", v, u), (v * v).sum(2)
    wu, wv = np.einsum("mjk,mk->mj", w0, u), (w0 * v).sum(2)
    den = np.maximum(uu * vv - uv**2, 1e-300)
    t = np.clip((uv * wv - vv * wu) / den, 0, 1)
    r = np.clip((uu * wv - uv * wu) / den, 0, 1)
    gap = np.linalg.norm((a[:, None, :] + t[..., None] * u[:, None, :]) - (c0 + r[..., None] * v), axis=2)
    k = np.argmin(gap, axis=1)
    rows = np.arange(len(a))
    j = js[rows, k]
    return t[rows, k], curve.cum[j] + r[rows, k] * (curve.cum[j + 1] - curve.cum[j])
