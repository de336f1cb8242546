"""Member layout: picking members on the cladding functions and computing them exactly.

Members of a family are placed along its cladding curve by the mean boundary arc length
t = (u1 / L_start + u2 / L_end) / 2, which spreads their ends evenly over both sides:

- ``uniform``: equal steps in t (the default);
- ``adaptive``: feature-adaptive, equal steps of the monitor 1 + T(t) / mean(T), where T is the
  total curvature of the member's geodesic, so members gather where the surface bends and the
  bumps are captured (in the spirit of the automatic layout of TOG 2020, Section 4.4).

Each inner member is then solved exactly: from its start point u1 a geodesic is shot at the
angle theta for which its length equals the planar distance to where it lands,
ell(theta) = D_bar(u1, u2(theta), alpha) (Brent's method on theta). Conditions (i) and (ii)
then hold to the solver tolerance, not just on the sampled map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from . import distance_maps, polylines
from .cladding import CladdingCurve
from .distance_maps import FamilyFrame, Origin
from .errors import InfeasiblePatchError
from .geodesic_patch import GeodesicPatch
from .surface import Surface
from .tolerances import LengthTolerance, tol


@dataclass
class Member:
    """One lamella. ``surface`` polyline (m), ``plane (2, 2)`` its straight planar segment,
    ``u1``/``u2`` arc lengths of its ends on the family's start and end sides (m)."""

    id: int
    family: int
    boundary: bool
    u1: float
    u2: float
    surface: np.ndarray
    plane: np.ndarray

    @property
    def length(self) -> float:
        return polylines.length(self.surface)

    @property
    def plane_length(self) -> float:
        return float(np.linalg.norm(self.plane[1] - self.plane[0]))


def positions(clad: CladdingCurve, count: int, spacing: str = "uniform") -> np.ndarray:
    """Start positions u1 (m) of the ``count - 2`` inner members of a family."""
    if count < 2:
        raise InfeasiblePatchError("each family needs at least its 2 boundary members; use --members 2 2 or more")
    ls, le = clad.u1[-1], clad.u2[-1]
    t = 0.5 * (clad.u1 / ls + clad.u2 / le)
    if spacing == "uniform":
        monitor = np.ones_like(t)
    elif spacing == "adaptive":
        turning = np.concatenate([[clad.turning[0]], clad.turning, [clad.turning[-1]]])
        monitor = 1.0 + turning / max(float(np.mean(turning)), 1e-12)
    else:
        raise InfeasiblePatchError(f"unknown spacing {spacing!r}; use uniform or adaptive")
    weight = np.concatenate([[0.0], np.cumsum(0.5 * (monitor[1:] + monitor[:-1]) * np.diff(t))])
    targets = np.linspace(0, weight[-1], count)[1:-1]
    return np.interp(np.interp(targets, weight, t), t, clad.u1)


def _solve_at(surface: Surface, frame: FamilyFrame, origin: Origin, theta0: float, plane_quad: np.ndarray,
              lengths: np.ndarray, reach: float, u1: float, u2_expected: float):
    """Brent's method on theta for ell(theta) - D_bar(u1, u2(theta)) = 0; (hit, residual) or None.

    The residual is continued past the end side's corners: a shot that lands on a boundary
    member instead has its end parameter u2 continued along the boundary chain (below 0 or
    above L_end) and its planar end continued along the line of the planar end side, so the
    bracket keeps a sign there instead of being captured by the boundary member. Only a root
    on the end side itself, within 5% of it from ``u2_expected`` (the cladding function's
    prediction), counts: where the fan folds, other sheets have roots too."""
    cache = {}

    def remember(hit):
        if hit.where == "miss":
            cache[hit.theta] = (np.nan, hit)
        else:
            start, end = distance_maps.planar_ends(plane_quad, frame.family, np.array([u1]),
                                                   np.array([hit.u2]), lengths)
            cache[hit.theta] = (hit.length - float(np.linalg.norm(end[0] - start[0])), hit)

    def f(theta):
        if theta not in cache:
            remember(distance_maps.fire(surface, frame, origin, theta, reach)[0])
        return cache[theta][0]

    window = 0.05 * frame.end_length

    def usable(theta) -> bool:
        hit = cache[theta][1]
        return hit.where == "end" and abs(hit.u2 - u2_expected) <= window

    def accurate(theta) -> bool:
        return abs(f(theta)) <= tol.length_rel * cache[theta][1].length

    found = None
    step = 0.01
    for _ in range(6):
        a, b = theta0 - step, theta0 + step
        fa, fb = f(a), f(b)
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb <= 0:
            found = _root(f, a, b)
            break
        step *= 1.8
    if found is None or not usable(found):
        # a wide bracket may hold a root off the end side, and ell(theta) jumps where shots
        # pass vertices with an angle defect: look for a root on one of the continuous pieces
        # between the jumps, the nearest to theta0 first. (A root on the end side that is not
        # accurate is a jump across the root itself: nudging the start, the caller's remedy,
        # moves the shots off that vertex; another root from the same start would not.)
        near = min(step, tol.member_search_angle)  # stay with the member the map predicts, not another sheet
        hits = distance_maps.fire(surface, frame, origin, np.linspace(theta0 - near, theta0 + near, 33), reach)
        for h in hits:
            remember(h)
        grid = np.array([h.theta for h in hits])
        values = np.array([f(t) for t in grid])
        pairs = np.nonzero(np.isfinite(values[:-1]) & np.isfinite(values[1:]) & (values[:-1] * values[1:] <= 0))[0]
        if found is not None and not usable(found):
            found = None
        for k in sorted(pairs, key=lambda k: abs(grid[k] - theta0)):
            root = _root(f, grid[k], grid[k + 1])
            if root is not None and usable(root) and (found is None or abs(f(root)) < abs(f(found))):
                found = root
            if found is not None and accurate(found):
                break
    if found is None or not usable(found):
        return None
    return cache[found][1], abs(cache[found][0])


