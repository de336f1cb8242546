"""Travel-minimising order of the paths within one layer (beam-off moves between cuts).

An open path may be run in either direction; a closed path may start at any of its vertices. The
order is built by nearest neighbour from the head's position, then improved by 2-opt moves
(Croes 1958; Lin 1965): reversing a run of paths i..j flips each path in it, so only the two
travels at the ends of the run change. This is the classic plotter/laser ordering (vpype's
``linesort`` does nearest neighbour with reversal). Coordinates are mm.
"""

from __future__ import annotations

import numpy as np

from .vectorjob import is_closed


def _rotate_closed(path: np.ndarray, k: int) -> np.ndarray:
    ring = path[:-1]
    ring = np.vstack([ring[k:], ring[:k]])
    return np.vstack([ring, ring[:1]])


def _nearest_vertex(path: np.ndarray, point: np.ndarray) -> int:
    return int(np.argmin(((path[:-1] - point) ** 2).sum(axis=1)))


def travel_length(paths: list[np.ndarray], start=(0.0, 0.0)) -> float:
    """Total beam-off travel (mm) from ``start`` through ``paths`` in the given order and direction."""
    pos = np.asarray(start, float)
    total = 0.0
    for p in paths:
        total += float(np.hypot(*(p[0] - pos)))
        pos = p[-1]
    return total


def order_paths(paths: list[np.ndarray], start=(0.0, 0.0), max_sweeps: int = 30) -> list[np.ndarray]:
    """Return ``paths`` re-ordered, reversed and (closed ones) rotated to shorten the travel from ``start``.

    paths: list of (n_i, 2) float arrays, mm. The result holds the same polylines (as point sets and
    edges); only order, direction and the start vertex of closed paths change.
    """
    n = len(paths)
    if n == 0:
        return []
    paths = [np.asarray(p, float) for p in paths]
    closed = [is_closed(p) for p in paths]
    pos = np.asarray(start, float)
    # nearest neighbour (greedy) tour
    left = set(range(n))
    tour: list[np.ndarray] = []
    ends = np.array([[p[0], p[-1]] for p in paths])  # (n, 2, 2)
    while left:
        idx = np.fromiter(left, int)
        best, best_d, best_how = -1, np.inf, None
        d_start = ((ends[idx, 0] - pos) ** 2).sum(axis=1)
        d_end = ((ends[idx, 1] - pos) ** 2).sum(axis=1)
        for k, i in enumerate(idx):
            if closed[i]:
                v = _nearest_vertex(paths[i], pos)
                d = float(((paths[i][v] - pos) ** 2).sum())
                how = ("rot", v)
            elif d_end[k] < d_start[k]:
                d, how = float(d_end[k]), ("rev", 0)
            else:
                d, how = float(d_start[k]), ("fwd", 0)
            if d < best_d:
                best, best_d, best_how = int(i), d, how
        p = paths[best]
        if best_how[0] == "rot":
            p = _rotate_closed(p, best_how[1])
        elif best_how[0] == "rev":
            p = p[::-1].copy()
        tour.append(p)
        pos = p[-1]
        left.discard(best)
    return _two_opt(tour, np.asarray(start, float), max_sweeps)


def _two_opt(tour: list[np.ndarray], start: np.ndarray, max_sweeps: int) -> list[np.ndarray]:
    """2-opt over the tour; reversal of tour[i..j] flips every path in it. The tour end is open."""
    n = len(tour)
    if n < 3:
        return tour
    for _ in range(max_sweeps):
        improved = False
        for i in range(n - 1):
            entry = np.array([p[0] for p in tour])
            exit_ = np.array([p[-1] for p in tour])
            a = exit_[i - 1] if i > 0 else start
            b = entry[i]
            js = np.arange(i + 1, n)
            c = exit_[js]
            nxt = np.minimum(js + 1, n - 1)
            d = entry[nxt]
            last = js == n - 1
            d_ab = np.hypot(*(b - a))
            d_cd = np.where(last, 0.0, np.hypot(*(d - c).T))
            d_ac = np.hypot(*(c - a).T)
            d_bd = np.where(last, 0.0, np.hypot(*(d - b).T))
            delta = d_ac + d_bd - d_ab - d_cd
            k = int(np.argmin(delta))
            if delta[k] < -1e-9:
                j = int(js[k])
                tour[i:j + 1] = [p[::-1].copy() for p in reversed(tour[i:j + 1])]
                improved = True
        if not improved:
            break
    return tour
