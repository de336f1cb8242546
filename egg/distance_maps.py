"""Distance maps D(u1, u2) on the surface and D_bar(u1, u2, alpha) in the plane.

For each family of members (docs/formats.md: family 0 runs from side 0 to side 2, family 1 from
side 3 to side 1), u1 is the arc length on the start side and u2 on the end side, both measured
from the family's first boundary member, with the same constant speed on surface and plane
(TOG 2020, Section 4; SCF 2020, Section 2.2).

D is sampled by shooting geodesics (geometry-central's tracer): from each start point u1_i a fan
of directions is traced across the patch, each shot is cut where it crosses the patch boundary,
and the lengths of the shots that land on the end side are interpolated at the u2 samples.
This costs a few thousand 0.1 ms traces instead of one distance solve per sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import geodesics, polylines
from .geodesic_patch import GeodesicPatch
from .progress import Progress, report
from .surface import Surface
from .tolerances import tol

#: per family: (start side, reversed?), (end side, reversed?), first and last boundary member
#: sides with their reversal, and the planar corner pairs of start and end side.
FAMILY_SIDES = {
    0: dict(start=(0, False), end=(2, True), first=(3, True), last=(1, False), chain=(1, 2, 3),
            plane_start=(0, 1), plane_end=(3, 2)),
    1: dict(start=(3, True), end=(1, False), first=(0, False), last=(2, True), chain=(0, 1, 2),
            plane_start=(0, 3), plane_end=(1, 2)),
}


def side_polyline(patch: GeodesicPatch, side: tuple[int, bool]) -> np.ndarray:
    k, rev = side
    return polylines.reverse(patch.sides[k]) if rev else patch.sides[k]


@dataclass
class FamilyFrame:
    """Everything one family needs to shoot across the patch.

    ``start``/``end`` polylines are parametrised from the first boundary member towards the
    last; ``chain`` is the rest of the boundary (the other three sides, in order), whose
    positive side is the interior; ``end_range`` is the end side's arc-length interval on it.
    """

    family: int
    start: np.ndarray
    end: np.ndarray
    first: np.ndarray
    last: np.ndarray
    chain: polylines.SidedCurve
    end_range: tuple[float, float]
    end_reversed: bool
    start_inward: np.ndarray
    start_cum: np.ndarray

    @property
    def start_length(self) -> float:
        return float(self.start_cum[-1])

    @property
    def end_length(self) -> float:
        return self.end_range[1] - self.end_range[0]

    def end_param(self, s_chain: float) -> float:
        """Arc length on the end side (from the first member) of a point at ``s_chain``."""
        lo, hi = self.end_range
        return hi - s_chain if self.end_reversed else s_chain - lo


def family_frame(surface: Surface, patch: GeodesicPatch, family: int) -> FamilyFrame:
    spec = FAMILY_SIDES[family]
    pts = [patch.sides[k] for k in spec["chain"]]
    chain_pts = np.vstack([pts[0]] + [p[1:] for p in pts[1:]])
    chain = polylines.sided_curve(chain_pts, surface.nearest_vertex_normals(chain_pts), sign=patch.orientation)
    offsets = np.concatenate([[0.0], np.cumsum([patch.lengths[k] for k in spec["chain"]])])
    pos = spec["chain"].index(spec["end"][0])
    end_range = (float(offsets[pos]), float(offsets[pos + 1]))
    start = side_polyline(patch, spec["start"])
    side_curve = patch.side_curve(surface, spec["start"][0])
    inward = side_curve.inward[::-1] if spec["start"][1] else side_curve.inward
    return FamilyFrame(family, start, side_polyline(patch, spec["end"]), side_polyline(patch, spec["first"]),
                       side_polyline(patch, spec["last"]), chain, end_range, spec["end"][1], inward,
                       polylines.arclength(start))


@dataclass
class Origin:
    """A point on the start side, where shots begin: ``face``, ``bary``, unit tangent ``t``
    (towards the last member) and unit inward normal ``b`` in the surface."""

    point: np.ndarray
    face: int
    bary: np.ndarray
    t: np.ndarray
    b: np.ndarray


def origins(surface: Surface, frame: FamilyFrame, u: np.ndarray) -> list[Origin]:
    """Shooting origins at arc lengths ``u`` (m) along the family's start side."""
    pts, seg = polylines.point_at(frame.start, u, frame.start_cum)
    faces, bary, _ = surface.locate(pts)
    tangents = np.diff(frame.start, axis=0)[seg]
    result = []
    for p, f, w, t, b in zip(pts, faces, bary, tangents, frame.start_inward[seg]):
        t = t / np.linalg.norm(t)
        b = b - t * (b @ t)
        result.append(Origin(p, int(f), w, t, b / np.linalg.norm(b)))
    return result


