"""``egg examples``, ``egg layout``, ``egg check`` and ``egg demo``: the layout engine's commands."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .errors import EggValueError
from .tolerances import tol
from .units import LENGTH_HELP, count_arg, length_arg, parse_angle, parse_point, positive_length


def _alpha(text: str):
    """argparse type of --alpha: ``auto`` or an angle (a bare number is degrees) in radians."""
    if str(text).strip() == "auto":
        return "auto"
    try:
        value = parse_angle(text)
    except EggValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not 0 < value < math.pi:
        raise argparse.ArgumentTypeError(f"--alpha {str(text).strip()} is not an angle of a quad corner; give one "
                                         "between 0 and 180 deg, or auto")
    return value


def _corners(tokens) -> list | None:
    """Four corners: ``X,Y,Z`` triples (in the surface's units) or plain vertex ids."""
    if tokens is None:
        return None
    if len(tokens) != 4:
        raise EggValueError(f"--corners takes 4 corners, got {len(tokens)}; write --corners X,Y,Z X,Y,Z X,Y,Z X,Y,Z")
    return [int(t) if t.strip().isdigit() else list(parse_point(t, what="corner")) for t in tokens]


def _splits(tokens):
    """``auto`` or pairs of ``X,Y,Z`` points (two per split)."""
    if tokens is None:
        return None
    if [t.strip() for t in tokens] == ["auto"]:
        return "auto"
    if len(tokens) % 2:
        raise EggValueError(f"--split takes auto or pairs of X,Y,Z points (two per split, on opposite sides), "
                            f"got {len(tokens)} point(s)")
    points = [parse_point(t, what="--split point") for t in tokens]
    return [(points[i], points[i + 1]) for i in range(0, len(points), 2)]


def _module_grid(tokens):
    """``A B`` and then the (A+1)(B+1) corner points ``X,Y,Z``."""
    if tokens is None:
        return None
    usage = ("--module-grid takes A B and then (A+1)(B+1) points X,Y,Z, e.g. "
             "--module-grid 2 1 X,Y,Z X,Y,Z X,Y,Z X,Y,Z X,Y,Z X,Y,Z")
    if len(tokens) < 2 or not all(t.strip().isdigit() for t in tokens[:2]):
        raise EggValueError(usage)
    shape = (int(tokens[0]), int(tokens[1]))
    if min(shape) < 1:
        raise EggValueError(f"--module-grid {shape[0]} {shape[1]}: give at least 1 x 1 modules; {usage}")
    need = (shape[0] + 1) * (shape[1] + 1)
    if len(tokens) - 2 != need:
        raise EggValueError(f"--module-grid {shape[0]} {shape[1]} needs {need} corner points X,Y,Z, "
                            f"got {len(tokens) - 2}; list them row by row")
    return shape, [parse_point(t, what="--module-grid point") for t in tokens[2:]]


def _add_surface_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("surface", help="mesh file (OBJ, STL, PLY, OFF, GLB) or example:NAME (see `egg examples`)")
    p.add_argument("--corners", nargs="+", metavar="X,Y,Z",
                   help="four patch corners in order around the patch, in the surface's units, snapped to the "
                        "nearest vertex (or four vertex ids); examples have defaults")
    p.add_argument("--units", default="m", help="units of the surface file, --corners and the points of --split and "
                                                "--module-grid: m, cm, mm, in, ft (default m)")
    p.add_argument("--component", choices=["largest"], help="keep the largest piece of a mesh with several")
    p.add_argument("--refine", type=positive_length(), metavar="LENGTH",
                   help=f"subdivide the mesh until no edge is longer than LENGTH, e.g. 5mm ({LENGTH_HELP})")
    p.add_argument("--smooth", type=count_arg(1, 1000, "smoothing iteration count"), metavar="N",
                   help="smooth a scanned (noisy) mesh with N Taubin iterations before the layout, e.g. 10")
    p.add_argument("--force", action="store_true",
                   help="replace an output file that is not a document of this command, and write --pictures beside "
                        "files this command did not write (they are never deleted)")


def register(subparsers) -> None:
    p = subparsers.add_parser("examples", help="list the built-in example surfaces",
                              description="List the procedural example surfaces usable as example:NAME.")
    p.set_defaults(func=cmd_examples)

    p = subparsers.add_parser(
        "layout", help="compute an EGG layout: surface + 4 corners -> design.json",
        description="Compute the elastic geodesic grid layout of a surface patch (TOG 2020 / SCF 2020): boundary "
                    "geodesics, planar quad, distance maps, cladding functions, exact members, connections, notches "
                    "and supports. Writes design.json (egg.design/1) and, with --pictures, PNGs.")
    _add_surface_args(p)
    p.add_argument("--alpha", default="auto", type=_alpha,
                   help="planar angle at corner 0: auto or an angle like 95deg or 1.6rad (a bare number is degrees)")
    p.add_argument("--members", nargs=2, type=count_arg(2, tol.max_members, "member count"), metavar=("NG", "NH"),
                   help=f"member counts of family 0 and 1, boundary members included, 2..{tol.max_members} "
                        f"(default {tol.default_members[0]} {tol.default_members[1]})")
    p.add_argument("--spacing", choices=["uniform", "adaptive"], default="uniform",
                   help="uniform in boundary arc length, or feature-adaptive (denser where the surface bends)")
    p.add_argument("--width", type=positive_length(), metavar="LENGTH",
                   help=f"lamella width, e.g. 10mm, at most 20%% of the shortest side (default 2%% of the patch "
                        f"size; {LENGTH_HELP})")
    p.add_argument("--thickness", type=positive_length(), metavar="LENGTH",
                   help=f"lamella thickness, e.g. 1mm, at most the width (default width/10; {LENGTH_HELP})")
    p.add_argument("--material", default="limewood", help="material id from the materials table (default limewood)")
    p.add_argument("--supports", nargs="+", type=int, metavar="ID",
                   help="connection ids of the supports (default: corners and boundary curvature extrema)")
    p.add_argument("--add-support", nargs="+", type=int, default=[], metavar="ID", help="add supports")
    p.add_argument("--remove-support", nargs="+", type=int, default=[], metavar="ID", help="remove supports")
    p.add_argument("--notch-tolerance", type=length_arg(0.0), default=None, metavar="LENGTH",
                   help=f"sliding below this needs no notch (default 0.1mm; {LENGTH_HELP})")
    p.add_argument("--split", nargs="+", metavar="auto|X,Y,Z",
                   help="split the patch into modules (SCF 2020, Section 3.1): auto (over the regions no shortest "
                        "geodesic covers) or pairs of points X,Y,Z X,Y,Z on opposite sides, one pair per split; "
                        "writes an egg.modules/1 document and one design file per module")
    p.add_argument("--module-grid", nargs="+", metavar="A B X,Y,Z",
                   help="modules from a grid of corners: A x B modules along side 0 and side 3, then the "
                        "(A+1)(B+1) corner points row by row (the first row along side 0 from corner 0)")
    p.add_argument("--pictures", type=Path, metavar="DIR",
                   help="also write the pictures into DIR (a folder of this command's own: see --force)")
    p.add_argument("--out", type=Path, default=Path("design.json"),
                   help="output file (default design.json; - for standard output)")
    p.set_defaults(func=cmd_layout)

    p = subparsers.add_parser(
        "check", help="feasibility report of a patch (no layout)",
        description="Check a patch: convex geodesic quad, diagonal criterion over alpha, feasible alpha domain, "
                    "Gaussian curvature and the injectivity bound pi/sqrt(K_max), and the coverage by shortest "
                    "geodesics (regions none crosses, pairs of boundary points with two near-equal ones).")
    _add_surface_args(p)
    p.add_argument("--members", nargs=2, type=count_arg(2, tol.max_members, "member count"), metavar=("NG", "NH"),
                   default=tol.default_members, help="member counts of the trial layout at alpha auto that a "
                   f"feasible verdict rests on (default {tol.default_members[0]} {tol.default_members[1]}: egg "
                   "layout's own, so the check predicts it)")
    p.add_argument("--json", type=Path, help="also write the report as JSON (egg.check/1)")
    p.add_argument("--pictures", type=Path, metavar="DIR", help="write the criterion and coverage plots into DIR")
    p.set_defaults(func=cmd_check)

    p = subparsers.add_parser("demo", help="run the whole pipeline on the built-in pavilion example",
                              description="Lay out the pavilion example and run every later stage that is "
                                          "installed, into a folder with pictures and an HTML summary.")
    p.add_argument("--out", type=Path, default=Path("demo-out"),
                   help="output folder of this command's own (default demo-out): a folder holding other files is "
                        "refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="write into a folder that holds other files, beside them (they are never deleted)")
    p.set_defaults(func=cmd_demo)


def cmd_examples(args) -> int:
    from . import examples

    for ex in examples.EXAMPLES.values():
        print(f"example:{ex.name:<10} {ex.description}")
    return 0


def _surface_options(args) -> dict:
    if args.smooth:
        from .smoothing import describe

        print(f"surface: {describe(args.smooth)}", file=sys.stderr)
    return dict(units=args.units, component=args.component, refine=args.refine, smooth=args.smooth)


def _start_loading(args):
    """The surface file read and checked (:func:`egg.surface.load`, its size against
    ``--units``) in a forked child while this process imports the layout code
    (:func:`egg.parallel.start`); the corners are read first, as they are cheap: ``(pending
    surface, corners, surface options)``."""
    from . import parallel

    corners = _corners(args.corners)
    options = _surface_options(args)

    def load():  # imported in the child: this process imports numpy meanwhile
        from . import sanity, surface

        surf = surface.load(args.surface, **options)
        sanity.surface_size(surf, args.units)
        return surf.prepare_geometry()

    return parallel.start(load), corners, options


def cmd_layout(args) -> int:
    loading, corners, options = _start_loading(args)
    from .pipeline import run_layout
    from .progress import stderr_progress

    doc = run_layout(
        loading.result(), corners, **options,
        alpha=args.alpha,
        members=tuple(args.members) if args.members else tol.default_members, spacing=args.spacing, width=args.width,
        thickness=args.thickness, material=args.material, supports=args.supports, add_supports=args.add_support,
        remove_supports=args.remove_support, notch_tolerance=args.notch_tolerance, split=_splits(args.split),
        module_grid=_module_grid(args.module_grid), out=args.out, pictures=args.pictures, force=args.force,
        progress=stderr_progress())
    summary = sys.stderr if str(args.out) == "-" else sys.stdout  # `--out -`: the document alone on stdout
    if hasattr(doc, "modules"):
        for w in doc.warnings:
            print(f"warning: {w}", file=sys.stderr)
        print(f"{args.out}: {len(doc.modules)} modules ({', '.join(doc.module_files)}), "
              f"{len(doc.shared_lamellas)} shared lamella(s), {len(doc.shared_supports)} shared support(s)",
              file=summary)
        return 0
    print(f"alpha = {math.degrees(doc.alpha):.2f} deg, feasible domain {_intervals(doc.alpha_intervals)} deg",
          file=sys.stderr)
    lt = doc.length_tolerance
    if lt.absolute > lt.relative * min(m.length for m in doc.members):  # the noise sets condition (i)'s tolerance
        print(f"condition (i) to the mesh's noise: lengths agree within max({lt.relative:g} x length, "
              f"{1000 * lt.absolute:.3g} mm)", file=sys.stderr)
    for w in doc.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{args.out}: {len(doc.members)} members, {len(doc.connections)} connections, "
          f"{len(doc.notches)} notches, {len(doc.supports)} supports", file=summary)
    return 0


def cmd_check(args) -> int:
    loading, corners, options = _start_loading(args)
    from .pipeline import run_check
    from .progress import stderr_progress

    report = run_check(loading.result(), corners, **options, members=tuple(args.members),
                       out=args.json,
                       pictures=args.pictures, force=args.force, progress=stderr_progress())
    print("side lengths (m): " + ", ".join(f"{x:.4f}" for x in report.side_lengths))
    print("surface corner angles (deg): " + ", ".join(f"{math.degrees(a):.1f}" for a in report.corner_angles))
    print(f"geodesic diagonals e = {report.diagonals[0]:.4f} m, f = {report.diagonals[1]:.4f} m")
    print(f"K_max = {report.k_max:.4g} 1/m^2, pi/sqrt(K_max) = {report.injectivity_bound:.4f} m")
    x = report.extra
    print(f"mesh noise: {1000 * x['mesh_noise']:.3g} mm RMS about the curvature fits, giving "
          f"{x['noise_total_curvature']:.2g} rad of the integrated |K| = {x['total_abs_curvature']:.2g} rad")
    cover = report.coverage
    print(f"coverage: {100 * cover.uncovered_share:.1f}% of the patch is not crossed by the shortest geodesics "
          "between opposite sides of both families"
          + ("" if cover.family_shares is None else
             " (family 0 alone leaves {:.1f}%, family 1 {:.1f}%)".format(*(100 * x for x in cover.family_shares))))
    for w in report.warnings:
        print(f"warning: {w}")
    if report.problem:
        print(f"infeasible: {report.problem}")
        return 1  # the check ran and found the patch infeasible
    print(f"feasible: alpha in {_intervals(report.alpha_intervals or (report.alpha_domain,))} deg")
    return 0


def _intervals(intervals) -> str:
    """Feasible alpha intervals (rad) as ``[20.07, 84.37] or [95.63, 159.93]`` in degrees."""
    return " or ".join(f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}]" for lo, hi in intervals)


def cmd_demo(args) -> int:
    from .demo import run_demo
    from .progress import stderr_progress

    demo = run_demo(args.out, force=args.force, progress=stderr_progress())
    print(f"{demo.index}: summary of {len(demo.sections)} stage(s)")
    return 0
