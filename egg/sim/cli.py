"""``egg simulate`` and ``egg scale``: the command-line layer over egg.sim (vpype pattern).

Each command parses its flags (the argparse types of :mod:`egg.units`: a bad value is one usage
line and exit code 2), calls one library function (:func:`egg.sim.run_simulate`,
:func:`egg.sim.run_scale`) and prints its outcome. Heavy imports happen inside the handlers so
that ``egg --help`` stays fast.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..units import count_arg, number_arg
from .limits import MAX_ITER, MAX_POINTS, MAX_SCALE, MAX_WORKERS, MIN_POINTS

SCHEDULER_HELP = ("Dask scheduler address, e.g. tls://10.0.0.5:8786 (needs pip install 'egg-toolkit[cluster]'). "
                  "RISK: Dask deserialises with pickle and has no authentication, so whoever reaches a plain "
                  "tcp:// scheduler can run code on this machine and the workers; only tls:// or a scheduler "
                  "on this machine (tcp://127.0.0.1:8786) is accepted without --allow-insecure-scheduler")


def _common(p):
    p.add_argument("design", type=Path, help="design.json written by `egg layout`")
    p.add_argument("--friction", default="paper",
                   help="pseudo-friction mu of sliding notches: a number from 0 to 10 or a preset "
                   "(free, paper=0.1, ptfe-ptfe, plywood-steel, plywood-plywood, stuck); default paper")
    p.add_argument("--points", type=count_arg(MIN_POINTS, MAX_POINTS, kind="--points"), default=50,
                   help="vertices on the longest member, 6..2000 (default 50)")
    p.add_argument("--max-iter", type=count_arg(1, MAX_ITER, kind="--max-iter"), default=300,
                   help="Newton iterations per stage (default 300)")



def add_cluster_flags(p) -> None:
    """The flags of a command that runs many simulations: ``--workers`` (a process pool on this
    machine) or ``--scheduler`` (a Dask cluster), as ``egg scale`` and ``egg optimize`` take them."""
    p.add_argument("--workers", type=count_arg(1, MAX_WORKERS, kind="--workers"), default=None,
                   help="processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help=SCHEDULER_HELP)
    p.add_argument("--allow-insecure-scheduler", action="store_true",
                   help="accept a plain tcp:// scheduler on another machine (see the risk under --scheduler)")
    p.add_argument("--scheduler-timeout", type=number_arg(0.0, 3600.0, lo_open=True, kind="--scheduler-timeout"),
                   default=10.0, help="seconds to wait for the Dask scheduler (default 10)")

def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate the deployed grid (discrete elastic rods)",
                              description="Static equilibrium of the deployed grid: discrete elastic "
                              "rods with anisotropic cross-section, screws, sliding notches, supports "
                              "and (optionally) self-weight. Writes sim.json (egg.sim/1) and pictures. "
                              "Exit 0 converged, 1 not converged (sim.json still written), 2 bad input.")
    _common(p)
    p.add_argument("--gravity", action="store_true", help="include self-weight (-z, 9.80665 m/s^2)")
    p.add_argument("--scale", type=number_arg(0.0, MAX_SCALE, lo_open=True, kind="--scale"), default=1.0, help="scale factor f of geometry and cross-section, 0 < f <= 100 "
                   "(a plain number; default 1)")
    p.add_argument("--material", default=None, help="material id of egg/data/materials.toml (default: the design's)")
    p.add_argument("--init", choices=("auto", "surface", "flat"), default="auto",
                   help="start on the design surface, or deploy from the flat grid pulled onto the supports; "
                   "auto (default): from flat when --friction is above the paper's 0.1, else on the surface")
    p.add_argument("--out", type=Path, required=True,
                   help="sim.json to write ('-' for standard output); an existing file must be an egg.sim/1 "
                   "document (else --force)")
    p.add_argument("--pictures", type=Path, default=None,
                   help="folder for deviation.png and stress.png, owned by this command (default: "
                   "OUT_STEM-pictures next to --out; none when --out is '-' or a special file)")
    p.add_argument("--no-pictures", action="store_true", help="skip the pictures")
    p.add_argument("--force", action="store_true",
                   help="replace an --out file that is not an egg.sim/1 document, and write pictures into a folder "
                   "holding files this command did not write (those are never replaced or deleted)")
    p.set_defaults(func=simulate_command)

    p = subparsers.add_parser("scale", help="scaling study: NRMSE over scale factor and material",
                              description="Simulate the design at several scale factors, with and "
                              "without gravity, for several materials, in parallel (all cores, or a "
                              "Dask cluster with --scheduler). Writes scaling.json, scaling.csv and plots. "
                              "Exit 0 all cases converged, 1 some collapsed or failed, 2 bad input.")
    _common(p)
    p.add_argument("--factors", default="1..6", help="scale factors (0 < f <= 100): 1..6, 1..3:0.5 or 1,2,5 "
                   "(default 1..6)")
    p.add_argument("--materials", default="limewood,birch-plywood,poplar-plywood",
                   help="comma-separated material ids (default: the paper's three)")
    p.add_argument("--compare-at", type=number_arg(0.0, MAX_SCALE, lo_open=True, kind="--compare-at"), default=None,
                   help="factor at which materials are compared (default 5)")
    add_cluster_flags(p)
    p.add_argument("--out", type=Path, required=True,
                   help="output folder, owned by this command (refused when it holds other files, unless --force)")
    p.add_argument("--force", action="store_true",
                   help="write into an --out folder holding files this command did not write (never replacing or "
                   "deleting them)")
    p.set_defaults(func=scale_command)


def simulate_command(args) -> int:
    from ..outputs import is_special
    from ..progress import stderr_progress
    from .simulate import run_simulate

    special = is_special(args.out)
    if args.no_pictures or (special and args.pictures is None):
        pictures = None
    else:
        pictures = args.pictures or args.out.parent / f"{args.out.stem}-pictures"
    sim = run_simulate(args.design, gravity=args.gravity, scale=args.scale, material=args.material,
                       friction=args.friction, points=args.points, init=args.init, max_iter=args.max_iter,
                       out=args.out, pictures=pictures, force=args.force, progress=stderr_progress())
    d = sim.deviation
    verdict = "converged" if sim.converged else f"NOT converged ({sim.status})"
    start = {"flat": "deployed from the flat grid", "surface": "started on the surface"}.get(sim.settings.init,
                                                                                           sim.settings.init)
    print(f"{args.out}: {verdict} after {sim.iterations} iterations in {sim.seconds:.1f} s ({start}), "
          f"residual force {sim.residual_force:.2e} N; deviation mean {d.mean * 1e3:.2f} mm, "
          f"max {d.max * 1e3:.2f} mm, NRMSE {d.nrmse * 1e3:.3f} mm; "
          f"breaking lamellas: {', '.join(map(str, sim.breaking)) or 'none'}"
          + (f"; pictures in {pictures}" if pictures is not None else ""),
          file=sys.stderr if str(args.out) == "-" else sys.stdout)
    return 0 if sim.converged else 1


def scale_command(args) -> int:
    from ..progress import stderr_progress
    from .scaling import parse_factors, run_scale

    factors = parse_factors(args.factors)
    study = run_scale(args.design, factors=factors, materials=args.materials.split(","), friction=args.friction,
                      points=args.points, max_iter=args.max_iter, compare_at=args.compare_at, workers=args.workers,
                      scheduler=args.scheduler, scheduler_timeout=args.scheduler_timeout,
                      allow_insecure_scheduler=args.allow_insecure_scheduler, out=args.out, force=args.force,
                      progress=stderr_progress())
    for m in study.materials:
        col = m.collapse_factor
        print(f"{m.material:>16}: E/rho = {m.specific_modulus / 1e6:5.1f}e6 m^2/s^2, "
              + (f"collapsed at f = {col:g}" if col is not None else f"no collapse up to f = {max(factors):g}")
              + (f"; did NOT converge at f = {', '.join(f'{f:g}' for f in m.unconverged)}" if m.unconverged else ""))
    f5 = study.compare_at
    print(f"ranking at f = {f5:g} by the change self-weight makes to the NRMSE: " + ", ".join(
        f"{m} ({100 * study.material(m).gravity_change(f5):+.2f}%, {1e3 * study.material(m).nrmse_at_compare:.3f} mm)"
        for m in study.ranking))
    print(f"wrote {args.out}/scaling.json, scaling.csv, {', '.join(study.pictures.values())}")
    bad = study.failed
    collapsed = [m.material for m in study.materials if m.collapse_factor is not None]
    if bad:
        print(f"{len(bad)} of {len(study.cases)} simulations did not converge (a solver failure, not a collapse; "
              "see the status column of scaling.csv)")
    if collapsed:
        print(f"collapsed (converged far from the design or off a support) within the factors studied: "
              f"{', '.join(collapsed)}")
    return 1 if bad or collapsed else 0