@dataclass
class Hit:
    """Where a shot at angle ``theta`` landed: ``where`` is "end", "first", "last" or "miss"."""

    theta: float
    where: str
    u2: float
    length: float
    shot: geodesics.Shot


def fire(surface: Surface, frame: FamilyFrame, origin: Origin, thetas, reach: float) -> list[Hit]:
    """Shoot from ``origin`` at the angles ``thetas`` (rad from the start side's tangent)."""
    return fire_many(surface, frame, [origin], [thetas], reach)[0]


def fire_many(surface: Surface, frame: FamilyFrame, starts: list[Origin], thetas: list, reach: float) -> list[list[Hit]]:
    """:func:`fire` from each origin of ``starts`` at its own angles ``thetas[k]``, all shots
    traced and cut at the boundary together (one crossing test for them all)."""
    thetas = [np.atleast_1d(np.asarray(t, dtype=float)) for t in thetas]
    directions = [np.cos(t)[:, None] * o.t + np.sin(t)[:, None] * o.b for o, t in zip(starts, thetas)]
    faces = [(o.face, o.bary) for o, t in zip(starts, thetas) for _ in t]
    shots = geodesics.shoot(surface, faces, np.concatenate(directions), reach, frame.chain) if faces else []
    lo, hi = frame.end_range
    before, after = ("last", "first") if frame.family == 0 else ("first", "last")
    hits, k = [], 0
    for row in thetas:
        hits.append([])
        for theta in row:
            shot = shots[k]
            k += 1
            if shot.s_target is None:
                hits[-1].append(Hit(float(theta), "miss", np.nan, shot.length, shot))
                continue
            where = before if shot.s_target < lo else after if shot.s_target > hi else "end"
            hits[-1].append(Hit(float(theta), where, frame.end_param(shot.s_target), shot.length, shot))
    return hits


def total_turning(points: np.ndarray) -> float:
    """Total curvature of a polyline: the sum of its turning angles (rad)."""
    d = np.diff(points, axis=0)
    n = np.linalg.norm(d, axis=1)
    d = d[n > 1e-12] / n[n > 1e-12, None]
    if len(d) < 2:
        return 0.0
    return float(np.arccos(np.clip(np.einsum("ij,ij->i", d[:-1], d[1:]), -1, 1)).sum())


@dataclass
class DistanceMap:
    """Sampled distance map of one family.

    ``u1 (N,)`` start samples, ``u2 (M,)`` end samples (m); ``D (N, M)`` surface geodesic
    distances (m); ``theta (N, M)`` the shooting angle that reaches each sample (rad);
    ``turning (N, M)`` total curvature of each geodesic (rad); ``folds`` the u1 where the shots
    fold over (a sign of non-unique shortest geodesics), with the extent of the fold (m).
    """

    family: int
    u1: np.ndarray
    u2: np.ndarray
    D: np.ndarray
    theta: np.ndarray
    turning: np.ndarray
    folds: list = field(default_factory=list)
    #: (u1, u2) reached by two distinct geodesics whose lengths differ by less than 0.5%
    doubles: list = field(default_factory=list)


