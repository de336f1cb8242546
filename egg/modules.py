"""Modules: splitting a patch along shortest geodesics so that no smoothing is needed
(SCF 2020, Section 3.1, Figure 4).

A split is a shortest geodesic from a point P on one side to a point Q on the opposite side.
Splits of one direction cut the patch into a row (or column) of modules; a grid of corner
points cuts it into a grid. Each module is a convex geodesic quad with shortest-geodesic sides,
with its own alpha and planar quad. Neighbours share their common boundary lamella (a boundary
member, so it has no notches) and the supports on it: the members that cross it continue from
one module into the next at the same positions, the modules' members being solved jointly
(:func:`layout_grid`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import coverage as cov_mod
from . import geodesic_patch, polylines
from . import members as mem
from .contracts import modules as contract
from .contracts.check import Region
from .errors import InfeasiblePatchError
from .layout import Layout, assemble, check_patch, coverage_of, plan
from .progress import Progress, report
from .surface import Surface
from .tolerances import tol


@dataclass
class Split:
    """A module boundary from ``p`` to ``q`` (m, mesh vertices ``vertices``), across ``sides``."""

    p: np.ndarray
    q: np.ndarray
    sides: tuple[int, int]
    vertices: tuple[int, int]


def _side_position(patch: geodesic_patch.GeodesicPatch, point) -> tuple[int, float, float]:
    """Nearest side of a point: (side, arc length along it from its corner, distance)."""
    best = None
    for k, side in enumerate(patch.sides):
        seg = np.diff(side, axis=0)
        t = np.clip(np.einsum("ij,ij->i", point - side[:-1], seg) / np.einsum("ij,ij->i", seg, seg), 0, 1)
        foot = side[:-1] + t[:, None] * seg
        d = np.linalg.norm(foot - point, axis=1)
        j = int(np.argmin(d))
        s = polylines.arclength(side)[j] + t[j] * np.linalg.norm(seg[j])
        if best is None or d[j] < best[2]:
            best = (k, float(s), float(d[j]))
    return best


def parse_splits(surface: Surface, patch: geodesic_patch.GeodesicPatch, pairs) -> list[Split]:
    """User splits: pairs of 3D points (m), each on opposite sides, all across the same two sides."""
    splits = []
    for p, q in pairs:
        (kp, _, _), (kq, _, _) = _side_position(patch, np.asarray(p, float)), _side_position(patch, np.asarray(q, float))
        if (kp - kq) % 4 != 2:
            raise InfeasiblePatchError(f"split points {list(p)} and {list(q)} lie on sides {kp} and {kq}; the two "
                                       "points of a split must lie on opposite sides (0 and 2, or 1 and 3)")
        if kp in (1, 2):  # P on side 0 (splits 0 -> 2) or on side 3 (splits 3 -> 1)
            p, q, kp, kq = q, p, kq, kp
        vp, vq = surface.snap_to_vertex(p), surface.snap_to_vertex(q)
        splits.append(Split(surface.vertices[vp], surface.vertices[vq], (kp, kq), (vp, vq)))
    if len({s.sides for s in splits}) > 1:
        raise InfeasiblePatchError("all splits must cross the same pair of sides (a row of modules); "
                                   "use --module-grid for a grid of modules")
    return splits


def _module_check(surface: Surface, corners, cache: dict):
    """(PatchCheck, Coverage) of the module with these corner vertex ids, computed once per run."""
    key = tuple(int(c) for c in corners)
    if key not in cache:
        ch = check_patch(surface, list(key))
        cache[key] = (ch, coverage_of(surface, ch))
    return cache[key]


def auto_splits(surface: Surface, patch: geodesic_patch.GeodesicPatch, coverage: cov_mod.Coverage,
                progress: Progress | None = None, cache: dict | None = None) -> list[list[Split]]:
    """Splits over the uncovered regions, found by search.

    For each region, candidate split lines run from side 0 to side 2 (or 3 to 1) through its
    worst point, proportionally placed between the other two sides, and shifted and tilted
    around that by up to 8% of the side length. The module boundary is the *shortest* geodesic
    between the two split points (SCF 2020 asks for shortest-geodesic sides), which need not
    pass exactly over the peak, so every candidate is judged by its modules: all feasible
    first, then the least uncovered area, then the fewest folding fans (:func:`score`). Returns
    ``(score, split)`` for the candidate splits whose modules are convex geodesic quads, best
    first."""
    if not coverage.regions:
        return []
    x = np.asarray(coverage.regions[0].worst)
    d = [_side_position_distance(patch, k, x) for k in range(4)]
    direction = (0, 2) if d[3] + d[1] >= d[0] + d[2] else (3, 1)  # the shorter split line
    other = (3, 1) if direction == (0, 2) else (0, 2)
    t0 = d[other[0]] / (d[other[0]] + d[other[1]])
    a, b = direction
    side_a = patch.sides[a] if a == 0 else patch.sides[a][::-1]
    side_b = patch.sides[b][::-1] if b == 2 else patch.sides[b]
    candidates = [(0.0, 0.0), (-0.03, -0.03), (0.03, 0.03), (-0.03, 0.03), (0.03, -0.03), (-0.08, 0.08), (0.08, -0.08)]
    ranked = []
    for k, (da, db) in enumerate(candidates):
        report(progress, "searching split lines", k, len(candidates))
        pa = polylines.point_at(side_a, np.clip(t0 + da, 0.1, 0.9) * patch.lengths[a])[0]
        pb = polylines.point_at(side_b, np.clip(t0 + db, 0.1, 0.9) * patch.lengths[b])[0]
        try:
            split = parse_splits(surface, patch, [(pa, pb)])
            ranked.append((score(surface, node_grid(patch, split), cache), k, split))
        except InfeasiblePatchError:
            continue
    report(progress, "searching split lines", len(candidates), len(candidates))
    return [(sc, split) for sc, _, split in sorted(ranked, key=lambda r: r[:2])]


def score(surface: Surface, nodes: list[list[int]], cache: dict | None = None) -> tuple[int, float, int]:
    """How well the modules of a node grid cover the patch, lower is better: the number of
    modules with a problem, the summed uncovered area share of every family of every module
    (per family, so a region covered by one family but not the other counts), and the number
    of folding fans. Raises InfeasiblePatchError where a module is no convex geodesic quad."""
    problems, uncovered, folds = 0, 0.0, 0
    for cs in module_corners(nodes).values():
        ch, c = _module_check(surface, cs, {} if cache is None else cache)
        problems += ch.problem() is not None
        uncovered += float(sum(c.family_shares))
        folds += len(ch.maps[0].folds) + len(ch.maps[1].folds)
    return problems, uncovered, folds


def _side_position_distance(patch, k, x) -> float:
    side = patch.sides[k]
    return float(np.min(np.linalg.norm(side - x, axis=1)))


def node_grid(patch: geodesic_patch.GeodesicPatch, splits: list[Split]) -> list[list[int]]:
    """Module corners as a grid of vertex ids ``nodes[i][j]``: i runs along side 0 (from corner 0
    to 1), j along side 3 (from corner 0 to 3). Module (i, j) has the corners nodes[i][j],
    nodes[i+1][j], nodes[i+1][j+1], nodes[i][j+1], so every module keeps the parent's
    orientation and corner 0 where the parent has it."""
    c = list(patch.corner_vertices)
    if not splits:
        return [[c[0], c[3]], [c[1], c[2]]]
    start = splits[0].sides[0]
    along = patch.sides[0] if start == 0 else patch.sides[3][::-1]
    side = polylines.sided_curve(np.asarray(along), np.zeros_like(along))
    order = sorted(splits, key=lambda sp: side.project(sp.p[None])[0][0])
    ps, qs = [s.vertices[0] for s in order], [s.vertices[1] for s in order]
    if start == 0:  # splits from side 0 to side 2: a row of modules
        return [[p, q] for p, q in zip([c[0]] + ps + [c[1]], [c[3]] + qs + [c[2]])]
    return [[c[0]] + ps + [c[3]], [c[1]] + qs + [c[2]]]  # from side 3 to side 1: a column


@dataclass
class SharedLamella:
    """The common boundary member of modules ``a`` and ``b`` (module indices, member ids) and the
    largest distance (m) between their connections along it."""

    modules: tuple[int, int]
    members: tuple[int, int]
    connections: list[tuple[int, int]]
    max_offset: float


@dataclass
class ModularLayout:
    surface: Surface
    parent: geodesic_patch.GeodesicPatch
    splits: list[Split]
    modules: list[Layout]
    shared: list[SharedLamella]
    shared_supports: list[dict]
    coverage_single: cov_mod.Coverage
    coverage_modules: list[cov_mod.Coverage]
    warnings: list[str] = field(default_factory=list)
    #: the module corners as vertex ids, nodes[i][j] (i along side 0, j along side 3)
    nodes: list = field(default_factory=list)


def module_corners(nodes: list[list[int]]) -> dict:
    """Corner vertex ids of every module (i, j) of a node grid, in module order (row by row)."""
    a, b = len(nodes) - 1, len(nodes[0]) - 1
    return {(i, j): [nodes[i][j], nodes[i + 1][j], nodes[i + 1][j + 1], nodes[i][j + 1]]
            for j in range(b) for i in range(a)}


def layout_modules(surface: Surface, corners, splits="auto", members: tuple[int, int] = tol.default_members,
                   progress: Progress | None = None, **options) -> ModularLayout:
    """Split the patch (``splits`` = "auto" or pairs of points, all across the same two sides)
    into a row or column of modules and lay out every module (:func:`layout_grid`). With
    "auto", when no split line works (a steep peak), four modules meet at the top of the peak."""
    parent = check_patch(surface, corners, progress=progress)
    single = coverage_of(surface, parent, progress)
    if splits != "auto":
        chosen = parse_splits(surface, parent.patch, splits)
        return layout_grid(surface, parent.patch, node_grid(parent.patch, chosen), members, single, chosen,
                           progress=progress, **options)
    if not single.regions:
        raise InfeasiblePatchError("--split auto found no uncovered region to split over; lay out the patch as "
                                   "it is, or give the split points yourself")
    cache: dict = {}  # module checks, shared by the search and the layouts
    ranked = [(sc, node_grid(parent.patch, split), split)
              for sc, split in auto_splits(surface, parent.patch, single, progress, cache)]
    # four modules meeting at the top of a peak, whose sides run from the top outwards: ranked
    # with the split lines by the same score, so it wins where a line leaves the top uncovered
    lines, problems = len(ranked), []
    star = _star_nodes(surface, parent.patch, single)
    try:
        ranked.append((score(surface, star, cache), star, []))
    except InfeasiblePatchError as exc:
        problems.append(str(exc))
    for _, nodes, chosen in sorted(ranked, key=lambda r: r[0]):  # the best whose modules can all be laid out
        try:
            return layout_grid(surface, parent.patch, nodes, members, single, chosen, progress=progress, cache=cache,
                               **dict(options))
        except InfeasiblePatchError as exc:
            problems.append(str(exc))
    raise InfeasiblePatchError(f"none of the {lines} usable split lines, nor four modules meeting at the peak, "
                               f"gives modules that can be laid out ({problems[0]}); give the split points "
                               "yourself with --split or --module-grid, or refine the mesh")


def _star_nodes(surface: Surface, patch: geodesic_patch.GeodesicPatch, coverage: cov_mod.Coverage) -> list[list[int]]:
    """A 2 x 2 node grid whose middle node is the worst uncovered point (the top of the peak)
    and whose side nodes sit on the four sides in the same proportions."""
    x = np.asarray(coverage.regions[0].worst)
    d = [_side_position_distance(patch, k, x) for k in range(4)]
    ta, tb = d[3] / (d[3] + d[1]), d[0] / (d[0] + d[2])  # along side 0 and along side 3
    s = patch.sides

    def at(side, t, length):
        return surface.snap_to_vertex(polylines.point_at(side, t * length)[0])

    m0, m2 = at(s[0], ta, patch.lengths[0]), at(s[2][::-1], ta, patch.lengths[2])
    m3, m1 = at(s[3][::-1], tb, patch.lengths[3]), at(s[1], tb, patch.lengths[1])
    c = list(patch.corner_vertices)
    return [[c[0], m3, c[3]], [m0, surface.snap_to_vertex(x), m2], [c[1], m1, c[2]]]


def layout_corner_grid(surface: Surface, points, shape: tuple[int, int], members: tuple[int, int] = tol.default_members,
                       progress: Progress | None = None, **options) -> ModularLayout:
    """Modules from a grid of corner points given by the user: ``shape`` = (A, B) modules along
    side 0 and side 3, ``points`` the (A + 1) x (B + 1) corners (m) row by row: the first row
    runs along side 0 from corner 0, the last along side 2; each is snapped to a vertex."""
    a, b = shape
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if a < 1 or b < 1 or len(points) != (a + 1) * (b + 1):
        raise InfeasiblePatchError(f"a grid of {a} x {b} modules needs {(a + 1) * (b + 1)} corner points, "
                                   f"got {len(points)}; list them row by row")
    ids = [surface.snap_to_vertex(p) for p in points]
    nodes = [[ids[j * (a + 1) + i] for j in range(b + 1)] for i in range(a + 1)]
    outer = [nodes[0][0], nodes[a][0], nodes[a][b], nodes[0][b]]
    parent = check_patch(surface, outer, progress=progress)
    single = coverage_of(surface, parent)
    return layout_grid(surface, parent.patch, nodes, members, single, [], progress=progress, **options)


def layout_grid(surface: Surface, parent: geodesic_patch.GeodesicPatch, nodes: list[list[int]],
                members: tuple[int, int], single: cov_mod.Coverage, splits: list[Split],
                progress: Progress | None = None, cache: dict | None = None, spacing: str = "uniform",
                width: float | None = None, thickness: float | None = None, material: str = "limewood",
                notch_tolerance: float = tol.notch) -> ModularLayout:
    """Lay out the modules of a corner grid jointly, so that shared connections coincide.

    A member crossing a shared lamella continues in the next module from the very point where it
    ends: the members of a family form chains across the modules of a column (family 0) or a row
    (family 1), each chain free only at its start on the parent's side 0 or 3. Each chain is
    solved as one (:func:`_solve_chain`): a start of the first member (nudged off mesh vertices
    as a lone member would be) is kept only when every continuation, from exactly where the
    previous piece ends, meets conditions (i) and (ii) in its own module. Where no start does,
    the continuation is nudged instead and the gap is warned about, naming the lamella. Member
    counts are for the whole patch, shared out in proportion to the modules' widths and heights
    (at least 3 per module)."""
    from . import lamella as lam

    size = float(np.ptp(np.vstack(parent.sides), axis=0).max())
    section = lam.size(size, width, thickness, material)
    a, b = len(nodes) - 1, len(nodes[0]) - 1
    corner = module_corners(nodes)
    cells = list(corner)
    cache = {} if cache is None else cache
    checks, coverage = {}, {}
    for i, j in cells:
        checks[i, j], coverage[i, j] = _module_check(surface, corner[i, j], cache)
        problem = checks[i, j].problem()
        if problem:
            raise InfeasiblePatchError(f"module {j * a + i} is not feasible: {problem}")
    widths = np.array([checks[i, 0].patch.lengths[0] for i in range(a)])
    heights = np.array([checks[0, j].patch.lengths[3] for j in range(b)])
    n0 = np.maximum(3, np.round(members[0] * widths / widths.sum()).astype(int))  # family 0, per column
    n1 = np.maximum(3, np.round(members[1] * heights / heights.sum()).astype(int))  # family 1, per row
    plans, solvers = {}, {}
    for k, (i, j) in enumerate(cells):
        try:
            plans[i, j] = plan(surface, corner[i, j], check=checks[i, j])
        except InfeasiblePatchError as exc:
            raise InfeasiblePatchError(f"module {k}: {exc}") from None
        for fam, first in ((0, 0), (1, int(n0[i]))):
            p = plans[i, j]
            solvers[i, j, fam] = mem.FamilySolver(surface, p.check.patch, p.curves[fam], p.quad, first, p.tolerance)
    chains = [(0, [(i, j) for j in range(b)], int(n0[i])) for i in range(a)]
    chains += [(1, [(i, j) for i in range(a)], int(n1[j])) for j in range(b)]
    for done, (fam, chain, count) in enumerate(chains):
        report(progress, "members across the modules", done, len(chains))
        first = solvers[chain[0] + (fam,)]
        for u1 in mem.positions(first.clad, count, spacing):
            try:
                _solve_chain([solvers[c + (fam,)] for c in chain], float(u1))
            except InfeasiblePatchError as exc:
                raise InfeasiblePatchError(f"family {fam} across modules "
                                           f"{', '.join(str(j * a + i) for i, j in chain)}: {exc}") from None
    report(progress, "members across the modules", len(chains), len(chains))
    results, shared = {}, []
    for k, (i, j) in enumerate(cells):
        results[i, j] = assemble(surface, plans[i, j], solvers[i, j, 0].finish(), solvers[i, j, 1].finish(), spacing,
                                 width=section.width, thickness=section.thickness, material=section.material,
                                 notch_tolerance=notch_tolerance)
        if i:
            shared.append(_shared(results[i - 1, j], results[i, j], k - 1, k, 0))
        if j:
            shared.append(_shared(results[i, j - 1], results[i, j], k - a, k, 1))
    ordered = [results[c] for c in cells]
    coverages = [coverage[c] for c in cells]
    fix = ("put a module corner there (--module-grid through it), or use --split auto, which ranks splits by "
           "what each family leaves uncovered")
    warnings = [f"module {k}: {m}" for k, c in enumerate(coverages) for m in c.messages(fix)]
    for s in shared:
        if s.max_offset > tol.shared_offset:
            warnings.append(f"modules {s.modules[0]} and {s.modules[1]}: on their shared lamella (member "
                            f"{s.members[0]} of module {s.modules[0]}, member {s.members[1]} of module "
                            f"{s.modules[1]}) connections are up to {1000 * s.max_offset:.2f} mm apart: no member "
                            "across it matches its lengths in both modules from the same point; refine the mesh "
                            "(--refine) for exact shared connections")
    return ModularLayout(surface, parent, splits, ordered, shared, _shared_supports(ordered), single,
                         coverages, warnings, nodes)


def _solve_chain(solvers: list, u1: float) -> None:
    """Solve one member continued across modules (``solvers``: its family's
    :class:`~egg.members.FamilySolver` in each module, in order) from start ``u1`` (m) in the
    first module. Every piece after the first starts exactly where the previous one ends (the
    same point of the shared lamella, the same boundary coordinate on both sides of it); the
    first piece's start is tried in the order a lone member would be (nudged off mesh vertices)
    until all pieces meet condition (i) within their module's tolerance without crossing their
    neighbours. If no start gives that, the first piece a lone member would take is kept and each
    continuation is nudged (its connection on the shared lamella then moves: warned by
    :func:`layout_grid`)."""

    def attempt(level: int, u: float, free: bool):
        solver = solvers[level]
        try:
            for cand in solver.candidates(u, nudge=free):
                if solver.crosses(cand):
                    continue
                rest = [] if level == len(solvers) - 1 else attempt(level + 1, float(cand.hit.u2), False)
                if rest is not None:
                    return [cand] + rest
        except InfeasiblePatchError:
            pass
        return None

    found = attempt(0, u1, True)
    if found is not None:
        for solver, cand in zip(solvers, found):
            solver.take(cand)
        return
    start = u1
    for k, solver in enumerate(solvers):
        start = solver.solve(start, fixed=k > 0).u2


def _shared(a: Layout, b: Layout, ia: int, ib: int, along: int) -> SharedLamella:
    """Module a's last member of family ``along`` is module b's first one."""
    ma = [m for m in a.members if m.family == along][-1]
    mb = [m for m in b.members if m.family == along][0]
    k = along
    ca = sorted((c for c in a.connections if (c.g, c.h)[k] == ma.id), key=lambda c: c.s[k])
    cb = sorted((c for c in b.connections if (c.g, c.h)[k] == mb.id), key=lambda c: c.s[k])
    if len(ca) != len(cb):
        raise InfeasiblePatchError(f"modules {ia} and {ib} have {len(ca)} and {len(cb)} connections on their shared "
                                   "lamella; give both the same member count across the split")
    offset = max(float(np.linalg.norm(x.point - y.point)) for x, y in zip(ca, cb))
    return SharedLamella((ia, ib), (ma.id, mb.id), [(x.id, y.id) for x, y in zip(ca, cb)], offset)


def _shared_supports(results: list[Layout], tolerance: float = tol.shared_support) -> list[dict]:
    """Supports of different modules at the same place (within ``tolerance``, m)."""
    out = []
    for i, a in enumerate(results):
        for j in range(i + 1, len(results)):
            for s in a.supports:
                for t in results[j].supports:
                    if np.linalg.norm(s.point - t.point) < tolerance:
                        out.append({"modules": [i, j], "connections": [s.connection, t.connection],
                                    "point": np.round(s.point, 9).tolist()})
    return out


def document(result: ModularLayout, module_files: list[str]) -> contract.Modules:
    """The ``egg.modules/1`` document of a modular layout: every module as a design (written to
    ``module_files`` too, for the later stages), the splits and the grid of module corners
    (``nodes[i][j]``, i along side 0, j along side 3; module k = j * A + i), what the modules
    share, and the coverage before and after splitting."""
    from .design import from_layout, surface_record

    def summary(c: cov_mod.Coverage) -> contract.CoverageSummary:
        return contract.CoverageSummary(c.uncovered_share, tuple(
            Region(r.vertices, r.area, tuple(r.worst), r.gap, r.family) for r in c.regions), len(c.double_paths))

    surf = result.surface
    return contract.Modules(
        surface=surface_record(surf),
        corners=np.asarray(result.parent.corners),
        splits=tuple(contract.Split(s.p, s.q, tuple(s.sides)) for s in result.splits),
        grid_shape=(len(result.nodes) - 1, len(result.nodes[0]) - 1),
        nodes=np.array([[surf.vertices[v] for v in column] for column in result.nodes]),
        module_files=tuple(module_files),
        modules=tuple(from_layout(m) for m in result.modules),
        shared_lamellas=tuple(contract.SharedLamella(s.modules, s.members, tuple(s.connections), s.max_offset)
                              for s in result.shared),
        shared_supports=tuple(contract.SharedSupport(tuple(s["modules"]), tuple(s["connections"]),
                                                     np.asarray(s["point"])) for s in result.shared_supports),
        coverage_single=summary(result.coverage_single),
        coverage_modules=tuple(summary(c) for c in result.coverage_modules),
        warnings=tuple(result.warnings))