def _root(f, a: float, b: float) -> float | None:
    """Brent's method on [a, b]; None when a shot inside missed the end side."""
    try:
        return brentq(f, a, b, xtol=tol.shooting_angle, rtol=1e-15, maxiter=100)
    except ValueError:
        return None


def member_candidates(surface: Surface, frame: FamilyFrame, u1: float, theta0: float, plane_quad: np.ndarray,
                      lengths: np.ndarray, reach: float, u2_expected: float, fixed: bool = False, nudge: bool = True,
                      tolerance: LengthTolerance = LengthTolerance()):
    """Exact members from start ``u1`` (m), landing near ``u2_expected`` (m, from the cladding
    function), as ``(u1, hit)``, the most wanted first: shoot until length and planar distance
    agree.

    On a mesh, geodesics passing either side of a vertex with an angle defect part ways, so
    ell(theta) can jump across the root. The start is then nudged by up to 1.2 edge lengths
    (not with ``nudge=False``): first come the starts whose members match to ``tol.length_rel``,
    in the order tried (``u1`` itself first), then the others whose mismatch is within
    ``tolerance`` (:class:`~egg.tolerances.LengthTolerance`: ``tol.length_rel_fallback`` of the
    length, or the mesh's noise), best first. A ``fixed`` start (a member continued from a
    neighbouring module, whose connection on the shared lamella should stay where it is) comes
    first whenever its member is within ``tolerance``. Raises :class:`InfeasiblePatchError`
    once no (further) member fits.
    """
    step = 0.15 * surface.mean_edge_length
    later = []
    for k in range(17 if nudge else 1):
        du = (k + 1) // 2 * step * (1 if k % 2 else -1)
        u = u1 if k == 0 else float(np.clip(u1 + du, step, frame.start_length - step))
        origin = distance_maps.origins(surface, frame, np.array([u]))[0]
        found = _solve_at(surface, frame, origin, theta0, plane_quad, lengths, reach, u, u2_expected)
        if found is None:
            continue
        hit, residual = found
        if residual <= (tolerance.of(hit.length) if fixed and k == 0 else tol.length_rel * hit.length):
            yield u, hit
        else:
            later.append((residual, k, u, hit))
    later.sort(key=lambda c: c[:2])
    for residual, _, u, hit in later:
        if residual <= tolerance.of(hit.length):
            yield u, hit
    if not later:
        raise InfeasiblePatchError(
            f"no member of family {frame.family} from {u1:.3f} m has matching lengths on surface and plane; "
            "try another --alpha inside the reported domain")
    residual, _, u, hit = later[0]
    raise InfeasiblePatchError(
        f"member of family {frame.family} at {u1:.3f} m: surface and plane lengths differ by {residual:.2e} m "
        f"{'whatever its start' if nudge else 'from this start'} (accepted: {tolerance.of(hit.length):.2e} m); "
        "refine the mesh (--refine) so geodesics pass smaller vertex defects")


def predicted_angles(clad: CladdingCurve, corner_angles: np.ndarray, u1: np.ndarray) -> np.ndarray:
    """Shooting angles (rad, from the start side's tangent) predicted for members starting at
    ``u1`` (m): the cladding function's angles at the distance-map rows, continued to the two
    boundary members, whose directions at the start side's ends are the patch's interior corner
    angles ``corner_angles = (angle at the first member, angle at the last member)``: the
    first member leaves at that angle, the last at pi minus it. So a member outside the rows
    is predicted from its own position, not given the nearest row's angle."""
    u = clad.u1
    theta = np.concatenate([[corner_angles[0]], clad.theta, [np.pi - corner_angles[1]]])
    return np.interp(u1, u, theta)