def _brackets(surface, frame, starts: list[Origin], reach, pairs: list[tuple[Hit, Hit]], steps: int) -> list[Hit]:
    """Bisect between a hit on the end side and one off it, for each origin of ``starts`` and
    its pair of hits, all origins together; returns the last hit on the end side of each."""
    inside = [a if a.where == "end" else b for a, b in pairs]
    outside = [b if a.where == "end" else a for a, b in pairs]
    for _ in range(steps):
        mids = fire_many(surface, frame, starts, [0.5 * (i.theta + o.theta) for i, o in zip(inside, outside)], reach)
        for k, (mid,) in enumerate(mids):
            if mid.where == "end":
                inside[k] = mid
            else:
                outside[k] = mid
    return inside


def surface_map(surface: Surface, patch: GeodesicPatch, family: int, rows: int = 14, cols: int = 48,
                coarse: int = 10, fine: int = 24, progress: Progress | None = None) -> DistanceMap:
    """Sample D(u1, u2) for one family on ``rows`` interior start points and ``cols`` end points.

    Each start point shoots a coarse fan across the patch (a fan 8 times denser where no shot
    of it lands on the end side), bisects the angles where the fan enters and leaves the end
    side, and shoots a fine fan between them; every stage fires from all start points at once."""
    frame = family_frame(surface, patch, family)
    reach = 0.55 * float(patch.lengths.sum())
    u1 = np.linspace(0, frame.start_length, rows + 2)[1:-1]
    u2 = np.linspace(0, frame.end_length, cols)
    D = np.full((rows, cols), np.nan)
    theta = np.full((rows, cols), np.nan)
    turning = np.full((rows, cols), np.nan)
    folds, doubles = [], []
    report(progress, f"distance map, family {family}", 0, rows)
    starts = origins(surface, frame, u1)
    fans = fire_many(surface, frame, starts, [np.linspace(0, np.pi, coarse + 2)[1:-1]] * rows, reach)
    missed = [i for i, hits in enumerate(fans) if not any(h.where == "end" for h in hits)]
    if missed:  # a narrow view of the end side needs a denser fan
        dense = np.linspace(0, np.pi, 8 * coarse + 2)[1:-1]
        for i, hits in zip(missed, fire_many(surface, frame, [starts[i] for i in missed], [dense] * len(missed), reach)):
            fans[i] = hits
    for i, hits in enumerate(fans):
        if not any(h.where == "end" for h in hits):
            raise_no_hits(family, u1[i])
    # where each fan enters and leaves the end side: bisected unless the fan's first or last shot
    ends = []  # (row, hit on the end side, neighbour off it) per bracket to bisect
    edge_hits = {}
    for i, hits in enumerate(fans):
        on_end = [k for k, h in enumerate(hits) if h.where == "end"]
        k0, k1 = on_end[0], on_end[-1]
        for side, k, out in (("lo", k0, k0 - 1), ("hi", k1, k1 + 1)):
            if k == (0 if side == "lo" else len(hits) - 1):
                edge_hits[i, side] = hits[k]
            else:
                ends.append(((i, side), hits[k], hits[out]))
    bisected = _brackets(surface, frame, [starts[i] for (i, _), _, _ in ends], reach, [(a, b) for _, a, b in ends], 7)
    edge_hits.update({key: hit for (key, _, _), hit in zip(ends, bisected)})
    fine_fans = fire_many(surface, frame, starts,
                          [np.linspace(edge_hits[i, "lo"].theta, edge_hits[i, "hi"].theta, fine) for i in range(rows)],
                          reach)
    for i, fan in enumerate(fine_fans):
        fan = [h for h in fan if h.where == "end"]
        v = np.array([h.u2 for h in fan])
        values = np.array([[h.length, h.theta, total_turning(h.shot.points)] for h in fan])
        branches = _monotone_branches(v)
        if len(branches) > 1:
            # length of the end side reached by more than one sheet of the fan
            folds.append((float(u1[i]), float(sum(np.ptp(v[b]) for b in branches) - np.ptp(v))))
        # D is the shortest of the branches: where the fan folds over, several geodesics from
        # the same start reach the same end point and only the shortest counts
        per_branch = np.stack([_branch_interp(u2, v[b], values[b], k in (0, len(branches) - 1))
                               for k, b in enumerate(branches)])  # (B, M, 3)
        best = np.nanargmin(np.where(np.isnan(per_branch[..., 0]), np.inf, per_branch[..., 0]), axis=0)
        chosen = per_branch[best, np.arange(cols)]
        D[i], theta[i], turning[i] = chosen[:, 0], chosen[:, 1], chosen[:, 2]
        if len(branches) > 1:
            lengths = np.sort(np.where(np.isnan(per_branch[..., 0]), np.inf, per_branch[..., 0]), axis=0)
            lengths[~np.isfinite(lengths)] = np.nan
            with np.errstate(invalid="ignore"):
                near = np.nonzero(lengths[1] - lengths[0] < tol.double_path_rel * lengths[0])[0]
            doubles += [(float(u1[i]), float(u2[j])) for j in near]
        report(progress, f"distance map, family {family}", i + 1, rows)
    return DistanceMap(family, u1, u2, D, theta, turning, folds, doubles)


