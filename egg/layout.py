"""The whole layout pipeline: design surface + four corners -> a verified EGG layout.

    patch = geodesic_patch.build(...)          # convex geodesic quad (SCF 2020, 2.2)
    check = check_patch(...)                   # diagonal criterion, K_max, alpha domain
    clad  = cladding.curve(...)                # zero sets of D - D_bar at alpha
    members, connections, notches, supports    # exact geodesics and their crossings

:func:`check_patch` is ``egg check``; :func:`layout` is ``egg layout``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import cladding, curvature, distance_maps, feasibility, geodesic_band, geodesic_patch, parallel, planar_patch, polylines
from . import connections as conn
from . import coverage as cov_mod
from . import holes as holes_mod
from . import lamella as lam
from . import members as mem
from . import notches as notch_mod
from . import supports as sup
from .errors import InfeasiblePatchError
from .progress import Progress, report
from .surface import Surface
from .tolerances import LengthTolerance, tol


@dataclass
class PatchCheck:
    """Everything ``egg check`` reports about a patch."""

    patch: geodesic_patch.GeodesicPatch
    maps: dict
    criterion: feasibility.DiagonalCriterion
    scan: cladding.AlphaScan
    injectivity: curvature.InjectivityCheck
    developable: bool
    #: warnings where the shooting fans fold over (non-unique shortest geodesics)
    folds: list[str] = field(default_factory=list)
    #: holes of the mesh inside the patch (:class:`egg.holes.Hole`), largest first
    holes: list = field(default_factory=list)
    #: the coverage by shortest geodesics (:class:`egg.coverage.Coverage`): measured where the
    #: fans fold, since the fix depends on it, else on request (:func:`coverage_of`)
    coverage: cov_mod.Coverage | None = None

    @property
    def warnings(self) -> list[str]:
        return ([] if self.injectivity.unique else [self.injectivity.message()]) + self.folds

    @property
    def domain(self):
        """The widest feasible alpha interval (rad), or None."""
        return None if self.developable else self.scan.domain()

    @property
    def intervals(self) -> list[tuple[float, float]]:
        """Every feasible alpha interval (rad), in increasing order."""
        return [] if self.developable else self.scan.intervals()

    def problem(self) -> str | None:
        """Why no layout exists, in one sentence, or None."""
        if self.holes:
            more = f" ({len(self.holes)} holes; the largest named)" if len(self.holes) > 1 else ""
            return self.holes[0].message() + more
        if self.developable:
            a, miss = self.criterion.development()
            inj = self.injectivity
            unrolls = (f"its geodesic quad unrolls flat at alpha = {np.degrees(a):.1f} deg with both diagonals matched "
                       f"to {1000 * miss:.2g} mm, the mesh's noise being {1000 * inj.noise:.2g} mm; "
                       if np.isfinite(miss) else "")
            return (f"the patch is developable ({unrolls}integrated |K| = {inj.total_abs_curvature:.2g} rad), so the "
                    "criterion (e - e_bar)(f - f_bar) < 0 degenerates and no elastic geodesic grid can encode its "
                    "shape; choose a doubly curved patch")
        if self.domain is None:
            fix = self.fix() or ("move the corners so that the patch is a convex geodesic quad over a doubly curved "
                                 "region")
            return f"no feasible alpha: {self.scan.main_reason()}; {fix}"
        return None

    def noise_is_the_cause(self) -> bool:
        """Whether the mesh's noise, not its shape, dominates the fitted curvature: the noise's
        part of the integrated |K| is more than 1/``tol.developable_noise_factor`` of it and
        the patch is curved beyond ``tol.developable_total_curvature``."""
        inj = self.injectivity
        return (inj.total_abs_curvature >= tol.developable_total_curvature
                and tol.developable_noise_factor * inj.noise_curvature > inj.total_abs_curvature)

    def fix(self) -> str | None:
        """The fix that works where members cannot be laid out, from the cause the check sees:
        noise (:meth:`noise_is_the_cause`) asks for ``--smooth``, shooting fans that fold over
        (a region that shortest geodesics avoid, such as a peak) for ``--split auto``; None
        where neither is seen (the member's own message names ``--refine`` or ``--alpha``)."""
        if self.noise_is_the_cause():
            return SMOOTH_FIX
        if self.folds:
            return SPLIT_FIX if self.coverage is None or self.coverage.regions else FOLD_FIX
        return None


#: the fix named where noise is the cause (Taubin smoothing, :mod:`egg.smoothing`)
SMOOTH_FIX = ("the mesh's noise hides much of its curvature (egg check prints the mesh noise): smooth the scan with "
              f"--smooth {tol.smooth_iterations} (Taubin) and run again")
#: the fix named where shortest geodesics fold over a region (a peak): modules split across it
SPLIT_FIX = ("shortest geodesics fold over part of the patch (see egg check's coverage), so no single grid "
             "covers it: lay it out as modules with --split auto")
#: the fix named where they fold but every part of the patch is still crossed: nothing to split over
FOLD_FIX = ("shortest geodesics fold over part of the patch (a peak) yet leave none of it uncovered, so modules "
            "split over it do not help: move the corners so that the patch avoids the peak")


def patch_offsets(surface: Surface, patch: geodesic_patch.GeodesicPatch) -> np.ndarray:
    """Signed offset (m) of every mesh vertex from the patch boundary: positive inside."""
    loop = patch.boundary_loop()
    curve = polylines.sided_curve(loop, surface.nearest_vertex_normals(loop), sign=patch.orientation)
    return curve.project(surface.vertices)[2]


def inside_patch(surface: Surface, patch: geodesic_patch.GeodesicPatch) -> np.ndarray:
    """Boolean mask of the mesh vertices inside the patch boundary."""
    return patch_offsets(surface, patch) > 0


def check_patch(surface: Surface, corners, alpha_samples: int = 721, progress: Progress | None = None) -> PatchCheck:
    """Feasibility of the patch framed by ``corners``: the geodesic quad, the distance maps, the
    diagonal criterion over alpha, the feasible alpha domain and the injectivity bound.

    The steps that need nothing of each other run on two cores (:mod:`egg.parallel`): the quad
    and its diagonals (:func:`quad_and_diagonals`, the edge-flip solver) in a child process while
    the tracer is built here (on a surface that has a solver built already, here), then both
    distance maps (family 1's in a child) beside what lies inside the quad
    (:func:`patch_extent`, in another child)."""
    report(progress, "boundary geodesics", 0, 1)
    reuse = "tracer" in surface.__dict__ or "edge_flip" in surface.__dict__  # no gain in forking
    quad = parallel.start(lambda: quad_and_diagonals(surface, corners), fork=not reuse)
    try:
        surface.prepare_tracing()
        patch, (e, f) = quad.result()
    finally:
        quad.cancel()
    report(progress, "boundary geodesics", 1, 1)
    lo, hi = planar_patch.alpha_range(patch.lengths)
    if not np.isfinite(lo):
        raise InfeasiblePatchError("no convex planar quad has these side lengths; move the corners")
    extent = parallel.start(lambda: patch_extent(surface, patch))
    try:
        map0, map1 = parallel.both(lambda: _map_or_error(surface, patch, 0, progress),
                                   lambda: _map_or_error(surface, patch, 1, None))
        offsets, gaps, inj = extent.result()
    finally:
        extent.cancel()
    for m in (map0, map1):
        if isinstance(m, InfeasiblePatchError):  # where the shots stopped at a hole, the hole is the reason
            raise (InfeasiblePatchError(gaps[0].message()) if gaps else m)
    report(progress, "distance map, family 1", map1.D.shape[0], map1.D.shape[0])
    alphas = np.linspace(lo, hi, alpha_samples)
    crit = feasibility.criterion(patch, e, f, alphas)
    maps = {0: map0, 1: map1}
    inj = inj.with_longest(float(max(np.nanmax(m.D) for m in maps.values())))
    developable = crit.is_developable(inj.total_abs_curvature, inj.noise)
    scan = cladding.scan(maps, patch.lengths, crit.holds, alphas)
    folds = []
    for fam, m in maps.items():
        if m.folds:
            u, jump = max(m.folds, key=lambda x: x[1])
            folds.append(f"family {fam}: the geodesics shot from the start side fold over ({len(m.folds)} of "
                            f"{len(m.u1)} start points; worst at {u:.3f} m along it, where {1000 * jump:.0f} mm of the "
                            "opposite side is reached twice): shortest geodesics are not unique there")
    cover = cov_mod.diagnose(surface, patch, offsets > 0, maps, progress=progress) if folds else None
    return PatchCheck(patch, maps, crit, scan, inj, developable, folds, gaps, cover)


def _map_or_error(surface: Surface, patch, family: int, progress: Progress | None):
    """The distance map of ``family``, or the InfeasiblePatchError that stopped it."""
    try:
        return distance_maps.surface_map(surface, patch, family, progress=progress)
    except InfeasiblePatchError as exc:
        return exc


def quad_and_diagonals(surface: Surface, corners) -> tuple[geodesic_patch.GeodesicPatch, tuple[float, float]]:
    """The geodesic quad (:func:`egg.geodesic_patch.build`) and its diagonal lengths ``(e, f)``
    (m): what the six shortest geodesics between the corners give. The diagonals are found in a
    child process (:mod:`egg.parallel`) beside the sides, sharing the whole-mesh solver built
    for both; on meshes whose paths are found on bands of their own
    (:mod:`egg.geodesic_band`), one after the other, as two bands at once would double the
    memory."""
    ids = geodesic_patch.corner_vertices(surface, corners)
    shared = geodesic_band.prepare(surface)
    diagonals = parallel.start(lambda: tuple(feasibility.diagonal_lengths(surface, ids)[:2]), fork=shared)
    try:
        return geodesic_patch.build(surface, ids), diagonals.result()
    finally:
        diagonals.cancel()


def patch_extent(surface: Surface, patch: geodesic_patch.GeodesicPatch):
    """What lies inside the quad: every vertex's offset from its boundary (m,
    :func:`patch_offsets`), the holes inside it (:func:`egg.holes.inside`) and the curvature
    fits over it (:func:`egg.curvature.injectivity`, without the longest geodesic yet)."""
    offsets = patch_offsets(surface, patch)
    gaps = holes_mod.inside(surface, offsets > surface.mean_edge_length)
    return offsets, gaps, curvature.injectivity(surface, offsets > 0, np.nan, float(patch.lengths.mean()))


def coverage_of(surface: Surface, check: PatchCheck, progress: Progress | None = None) -> cov_mod.Coverage:
    """The coverage of a checked patch (:func:`egg.coverage.diagnose`), measured once."""
    if check.coverage is None:
        check.coverage = cov_mod.diagnose(surface, check.patch, inside_patch(surface, check.patch), check.maps,
                                          progress=progress)
    return check.coverage


@dataclass
class Layout:
    """A finished layout: the check, alpha, planar quad, members, connections, notches, supports."""

    surface: Surface
    check: PatchCheck
    alpha: float
    quad: np.ndarray
    curves: dict
    members: list
    connections: list
    notches: list
    supports: list
    lamella: lam.Lamella
    notch_tolerance: float
    spacing: str
    warnings: list[str]
    #: the feasible interval (rad) that ``alpha`` lies in
    alpha_range: tuple[float, float] = (np.nan, np.nan)
    #: condition (i)'s accepted length mismatch (:class:`egg.tolerances.LengthTolerance`)
    length_tolerance: LengthTolerance = field(default_factory=LengthTolerance)


@dataclass
class Plan:
    """What the members of a patch are solved on: its ``check``, ``alpha`` (rad) in the feasible
    interval ``alpha_range`` (rad), the planar quad ``quad (4, 2)`` (m) and the cladding curves
    of both families at alpha."""

    check: PatchCheck
    alpha: float
    alpha_range: tuple[float, float]
    quad: np.ndarray
    curves: dict

    @property
    def tolerance(self) -> LengthTolerance:
        """Condition (i)'s accepted mismatch: ``tol.length_rel_fallback`` of a member's length,
        or the mesh's noise level where that is larger (issue 12, item 2)."""
        return LengthTolerance(tol.length_rel_fallback, float(self.check.injectivity.noise))


def plan(surface: Surface, corners, alpha: float | str = "auto", check: PatchCheck | None = None,
         progress: Progress | None = None) -> Plan:
    """Check the patch (or reuse ``check``), choose alpha (rad or "auto") and find the cladding
    curves; raises InfeasiblePatchError with the reason."""
    check = check_patch(surface, corners, progress=progress) if check is None else check
    problem = check.problem()
    if problem:
        raise InfeasiblePatchError(problem)
    if alpha == "auto":
        alpha = cladding.choose_alpha(check.scan)
    elif check.scan.interval_of(alpha) is None:
        shown = " or ".join(f"[{np.degrees(lo):.1f}, {np.degrees(hi):.1f}]" for lo, hi in check.intervals)
        raise InfeasiblePatchError(
            f"alpha = {np.degrees(alpha):.1f} deg is outside the feasible domain {shown} deg; pick one inside "
            "or use --alpha auto")
    patch = check.patch
    quad = planar_patch.corners(patch.lengths, alpha)
    curves = {fam: cladding.curve(check.maps[fam], quad, patch.lengths) for fam in (0, 1)}
    for fam in (0, 1):
        if not np.all(np.isfinite(curves[fam].u2)):
            raise InfeasiblePatchError(f"family {fam} has no cladding function at this alpha; use --alpha auto")
    return Plan(check, float(alpha), check.scan.interval_of(alpha), quad, curves)


def layout(surface: Surface, corners, alpha: float | str = "auto", members: tuple[int, int] = tol.default_members,
           spacing: str = "uniform", width: float | None = None, thickness: float | None = None,
           material: str = "limewood", add_supports=(), remove_supports=(), supports: list[int] | None = None,
           notch_tolerance: float = tol.notch, starts: dict | None = None, check: PatchCheck | None = None,
           progress: Progress | None = None) -> Layout:
    """Compute the EGG layout. ``alpha`` in radians or "auto"; ``members`` = (n_g, n_h) counts
    including the boundary members; lengths in metres. ``starts`` = {family: u1 array} fixes
    the inner members' start positions of a family (modules); ``check`` reuses a patch check.
    Raises InfeasiblePatchError with the reason.

    With alpha "auto", where no exact members exist at the chosen alpha (a member that cannot
    match its lengths), the next candidates of :func:`egg.cladding.alpha_candidates` are tried
    (at most ``tol.alpha_tries`` in all; not where the mesh's noise is the cause), and the
    layout warns which alpha it took instead."""
    p = plan(surface, corners, alpha, check, progress)
    candidates = [p.alpha] if alpha != "auto" or p.check.noise_is_the_cause() else \
        cladding.alpha_candidates(p.check.scan, p.alpha)
    failed = []
    starts = starts or {}
    for a in candidates:
        try:
            p = p if a == p.alpha else plan(surface, corners, a, p.check, progress)
            report(progress, "exact members", 0, 2)
            first = members[0] if starts.get(0) is None else len(starts[0]) + 2  # family 1's first member id
            fam0, fam1 = parallel.both(
                lambda: mem.layout_family(surface, p.check.patch, p.curves[0], p.quad, members[0], spacing, 0,
                                          starts.get(0), p.tolerance),
                lambda: mem.layout_family(surface, p.check.patch, p.curves[1], p.quad, members[1], spacing, first,
                                          starts.get(1), p.tolerance))
            break
        except InfeasiblePatchError as exc:
            failed.append((a, exc))
    else:
        exc = failed[0][1]
        if len(failed) > 1:
            exc = InfeasiblePatchError(f"{exc} (alpha auto also tried "
                                       f"{', '.join(f'{np.degrees(a):.1f}' for a, _ in failed[1:])} deg)")
        raise with_fix(exc, p.check) from None
    report(progress, "exact members", 2, 2)
    result = assemble(surface, p, fam0, fam1, spacing, width=width, thickness=thickness, material=material,
                      add_supports=add_supports, remove_supports=remove_supports, supports=supports,
                      notch_tolerance=notch_tolerance)
    if failed:
        result.warnings.insert(0, f"alpha auto took {np.degrees(p.alpha):.2f} deg: at "
                                  f"{', '.join(f'{np.degrees(a):.1f}' for a, _ in failed)} deg "
                                  f"{str(failed[0][1]).split('; ')[0]}")
    return result


def with_fix(exc: InfeasiblePatchError, check: PatchCheck) -> InfeasiblePatchError:
    """A member solver's error with the fix the patch check sees (:meth:`PatchCheck.fix`)."""
    fix = check.fix()
    return exc if fix is None else InfeasiblePatchError(f"{exc}; the cause: {fix}")


def assemble(surface: Surface, p: Plan, fam0: list, fam1: list, spacing: str = "uniform",
             width: float | None = None, thickness: float | None = None, material: str = "limewood",
             add_supports=(), remove_supports=(), supports: list[int] | None = None,
             notch_tolerance: float = tol.notch) -> Layout:
    """The layout of solved members: their connections, notches, supports, lamella and warnings."""
    check, patch = p.check, p.check.patch
    by_id = {m.id: m for m in fam0 + fam1}
    connections = conn.connect(surface, fam0, fam1)
    notches = notch_mod.notches(connections, by_id, notch_tolerance)
    radius = curvature.fit_radius(surface, float(patch.lengths.mean()))
    ids = sup.default_supports(by_id, connections, surface, radius) if supports is None else list(supports)
    ids = sorted((set(ids) | set(add_supports)) - set(remove_supports))
    support_list = sup.supports(surface, connections, ids)
    size = float(np.ptp(np.vstack(patch.sides), axis=0).max())
    section = lam.size(size, width, thickness, material)
    longest = max(m.length for m in by_id.values())
    inj = check.injectivity.with_longest(longest)
    warnings = ([] if inj.unique else [inj.message()]) + check.folds + section.warnings()
    if check.folds and check.coverage is not None:  # measured where the fans fold
        warnings += check.coverage.messages()
    return Layout(surface, check, p.alpha, p.quad, p.curves, fam0 + fam1, connections, notches, support_list,
                  section, notch_tolerance, spacing, warnings, p.alpha_range, p.tolerance)


def trial_problem(surface: Surface, corners, check: PatchCheck,
                  members: tuple[int, int] = tol.default_members) -> str | None:
    """Why no layout exists, or None: :meth:`PatchCheck.problem`, and where that finds none, the
    cheap part of the layout itself (``members`` exact members per family at alpha auto), so that
    ``egg check`` calls a patch feasible only where ``egg layout`` lays it out."""
    problem = check.problem()
    if problem is not None:
        return problem
    try:
        layout(surface, corners, members=members, check=check)
    except InfeasiblePatchError as exc:
        return f"the alpha scan finds feasible alphas, but no layout exists at alpha auto: {exc}"
    return None
