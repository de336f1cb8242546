"""``egg examples``, ``egg layout``, ``egg check`` and ``egg demo``: the layout engine's commands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import EggValueError
from .units import parse_angle, parse_length


def _corners(tokens, scale: float):
    """Four corners: ``X,Y,Z`` triples in the surface's units, or plain vertex ids."""
    if tokens is None:
        return None
    if len(tokens) != 4:
        raise EggValueError(f"--corners takes 4 corners, got {len(tokens)}; write --corners X,Y,Z X,Y,Z X,Y,Z X,Y,Z")
    out = []
    for t in tokens:
        parts = t.strip().split(",")
        try:
            if len(parts) == 1:
                out.append(int(parts[0]))
            elif len(parts) == 3:
                out.append([float(p) * scale for p in parts])
            else:
                raise ValueError
        except ValueError:
            raise EggValueError(f"cannot read corner {t!r}; write X,Y,Z (three numbers) or a vertex id") from None
    return out


def _add_surface_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("surface", help="mesh file (OBJ, STL, PLY, OFF, GLB) or example:NAME (see `egg examples`)")
    p.add_argument("--corners", nargs="+", metavar="X,Y,Z",
                   help="four patch corners in order around the patch, in the surface's units, snapped to the "
                        "nearest vertex (or four vertex ids); examples have defaults")
    p.add_argument("--units", default="m", help="units of the surface file and corners: m, cm, mm, in, ft (default m)")
    p.add_argument("--component", choices=["largest"], help="keep the largest piece of a mesh with several")
    p.add_argument("--refine", type=parse_length, metavar="LENGTH",
                   help="subdivide the mesh until no edge is longer than LENGTH (e.g. 5mm; bare numbers are metres)")


def _surface(args):
    from . import surface

    return surface.load(args.surface, units=args.units, component=args.component, refine=args.refine)


def _load(args):
    from . import examples, surface
    from .units import length_scale

    surf = _surface(args)
    corners = _corners(args.corners, length_scale(args.units))
    if corners is None:
        if not args.surface.startswith(surface.EXAMPLE_PREFIX):
            raise EggValueError("--corners is required for a surface file; give four X,Y,Z points around the patch")
        corners = list(examples.get(args.surface[len(surface.EXAMPLE_PREFIX):]).corners)
    return surf, corners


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
    p.add_argument("--alpha", default="auto", help="planar angle at corner 0: auto or an angle like 95deg or 1.6rad "
                                                   "(bare numbers are degrees)")
    p.add_argument("--members", nargs=2, type=int, metavar=("NG", "NH"),
                   help="member counts of family 0 and 1, boundary members included (default 12 12)")
    p.add_argument("--spacing", choices=["uniform", "adaptive"], default="uniform",
                   help="uniform in boundary arc length, or feature-adaptive (denser where the surface bends)")
    p.add_argument("--width", type=parse_length, help="lamella width, e.g. 10mm (default 2%% of the patch size)")
    p.add_argument("--thickness", type=parse_length, help="lamella thickness, e.g. 1mm (default width/10)")
    p.add_argument("--material", default="limewood", help="material id from the materials table (default limewood)")
    p.add_argument("--supports", nargs="+", type=int, metavar="ID",
                   help="connection ids of the supports (default: corners and boundary curvature extrema)")
    p.add_argument("--add-support", nargs="+", type=int, default=[], metavar="ID", help="add supports")
    p.add_argument("--remove-support", nargs="+", type=int, default=[], metavar="ID", help="remove supports")
    p.add_argument("--notch-tolerance", type=lambda t: parse_length(t, "mm"), default=None,
                   help="sliding below this needs no notch (default 0.1mm; bare numbers are mm)")
    p.add_argument("--split", nargs="+", metavar="auto|X,Y,Z",
                   help="split the patch into modules (SCF 2020, Section 3.1): auto (over the regions no shortest "
                        "geodesic covers) or pairs of points X,Y,Z X,Y,Z on opposite sides, one pair per split; "
                        "writes an egg.modules/1 document and one design file per module")
    p.add_argument("--module-grid", nargs="+", metavar="A B X,Y,Z",
                   help="modules from a grid of corners: A x B modules along side 0 and side 3, then the "
                        "(A+1)(B+1) corner points row by row (the first row along side 0 from corner 0)")
    p.add_argument("--pictures", type=Path, metavar="DIR", help="also write the pictures into DIR")
    p.add_argument("--out", type=Path, default=Path("design.json"), help="output file (default design.json)")
    p.set_defaults(func=cmd_layout)

    p = subparsers.add_parser(
        "check", help="feasibility report of a patch (no layout)",
        description="Check a patch: convex geodesic quad, diagonal criterion over alpha, feasible alpha domain, "
                    "Gaussian curvature and the injectivity bound pi/sqrt(K_max), and the coverage by shortest "
                    "geodesics (regions none crosses, pairs of boundary points with two near-equal ones).")
    _add_surface_args(p)
    p.add_argument("--json", type=Path, help="also write the report as JSON")
    p.add_argument("--pictures", type=Path, metavar="DIR", help="write the criterion and coverage plots into DIR")
    p.set_defaults(func=cmd_check)

    p = subparsers.add_parser("demo", help="run the whole pipeline on the built-in pavilion example",
                              description="Lay out the pavilion example and run every later stage that is "
                                          "installed, into a folder with pictures and an HTML summary.")
    p.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder (default demo-out)")
    p.set_defaults(func=cmd_demo)


