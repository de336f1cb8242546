"""Travel-minimising order of the paths within one layer (beam-off moves between cuts).

An open path may be run in either direction; a closed path may start at any of its vertices. The
order is built by nearest neighbour from the head's position, then improved by 2-opt moves
(Croes 1958; Lin 1965): reversing a run of paths i..j flips each path in it, so only the two
travels at the ends of the run change. This is the classic plotter/laser ordering (vpype's
``linesort`` does nearest neighbour with reversal). Coordinates are mm.
"""

from __future__ import annotations

import numpy as np

from egg.contracts.vectorjob import is_closed


def _rotate_closed(path: np.ndarray, k: int) -> np.ndarray:
    ring = path[:-1]
    ring = np.vstack([ring[k:], ring[:k]])
    return np.vstack([ring, ring[:1]])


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
    # candidate entry points: both ends of open paths, every vertex of closed ones
    pts, owner, how = [], [], []
    for i, p in enumerate(paths):
        if is_closed(p):
            pts.append(p[:-1])
            owner += [i] * (len(p) - 1)
            how += list(range(len(p) - 1))
        else:
            pts.append(p[[0, -1]])
            owner += [i, i]
            how += [-1, -2]  # -1: run forward, -2: run reversed
    pts = np.vstack(pts)
    owner = np.asarray(owner)
    used = np.zeros(n, bool)
    pos = np.asarray(start, float)
    tour: list[np.ndarray] = []
    for _ in range(n):  # nearest neighbour: the closest entry point of any path left
        d = ((pts - pos) ** 2).sum(axis=1)
        d[used[owner]] = np.inf
        j = int(np.argmin(d))
        i, k = int(owner[j]), how[j]
        p = paths[i]
        p = p.copy() if k == -1 else p[::-1].copy() if k == -2 else _rotate_closed(p, k)
        tour.append(p)
        used[i] = True
        pos = p[-1]
    return _two_opt(tour, np.asarray(start, float), max_sweeps)


def _two_opt(tour: list[np.ndarray], start: np.ndarray, max_sweeps: int) -> list[np.ndarray]:
    """2-opt over the tour; reversal of tour[i..j] flips every path in it. The tour end is open."""
    n = len(tour)
    if n < 3:
        return tour
    entry = np.array([p[0] for p in tour])
    exit_ = np.array([p[-1] for p in tour])
    for _ in range(max_sweeps):
        improved = False
        for i in range(n - 1):
            a = exit_[i - 1] if i > 0 else start
            b = entry[i]
            js = np.arange(i + 1, n)
            c = exit_[js]
            d = entry[np.minimum(js + 1, n - 1)]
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
                entry[i:j + 1], exit_[i:j + 1] = exit_[i:j + 1][::-1].copy(), entry[i:j + 1][::-1].copy()
                improved = True
        if not improved:
            break
    return tour
