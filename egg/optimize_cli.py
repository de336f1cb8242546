"""``egg optimize``: the command-line layer over :func:`egg.optimize.run_optimize` (vpype
pattern: parse the flags, units at the edge, call one library function, print)."""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from .units import count_arg, positive_length

#: seconds per unit of a duration
DURATION_UNITS = {"s": 1.0, "sec": 1.0, "min": 60.0, "m": 60.0, "h": 3600.0}
_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*([a-z]*)\s*$", re.IGNORECASE)


def parse_duration(text: str) -> float:
    """``"10min"``, ``"90s"``, ``"1.5h"`` or a bare number of seconds -> seconds (positive)."""
    match = _DURATION.match(str(text))
    unit = match.group(2).lower() if match else ""
    if not match or (unit and unit not in DURATION_UNITS):
        raise argparse.ArgumentTypeError(f"{text!r} is not a duration; write e.g. 10min, 90s or 1h "
                                         "(a bare number is seconds)")
    seconds = float(match.group(1)) * (DURATION_UNITS[unit] if unit else 1.0)
    if seconds <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: the budget must be more than 0 s; write e.g. 10min")
    return seconds


def parse_supports(values: list[str]) -> tuple[int | None, int | None]:
    """``["8"]`` -> (8, None): exactly 8 supports; ``["max", "10"]`` -> (None, 10): at most 10."""
    words = [v.strip().lower() for v in values]
    limit = words[1:] if words and words[0] == "max" else words
    if len(limit) != 1 or not limit[0].isdigit():
        raise argparse.ArgumentTypeError(f"--supports {' '.join(values)}: write --supports 8 or --supports max 10")
    n = int(limit[0])
    return (None, n) if words[0] == "max" else (n, None)


def register(subparsers) -> None:
    from .sim.cli import add_cluster_flags
    from .sim.limits import MAX_ITER, MAX_POINTS, MIN_POINTS

    p = subparsers.add_parser(
        "optimize", help="inverse design: tune alpha, spacing and supports so the deployed grid lands on the surface",
        description="Search the layouts of the design's surface (alpha in the feasible domain, a smooth member "
        "spacing per family, the supports, optionally the lamella thickness among given stocks), lay out and "
        "simulate each, and write the one whose simulated grid deviates least, with the trade-off against the "
        "number of supports and alpha. Exit 0 done; 1 the tuned design's final simulation did not converge or did "
        "not deviate less than the input (the input design is written then); 2 bad input.")
    p.add_argument("design", type=Path, help="design.json written by `egg layout`")
    p.add_argument("--out", type=Path, required=True,
                   help="the tuned design.json; an existing file must be an egg.design/1 document (else --force)")
    p.add_argument("--goal", choices=("nrmse", "max"), default="nrmse",
                   help="what to lower: the simulated NRMSE (default) or the max deviation")
    p.add_argument("--supports", nargs="+", metavar="N", default=None,
                   help="N: exactly N supports (corners included; default: as many as the design has); "
                   "max N: at most N")
    p.add_argument("--keep", nargs="+", choices=("alpha", "spacing", "supports", "thickness"), default=(),
                   help="leave these as the design has them")
    p.add_argument("--budget", type=parse_duration, default=600.0,
                   help="time for the search: 10min (default), 90s, 1h; a bare number is seconds "
                   "(the final simulations come on top)")
    p.add_argument("--thickness", nargs="+", type=positive_length(0.1), default=None, metavar="LENGTH",
                   help="lamella thicknesses to try besides the design's, e.g. 1mm 3mm (bare: mm; at most 1/5 of "
                   "the width); default: the sheet stocks of the design's material (fab/data/panels.toml); "
                   "--keep thickness tries none")
    p.add_argument("--gravity", action="store_true", help="simulate with self-weight (-z, 9.80665 m/s^2)")
    p.add_argument("--friction", default="paper",
                   help="pseudo-friction mu of sliding notches, as for `egg simulate` (default paper)")
    p.add_argument("--points", type=count_arg(MIN_POINTS, MAX_POINTS, kind="--points"), default=50,
                   help="vertices on the longest member for the tuned and untuned simulations (default 50)")
    p.add_argument("--search-points", type=count_arg(MIN_POINTS, MAX_POINTS, kind="--search-points"), default=None,
                   help="vertices on the longest member for the candidates (default: as --points)")
    p.add_argument("--max-iter", type=count_arg(1, MAX_ITER, kind="--max-iter"), default=300,
                   help="Newton iterations per stage (default 300)")
    add_cluster_flags(p)
    p.add_argument("--pictures", type=Path, default=None,
                   help="folder for front_supports.png and front_alpha.png, owned by this command "
                   "(default: OUT_STEM-optimize next to --out)")
    p.add_argument("--no-pictures", action="store_true", help="skip the pictures")
    p.add_argument("--force", action="store_true",
                   help="replace an --out file that is not a design, and write pictures into a folder holding "
                   "files this command did not write (never replacing or deleting them)")
    p.set_defaults(func=optimize_command)


def optimize_command(args) -> int:
    from .errors import EggValueError
    from .optimize import run_optimize
    from .outputs import is_special
    from .progress import stderr_progress

    try:
        exactly, at_most = parse_supports(args.supports) if args.supports else (None, None)
    except argparse.ArgumentTypeError as exc:
        raise EggValueError(str(exc)) from None
    if args.no_pictures or is_special(args.out):
        pictures = args.pictures if not args.no_pictures else None
    else:
        pictures = args.pictures or args.out.parent / f"{args.out.stem}-optimize"
    tuned = run_optimize(args.design, out=args.out, goal=args.goal, supports=exactly, max_supports=at_most,
                         keep=args.keep, budget=args.budget, thicknesses=args.thickness, gravity=args.gravity,
                         friction=args.friction, points=args.points, search_points=args.search_points,
                         max_iter=args.max_iter, workers=args.workers, scheduler=args.scheduler,
                         scheduler_timeout=args.scheduler_timeout,
                         allow_insecure_scheduler=args.allow_insecure_scheduler, pictures=pictures,
                         force=args.force, progress=stderr_progress())
    r = tuned.extra["optimize"]
    t, u = r["tuned"], r["untuned"]
    if r["written"] == "untuned":
        x = r["rejected"]
        print(f"egg optimize: the tuned design's final simulation (NRMSE {1e3 * x['deviation']['nrmse']:.3f} mm, max "
              f"{1e3 * x['deviation']['max']:.2f} mm{'' if x['converged'] else ', not converged'}) is no better than "
              f"the input's ({1e3 * u['deviation']['nrmse']:.3f} mm, {1e3 * u['deviation']['max']:.2f} mm): wrote the "
              f"input design to {args.out}; try a longer --budget or other --supports", file=sys.stderr)
        return 1
    print(f"{args.out}: NRMSE {1e3 * t['deviation']['nrmse']:.3f} mm (untuned {1e3 * u['deviation']['nrmse']:.3f}"
          f" mm, {100 * r['improvement']:.1f}% lower), max {1e3 * t['deviation']['max']:.2f} mm "
          f"(untuned {1e3 * u['deviation']['max']:.2f} mm); alpha {math.degrees(t['alpha']):.2f} deg, "
          f"{len(t['supports'])} supports"
          + (f", thickness {1e3 * t['thickness']:g} mm (untuned {1e3 * u['thickness']:g} mm)"
             if t["thickness"] != u["thickness"] else "")
          + f", {r['evaluations']} candidates in {r['seconds']:.0f} s"
          + (f"; pictures in {pictures}" if pictures is not None else ""))
    return 0 if t["converged"] else 1