def cmd_examples(args) -> int:
    from . import examples

    for ex in examples.EXAMPLES.values():
        print(f"example:{ex.name:<10} {ex.description}")
    return 0


def run_layout(args, progress):
    import numpy as np

    from . import layout
    from .tolerances import tol

    surf, corners = _load(args)
    alpha = "auto" if str(args.alpha) == "auto" else parse_angle(args.alpha)
    members = tuple(args.members) if args.members else (12, 12)
    if min(members) < 2:
        raise EggValueError("--members counts include the 2 boundary members, so each must be at least 2")
    result = layout.layout(
        surf, corners, alpha=alpha, members=members, spacing=args.spacing, width=args.width,
        thickness=args.thickness, material=args.material, supports=args.supports,
        add_supports=args.add_support, remove_supports=args.remove_support,
        notch_tolerance=tol.notch if args.notch_tolerance is None else args.notch_tolerance, progress=progress)
    lo, hi = result.check.domain
    print(f"alpha = {np.degrees(result.alpha):.2f} deg, feasible domain [{np.degrees(lo):.2f}, {np.degrees(hi):.2f}] deg",
          file=sys.stderr)
    return result


def write_pictures(result, folder: Path) -> list[Path]:
    from . import pictures

    folder.mkdir(parents=True, exist_ok=True)
    return [pictures.surface_view(result, folder / "surface.png"),
            pictures.planar_layout(result, folder / "planar.png"),
            pictures.cladding_maps(result, folder / "distance_maps.png"),
            pictures.criterion_plot(result.check, result.alpha, folder / "criterion.png")]


def _splits(tokens, scale: float):
    if tokens == ["auto"]:
        return "auto"
    if len(tokens) % 2 or any(len(t.strip().split(",")) != 3 for t in tokens):
        raise EggValueError("--split takes auto or pairs of X,Y,Z points (two per split, on opposite sides)")
    points = [[float(c) * scale for c in t.strip().split(",")] for t in tokens]
    return [(points[i], points[i + 1]) for i in range(0, len(points), 2)]


def _grid(tokens, scale: float):
    try:
        shape = (int(tokens[0]), int(tokens[1]))
        points = [[float(c) * scale for c in t.strip().split(",")] for t in tokens[2:]]
    except (ValueError, IndexError):
        raise EggValueError("--module-grid takes A B and then (A+1)(B+1) points X,Y,Z, e.g. "
                            "--module-grid 2 1 X,Y,Z X,Y,Z X,Y,Z X,Y,Z X,Y,Z X,Y,Z") from None
    if any(len(p) != 3 for p in points):
        raise EggValueError("--module-grid points are X,Y,Z triples")
    return shape, points