def raise_no_hits(family: int, u: float):
    from .errors import InfeasiblePatchError

    raise InfeasiblePatchError(
        f"no geodesic from the start side of family {family} (at {u:.3f} m) reaches the opposite side; "
        "the patch is not a convex geodesic quad, pick other corners")


def _monotone_branches(v: np.ndarray) -> list[np.ndarray]:
    """Split the fan's landing positions into runs that are monotone (one per fold sheet)."""
    step = np.sign(np.diff(v))
    cuts = np.nonzero(step[1:] != step[:-1])[0] + 1
    bounds = [0, *cuts.tolist(), len(v) - 1]
    return [np.arange(a, b + 1) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _branch_interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, extend: bool) -> np.ndarray:
    """Interpolate the columns of ``fp`` over one monotone branch at ``x``; NaN outside it.

    With ``extend`` (the first and last branch of the fan) the branch is extended linearly to
    the corners of the side, as its shots stop a bisection short of them."""
    order = np.argsort(xp)
    xp, fp = xp[order], fp[order]
    out = np.stack([np.interp(x, xp, f) for f in fp.T], axis=-1)
    if not extend:
        out[(x < xp[0]) | (x > xp[-1])] = np.nan
    elif len(xp) >= 2:
        lo, hi = x < xp[0], x > xp[-1]
        for mask, a, b in ((lo, 0, 1), (hi, -1, -2)):
            slope = (fp[a] - fp[b]) / (xp[a] - xp[b]) if xp[a] != xp[b] else 0 * fp[a]
            out[mask] = fp[a] + (x[mask, None] - xp[a]) * slope
            far = np.abs(x - xp[a]) > 0.1 * (x[-1] - x[0])
            out[mask & far] = np.nan
    return out


def planar_ends(quad: np.ndarray, family: int, u1: np.ndarray, u2: np.ndarray, lengths: np.ndarray):
    """Planar start and end points ``(..., N, 2)``, ``(..., M, 2)`` of members (u1, u2)."""
    spec = FAMILY_SIDES[family]
    a, b = spec["plane_start"]
    c, d = spec["plane_end"]
    ls, le = lengths[spec["start"][0]], lengths[spec["end"][0]]
    start = quad[..., a, None, :] + (u1[:, None] / ls) * (quad[..., b, None, :] - quad[..., a, None, :])
    end = quad[..., c, None, :] + (u2[:, None] / le) * (quad[..., d, None, :] - quad[..., c, None, :])
    return start, end


def planar_map(quad: np.ndarray, family: int, u1: np.ndarray, u2: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """D_bar(u1, u2, alpha) ``(..., N, M)`` for planar quads ``(..., 4, 2)`` (m)."""
    start, end = planar_ends(quad, family, u1, u2, lengths)
    return np.linalg.norm(start[..., :, None, :] - end[..., None, :, :], axis=-1)
