"""Cladding functions: the zero sets of D - D_bar, and the feasible domain of alpha.

For a fixed alpha, every point (u1, u2) with D(u1, u2) = D_bar(u1, u2, alpha) is a member whose
lengths agree on surface and plane (condition (i)); boundary positions agree by the common
constant-speed parametrisation (condition (ii)). A usable cladding function is one monotone
curve from (0, 0) to (L_start, L_end): every start point carries exactly one member, members of
a family never cross, and the whole side is covered (TOG 2020, Section 4). alpha is feasible
when the planar quad exists, the diagonal criterion holds and both families have such a curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import distance_maps, planar_patch
from .distance_maps import DistanceMap
from .tolerances import tol


@dataclass
class CladdingCurve:
    """The cladding function of one family at one alpha, sampled at the distance-map rows.

    ``u1``, ``u2`` (m) include the two boundary members at the ends; ``theta`` is the shooting
    angle of each interior sample (rad) and ``turning`` the total curvature of its geodesic.
    """

    family: int
    u1: np.ndarray
    u2: np.ndarray
    theta: np.ndarray
    turning: np.ndarray


def _row_roots(g: np.ndarray, u2: np.ndarray):
    """Roots of each row of ``g (..., N, M)`` along u2; NaN where a row has not exactly one."""
    pos = g > 0
    change = pos[..., 1:] != pos[..., :-1]
    count = change.sum(axis=-1)
    k = np.argmax(change, axis=-1)
    g0 = np.take_along_axis(g, k[..., None], -1)[..., 0]
    g1 = np.take_along_axis(g, (k + 1)[..., None], -1)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = g0 / (g0 - g1)
    roots = u2[k] + t * (u2[k + 1] - u2[k])
    roots[count != 1] = np.nan
    return roots, count, k, t


@dataclass
class AlphaScan:
    """Feasibility of every sampled alpha (rad) and why an alpha fails."""

    alphas: np.ndarray
    feasible: np.ndarray
    reasons: list[str]
    area: np.ndarray
    #: largest |u2/L_end - u1/L_start| over both cladding curves: 0 when members run evenly
    #: from side to opposite side, near 1 when they crowd into a corner
    skew: np.ndarray

    def intervals(self) -> list[tuple[float, float]]:
        """Every interval of consecutive feasible alphas (rad), in increasing order. A patch
        often has two, mirror images of each other on a symmetric surface."""
        out, run_start = [], None
        for k, flag in enumerate(list(self.feasible) + [False]):
            if flag and run_start is None:
                run_start = k
            if not flag and run_start is not None:
                out.append((float(self.alphas[run_start]), float(self.alphas[k - 1])))
                run_start = None
        return out

    def domain(self) -> tuple[float, float] | None:
        """The widest feasible interval (the first of equally wide ones), or None."""
        found = self.intervals()
        return max(found, key=lambda iv: iv[1] - iv[0]) if found else None

    def interval_of(self, alpha: float) -> tuple[float, float] | None:
        """The feasible interval holding ``alpha`` (rad), or None."""
        return next(((lo, hi) for lo, hi in self.intervals() if lo <= alpha <= hi), None)

    def main_reason(self) -> str:
        """The most common reason alphas fail (for the error message)."""
        failing = [r for r, f in zip(self.reasons, self.feasible) if not f and r]
        if not failing:
            return "no alpha was sampled"
        return max(set(failing), key=failing.count)


def scan(maps: dict[int, DistanceMap], lengths: np.ndarray, criterion_holds: np.ndarray,
         alphas: np.ndarray) -> AlphaScan:
    """Test every alpha: planar quad, criterion, and a monotone cladding curve for both families."""
    quads = planar_patch.corners(lengths, alphas)
    exists = planar_patch.usable(quads)
    feasible = exists & criterion_holds
    limits = f"[{np.degrees(planar_patch.MIN_CORNER_ANGLE):.0f}, {np.degrees(planar_patch.MAX_CORNER_ANGLE):.0f}] deg"
    reasons = ["" if f else (f"no convex planar quad with its corner angles in {limits}" if not e
                             else "the diagonal criterion fails") for f, e in zip(feasible, exists)]
    skew = np.zeros(len(alphas))
    for family, m in maps.items():
        g = m.D[None] - distance_maps.planar_map(quads, family, m.u1, m.u2, lengths)
        roots, count, _, _ = _row_roots(g, m.u2)
        with np.errstate(invalid="ignore"):
            skew = np.fmax(skew, np.nanmax(np.abs(roots / m.u2[-1] - m.u1 / (m.u1[-1] + m.u1[0])), axis=-1,
                                           initial=0.0))
        with np.errstate(invalid="ignore"):
            monotone = np.all(np.diff(roots, axis=-1) > 0, axis=-1)
        covered = np.all(count == 1, axis=-1)
        for k in np.nonzero(feasible & ~(covered & monotone))[0]:
            reasons[k] = (f"family {family}: members cross each other (extra crossings)" if covered[k]
                          else f"family {family}: the cladding function does not cover the whole side")
        feasible &= covered & monotone
    return AlphaScan(np.asarray(alphas), feasible, reasons, planar_patch.area(quads), skew)


def choose_alpha(result: AlphaScan, margin: float = 0.1, max_margin: float = np.radians(5.0)) -> float:
    """alpha auto, across every feasible interval: inside each, kept ``margin`` of its width
    (at most ``max_margin``, rad) from either edge, the alpha that maximises compactness x
    evenness: the planar quad's area relative to the largest possible for these sides (1 for
    the most square-like quad), times 1 - skew (1 when the members run evenly from side to
    side, 0 when they crowd into a corner). Near the edge of an interval the skew grows, so the
    optimum keeps its distance from it. Intervals whose best scores agree within
    ``tol.alpha_tie`` (relative) are a tie, broken by what a mirror image keeps: the widest of
    them wins; where their widths agree within ``tol.alpha_tie`` too (mirror intervals on a
    symmetric surface, told apart only by the mesh's noise) the lowest, so a remeshed surface
    chooses as the original does."""
    best = []  # (score, alpha, width) per interval
    score = _score(result)
    for lo, hi in result.intervals():
        inner = _inner(result, lo, hi, margin, max_margin)
        if not inner.any():
            best.append((0.0, 0.5 * (lo + hi), hi - lo))
            continue
        k = int(np.argmax(np.where(inner, score, -np.inf)))
        best.append((float(score[k]), float(result.alphas[k]), hi - lo))
    high = max(s for s, _, _ in best)
    tied = [(a, w) for s, a, w in best if s >= high - tol.alpha_tie * abs(high)]
    widest = max(w for _, w in tied)
    return next(a for a, w in tied if w >= (1.0 - tol.alpha_tie) * widest)


def _score(result: AlphaScan) -> np.ndarray:
    """alpha auto's score at every sampled alpha: compactness x evenness (:func:`choose_alpha`)."""
    return (result.area / np.nanmax(result.area)) * (1.0 - result.skew)


def _inner(result: AlphaScan, lo: float, hi: float, margin: float, max_margin: float) -> np.ndarray:
    """The feasible samples of the interval [lo, hi] kept ``margin`` of its width (at most
    ``max_margin``, rad) from either edge."""
    pad = min(margin * (hi - lo), max_margin)
    return (result.alphas >= lo + pad) & (result.alphas <= hi - pad) & result.feasible


def alpha_candidates(result: AlphaScan, first: float, count: int = tol.alpha_tries,
                     margin: float = 0.1, max_margin: float = np.radians(5.0)) -> list[float]:
    """Where alpha auto looks when no layout exists at its choice ``first`` (rad): ``first``,
    then the best alpha of every other interval and the quarter points of each interval's inner
    part (kept from the edges as :func:`choose_alpha` keeps them), best score first, each at
    least 2 deg from those before it; at most ``count``."""
    score = _score(result)
    picks = []
    for lo, hi in result.intervals():
        inner = _inner(result, lo, hi, margin, max_margin)
        if not inner.any():
            continue
        a = result.alphas[inner]
        k = int(np.argmax(np.where(inner, score, -np.inf)))
        picks.append((float(score[k]), float(result.alphas[k])))
        for q in (0.25, 0.5, 0.75):
            j = int(np.argmin(np.abs(result.alphas - (a[0] + q * (a[-1] - a[0])))))
            picks.append((float(score[j]), float(result.alphas[j])))
    out = [float(first)]
    for _, a in sorted(picks, key=lambda p: -p[0]):
        if len(out) < count and all(abs(a - b) >= np.radians(2.0) for b in out):
            out.append(a)
    return out


def curve(m: DistanceMap, quad: np.ndarray, lengths: np.ndarray) -> CladdingCurve:
    """The cladding function of family ``m.family`` for the planar quad ``quad (4, 2)``."""
    g = m.D - distance_maps.planar_map(quad, m.family, m.u1, m.u2, lengths)
    roots, count, k, t = _row_roots(g, m.u2)
    rows = np.arange(len(m.u1))
    theta = m.theta[rows, k] + t * (m.theta[rows, k + 1] - m.theta[rows, k])
    turning = m.turning[rows, k] + t * (m.turning[rows, k + 1] - m.turning[rows, k])
    spec = distance_maps.FAMILY_SIDES[m.family]
    ls, le = lengths[spec["start"][0]], lengths[spec["end"][0]]
    return CladdingCurve(m.family, np.concatenate([[0.0], m.u1, [ls]]), np.concatenate([[0.0], roots, [le]]),
                         theta, turning)