def cmd_split(args) -> int:
    from . import modules, pictures
    from .files import write_json
    from .progress import stderr_progress
    from .tolerances import tol
    from .units import length_scale

    if str(args.alpha) != "auto" or args.supports or args.add_support or args.remove_support:
        raise EggValueError("with --split every module chooses its own alpha and supports; drop --alpha and the "
                            "support flags, or lay out each module on its own")
    options = dict(members=tuple(args.members) if args.members else (12, 12), progress=stderr_progress(),
                   spacing=args.spacing, width=args.width, thickness=args.thickness, material=args.material,
                   notch_tolerance=tol.notch if args.notch_tolerance is None else args.notch_tolerance)
    scale = length_scale(args.units)
    if args.module_grid:
        shape, points = _grid(args.module_grid, scale)
        surf = _surface(args)
        result = modules.layout_corner_grid(surf, points, shape, **options)
    else:
        surf, corners = _load(args)
        result = modules.layout_modules(surf, corners, _splits(args.split, scale), **options)
    from . import design

    names = [f"{args.out.stem}.module-{k}.json" for k in range(len(result.modules))]
    for name, mod in zip(names, result.modules):
        write_json(args.out.parent / name, design.document(mod))
    write_json(args.out, modules.document(result, names))
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.pictures:
        args.pictures.mkdir(parents=True, exist_ok=True)
        pictures.modules_view(result, args.pictures / "modules.png")
        for k, mod in enumerate(result.modules):
            write_pictures(mod, args.pictures / f"module-{k}")
    print(f"{args.out}: {len(result.modules)} modules ({', '.join(names)}), "
          f"{len(result.shared)} shared lamella(s), {len(result.shared_supports)} shared support(s)")
    return 0


def cmd_layout(args) -> int:
    from . import design
    from .files import write_json
    from .progress import stderr_progress

    if args.split or args.module_grid:
        return cmd_split(args)
    result = run_layout(args, stderr_progress())
    doc = design.document(result)
    write_json(args.out, doc)
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.pictures:
        write_pictures(result, args.pictures)
    print(f"{args.out}: {len(doc['members'])} members, {len(doc['connections'])} connections, "
          f"{len(doc['notches'])} notches, {len(doc['supports'])} supports")
    return 0


def cmd_check(args) -> int:
    import numpy as np

    from . import coverage, layout
    from .files import write_json
    from .progress import stderr_progress

    surf, corners = _load(args)
    progress = stderr_progress()
    check = layout.check_patch(surf, corners, progress=progress)
    p = check.patch
    cover = coverage.diagnose(surf, p, layout.inside_patch(surf, p), check.maps, progress=progress)
    print("side lengths (m): " + ", ".join(f"{x:.4f}" for x in p.lengths))
    print("surface corner angles (deg): " + ", ".join(f"{np.degrees(a):.1f}" for a in p.angles))
    print(f"geodesic diagonals e = {check.criterion.e:.4f} m, f = {check.criterion.f:.4f} m")
    print(f"K_max = {check.injectivity.k_max:.4g} 1/m^2, pi/sqrt(K_max) = {check.injectivity.bound:.4f} m")
    print(f"coverage: {100 * cover.uncovered_share:.1f}% of the patch is not crossed by any shortest geodesic "
          "between opposite sides")
    for w in check.warnings + cover.messages():
        print(f"warning: {w}")
    problem = check.problem()
    lo_hi = check.domain
    if args.json:
        write_json(args.json, {
            "schema": "egg.check/1", "feasible": problem is None, "problem": problem,
            "side_lengths": p.lengths.tolist(), "corner_angles": p.angles.tolist(),
            "diagonals": [check.criterion.e, check.criterion.f],
            "alpha_domain": list(lo_hi) if lo_hi else None,
            "criterion": {"alpha": check.criterion.alphas.tolist(),
                          "value": np.nan_to_num(check.criterion.value, nan=0.0).tolist(),
                          "feasible": check.scan.feasible.tolist()},
            "k_max": check.injectivity.k_max, "k_max_at": check.injectivity.where,
            "injectivity_bound": check.injectivity.bound,
            "coverage": {"uncovered_share": cover.uncovered_share, "threshold": cover.threshold,
                         "regions": [vars(r) for r in cover.regions],
                         "double_paths": [vars(d) for d in cover.double_paths]},
            "warnings": check.warnings + cover.messages()})
    if args.pictures:
        from . import pictures

        pictures.criterion_plot(check, None, Path(args.pictures) / "criterion.png")
        pictures.coverage_view(surf, p, cover, Path(args.pictures) / "coverage.png")
    if problem:
        print(f"infeasible: {problem}")
        return 2
    print(f"feasible: alpha in [{np.degrees(lo_hi[0]):.2f}, {np.degrees(lo_hi[1]):.2f}] deg")
    return 0


def cmd_demo(args) -> int:
    from .demo import run_demo

    return run_demo(args.out)
