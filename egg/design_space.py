"""The design space of inverse design (``egg optimize``): what a candidate layout may change.

The paper leaves four choices to the designer that move the deployed shape but keep the layout
an exact elastic geodesic grid of the same surface (TOG 2020, Sections 4.3 and 4.4; SCF 2020,
Section 3.2):

- alpha, the rest angle of the planar quad at corner 0, anywhere in the feasible domain;
- the member placement: a smooth, monotone spacing function per family over the mean boundary
  arc length t = (u1 / L_start + u2 / L_end) / 2 (the parameter of :func:`egg.members.positions`),
  w(t) = t + sum_k c_k sin(k pi t) for k = 1 .. :data:`TERMS`, with the member counts fixed;
- the support set: connection ids on the boundary members (the four corners are always held);
- the lamella thickness, among the stocks a designer names.

A :class:`Candidate` is plain data (picklable, hashable), so that it can be shipped to a process
pool or a Dask worker and remembered.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .contracts.design import Design, Support

#: the smallest slope the spacing function t -> w(t) may have: members at most 1/0.25 = 4 times
#: closer than uniform
MIN_SLOPE = 0.25
#: sine terms of the spacing function per family: k = 1 moves the members towards one end,
#: k = 2 towards (or away from) both ends, k = 3 towards the middle and both ends at once
TERMS = 3
#: zero spacing coefficients: uniform spacing
UNIFORM = ((0.0,) * TERMS, (0.0,) * TERMS)


@dataclass(frozen=True)
class Candidate:
    """One layout to try. ``alpha`` (rad; None: alpha auto), ``warp`` per family the
    coefficients (c_1, ..., c_K) of the spacing function w(t) = t + sum_k c_k sin(k pi t),
    ``supports`` connection ids (None: the layout's default supports), ``thickness`` (m; None:
    the design's)."""

    alpha: float | None = None
    warp: tuple[tuple[float, float], tuple[float, float]] = UNIFORM
    supports: tuple[int, ...] | None = None
    thickness: float | None = None

    @property
    def uniform(self) -> bool:
        """True when both families are spaced uniformly (all coefficients 0)."""
        return not any(c for f in self.warp for c in f)

    @property
    def layout_key(self) -> tuple:
        """What needs a new layout (the supports do not)."""
        return (self.alpha, self.warp, self.thickness)

    def to_dict(self) -> dict:
        return {"alpha": self.alpha, "spacing_warp": [list(w) for w in self.warp],
                "supports": None if self.supports is None else list(self.supports), "thickness": self.thickness}


def warp(t: np.ndarray, coefficients) -> np.ndarray:
    """The spacing function w(t) = t + sum_k c_k sin(k pi t) on t in [0, 1] (w(0) = 0, w(1) = 1);
    ``coefficients`` (c_1, c_2, ...)."""
    t = np.asarray(t, float)
    return t + sum(c * np.sin((k + 1) * np.pi * t) for k, c in enumerate(coefficients))


def is_monotone(coefficients) -> bool:
    """True when w'(t) = 1 + sum_k c_k k pi cos(k pi t) >= :data:`MIN_SLOPE` on [0, 1]."""
    t = np.linspace(0.0, 1.0, 401)
    slope = 1 + sum(c * (k + 1) * np.pi * np.cos((k + 1) * np.pi * t) for k, c in enumerate(coefficients))
    return bool(np.min(slope) >= MIN_SLOPE)


def warp_steps(coefficients, step: float, terms=None) -> list[tuple[tuple[float, ...], ...]]:
    """The spacing coefficients one compass step away from ``coefficients`` (per family a tuple):
    each coefficient c_k (of the families and terms in ``terms``, (family, index) pairs; None:
    all) moved by +-``step`` / k, the same change of the slope w' for every term, keeping only
    monotone spacing functions (:func:`is_monotone`)."""
    out = []
    for fam, k in terms if terms is not None else [(f, k) for f in (0, 1) for k in range(len(coefficients[f]))]:
        for sign in (1, -1):
            new = [list(f) for f in coefficients]
            new[fam][k] = round(new[fam][k] + sign * step / (k + 1), 6)
            if is_monotone(new[fam]):
                out.append(tuple(tuple(f) for f in new))
    return out


def member_starts(u1: np.ndarray, u2: np.ndarray, count: int, coefficients) -> np.ndarray:
    """Start positions u1 (m) of the ``count - 2`` inner members of a family whose cladding
    curve runs through (u1, u2) (m, from corner to corner): equal steps of w(t) in the mean
    boundary arc length t of :func:`egg.members.positions`; zero coefficients give its uniform
    spacing."""
    u1, u2 = np.asarray(u1, float), np.asarray(u2, float)
    t = 0.5 * (u1 / u1[-1] + u2 / u2[-1])
    steps = warp(np.linspace(0.0, 1.0, count)[1:-1], coefficients)
    return np.interp(t[0] + steps * (t[-1] - t[0]), t, u1)


def corner_ids(design: Design) -> tuple[int, ...]:
    """The connections where two boundary members cross: the four corners."""
    boundary = {m.id for m in design.members if m.boundary}
    return tuple(sorted(c.id for c in design.connections if set(c.members) <= boundary))


def boundary_loop(design: Design) -> list[int]:
    """The connection ids on the boundary members, once each, in order around the patch
    (side 0, 1, 2, 3 from corner 0; Design member ids and connections as in docs/formats.md)."""
    fam = {0: sorted(m.id for m in design.members if m.family == 0),
           1: sorted(m.id for m in design.members if m.family == 1)}
    by_id = design.member_by_id
    sides = (by_id[fam[1][0]], by_id[fam[0][-1]], by_id[fam[1][-1]], by_id[fam[0][0]])
    loop: list[int] = []
    for k, member in enumerate(sides):
        ids = list(member.connections)
        if k >= 2:  # sides 2 and 3 run against the members' direction
            ids.reverse()
        loop.extend(i for i in ids if i not in loop)
    return loop


def with_supports(design: Design, ids) -> Design:
    """``design`` held at the connections ``ids``: each support is the connection's point and the
    surface normal there (what the layout writes for a support, :mod:`egg.supports`)."""
    by_id = design.connection_by_id
    return replace(design, supports=tuple(Support(i, np.asarray(by_id[i].point), np.asarray(by_id[i].normal))
                                          for i in sorted(set(ids))))


def support_moves(loop: list[int], ids, fixed, reach: int = 2) -> list[tuple[int, ...]]:
    """Support sets one move away from ``ids``: one support not in ``fixed`` shifted by up to
    ``reach`` connections along the boundary ``loop``, onto a connection not yet held."""
    ids = tuple(sorted(set(ids)))
    where = {c: k for k, c in enumerate(loop)}
    moves = []
    for s in ids:
        if s in fixed or s not in where:
            continue
        for step in [d for r in range(1, reach + 1) for d in (r, -r)]:
            target = loop[(where[s] + step) % len(loop)]
            if target not in ids:
                moves.append(tuple(sorted((set(ids) - {s}) | {target})))
    return list(dict.fromkeys(moves))


def support_additions(loop: list[int], ids, count: int = 6) -> list[tuple[int, ...]]:
    """Support sets with one more support: in the middle of each of the ``count`` largest gaps
    between held connections along the boundary ``loop``."""
    held = sorted(loop.index(i) for i in ids if i in loop)
    if not held:
        return [(c,) for c in loop[:: max(1, len(loop) // count)]]
    gaps = []
    for a, b in zip(held, held[1:] + [held[0] + len(loop)]):
        if b - a > 1:
            gaps.append((b - a, loop[((a + b) // 2) % len(loop)]))
    gaps.sort(reverse=True)
    return [tuple(sorted(set(ids) | {c})) for _, c in gaps[:count]]


def support_removals(ids, fixed) -> list[tuple[int, ...]]:
    """Support sets with one support not in ``fixed`` left out."""
    return [tuple(sorted(set(ids) - {s})) for s in sorted(set(ids)) if s not in fixed]


def alpha_grid(domain: tuple[float, float], count: int, margin: float = 0.05) -> list[float]:
    """``count`` alphas (rad) evenly over the feasible ``domain``, ``margin`` of its width from
    its edges (where members crowd and the layout may not exist)."""
    lo, hi = domain
    pad = margin * (hi - lo)
    return [float(a) for a in np.linspace(lo + pad, hi - pad, count)]


def clip_alpha(alpha: float, domain: tuple[float, float], margin: float = 0.02) -> float:
    """``alpha`` kept ``margin`` of the domain's width inside it."""
    lo, hi = domain
    pad = margin * (hi - lo)
    return float(min(max(alpha, lo + pad), hi - pad))



def resize_supports(loop: list[int], ids, fixed, count: int) -> tuple[int, ...]:
    """``ids`` brought to ``count`` supports without simulating: supports not in ``fixed`` are
    dropped where they crowd most (the smallest span between their neighbours along the
    boundary ``loop``), and added in the middle of the largest gap."""
    ids = set(ids) | set(fixed)
    while len(ids) > max(count, len(fixed)):
        held = sorted(loop.index(i) for i in ids if i in loop)
        span = {}
        for k, pos in enumerate(held):
            if loop[pos] not in fixed:
                span[loop[pos]] = (held[(k + 1) % len(held)] - held[k - 1]) % len(loop)
        ids.discard(min(span, key=span.get))
    while len(ids) < count:
        more = support_additions(loop, ids, 1)
        if not more:
            break
        ids = set(more[0])
    return tuple(sorted(ids))