@dataclass
class Candidate:
    """A member that could come next in a :class:`FamilySolver`: its start ``u1`` (m), the
    shot ``hit`` and the angle (rad) predicted for it."""

    u1: float
    hit: distance_maps.Hit
    predicted: float


class FamilySolver:
    """The members of one family of a patch, solved one after another from its first boundary
    member: each inner member from its own predicted angle, corrected by how far the last one
    turned from its prediction, and never crossing the last one on the end side.

    ``candidates(u1)`` offers members from a start without taking one, ``take`` keeps one,
    ``finish`` adds the last boundary member: so the members of neighbouring modules that
    continue each other can be chosen together (:mod:`egg.modules`)."""

    def __init__(self, surface: Surface, patch: GeodesicPatch, clad: CladdingCurve, quad: np.ndarray, first_id: int,
                 tolerance: LengthTolerance = LengthTolerance()):
        self.surface, self.patch, self.clad, self.quad, self.tolerance = surface, patch, clad, quad, tolerance
        self.frame = distance_maps.family_frame(surface, patch, clad.family)
        self.reach = 0.55 * float(patch.lengths.sum())
        a, b = distance_maps.FAMILY_SIDES[clad.family]["plane_start"]
        c, _ = distance_maps.FAMILY_SIDES[clad.family]["plane_end"]
        self.corner_angles = patch.angles[[a, b]]
        self.members = [Member(first_id, clad.family, True, 0.0, 0.0, self.frame.first, quad[[a, c]])]
        self.correction = 0.0  # how far the last member solved turned from its prediction (rad)

    def candidates(self, u1: float, fixed: bool = False, nudge: bool = True):
        """:func:`member_candidates` from ``u1`` (m) as :class:`Candidate`; the state is unchanged."""
        th = float(predicted_angles(self.clad, self.corner_angles, np.array([u1]))[0])
        u2 = float(np.interp(u1, self.clad.u1, self.clad.u2))
        for u, hit in member_candidates(self.surface, self.frame, float(u1), th + self.correction, self.quad,
                                        self.patch.lengths, self.reach, u2, fixed, nudge, self.tolerance):
            yield Candidate(u, hit, th)

    def crosses(self, cand: Candidate) -> bool:
        """Whether the candidate would meet the last member on the end side or before it."""
        return cand.hit.u2 <= self.members[-1].u2

    def take(self, cand: Candidate) -> Member:
        """Keep ``cand`` as the next member."""
        if self.crosses(cand):
            raise InfeasiblePatchError(
                f"members {self.members[-1].id} and {self.members[-1].id + 1} of family {self.clad.family} cross on "
                f"the end side (at {cand.hit.u2:.3f} m); give fewer members (--members) or refine the mesh (--refine)")
        self.correction = cand.hit.theta - cand.predicted
        start, end = distance_maps.planar_ends(self.quad, self.clad.family, np.array([cand.u1]),
                                               np.array([cand.hit.u2]), self.patch.lengths)
        member = Member(self.members[-1].id + 1, self.clad.family, False, cand.u1, float(cand.hit.u2),
                        cand.hit.shot.points, np.array([start[0], end[0]]))
        self.members.append(member)
        return member

    def solve(self, u1: float, fixed: bool = False) -> Member:
        """Take the most wanted member from ``u1`` (m)."""
        return self.take(next(self.candidates(u1, fixed)))

    def finish(self) -> list[Member]:
        """All members, the last boundary member added, ordered from first to last."""
        _, b = distance_maps.FAMILY_SIDES[self.clad.family]["plane_start"]
        _, d = distance_maps.FAMILY_SIDES[self.clad.family]["plane_end"]
        self.members.append(Member(self.members[-1].id + 1, self.clad.family, True, self.frame.start_length,
                                   self.frame.end_length, self.frame.last, self.quad[[b, d]]))
        return self.members


def layout_family(surface: Surface, patch: GeodesicPatch, clad: CladdingCurve, quad: np.ndarray, count: int,
                  spacing: str, first_id: int, starts: np.ndarray | None = None,
                  tolerance: LengthTolerance = LengthTolerance()) -> list[Member]:
    """All members of one family, boundary members included, ordered from first to last.

    ``starts`` (m) fixes the start positions u1 of the inner members (then ``count`` is
    ``len(starts) + 2``), each nudged only where its member does not match within
    ``tolerance``."""
    solver = FamilySolver(surface, patch, clad, quad, first_id, tolerance)
    u1s = positions(clad, count, spacing) if starts is None else np.asarray(starts, dtype=float)
    for u1 in u1s:
        solver.solve(float(u1), fixed=starts is not None)
    return solver.finish()
