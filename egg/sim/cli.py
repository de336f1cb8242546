"""``egg simulate`` and ``egg scale``: the command-line layer over egg.sim (vpype pattern).

Heavy imports happen inside the handlers so that ``egg --help`` stays fast.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import EggFileError, EggValueError


def read_design(path) -> dict:
    """design.json through the layout engine's reader when present, else checked here."""
    try:
        from .. import design as design_mod  # the layout engine's egg.design/1 reader
    except ImportError:
        design_mod = None
    if design_mod is not None and hasattr(design_mod, "read"):
        return design_mod.read(path)
    from ..files import read_json

    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("schema") != "egg.design/1":
        raise EggFileError(f"{path}: not an egg.design/1 document; create one with `egg layout`")
    return doc


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return v


def _common(p):
    p.add_argument("design", type=Path, help="design.json written by `egg layout`")
    p.add_argument("--friction", default="paper",
                   help="pseudo-friction mu of sliding notches: a number or a preset "
                   "(free, paper=0.1, ptfe-ptfe, plywood-steel, plywood-plywood, stuck); default paper")
    p.add_argument("--points", type=int, default=50, help="vertices on the longest member (default 50)")
    p.add_argument("--max-iter", type=int, default=300, help="Newton iterations per stage (default 300)")


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate the deployed grid (discrete elastic rods)",
                              description="Static equilibrium of the deployed grid: discrete elastic "
                              "rods with anisotropic cross-section, screws, sliding notches, supports "
                              "and (optionally) self-weight. Writes sim.json (egg.sim/1) and pictures.")
    _common(p)
    p.add_argument("--gravity", action="store_true", help="include self-weight (-z, 9.80665 m/s^2)")
    p.add_argument("--scale", type=_positive, default=1.0, help="scale factor f of geometry and cross-section (default 1)")
    p.add_argument("--material", default=None, help="material id of egg/data/materials.toml (default: the design's)")
    p.add_argument("--init", choices=("surface", "flat"), default="surface",
                   help="start on the design surface (default) or from the flat grid pulled onto the supports")
    p.add_argument("--out", type=Path, required=True, help="sim.json to write")
    p.add_argument("--pictures", type=Path, default=None,
                   help="folder for deviation.png and stress.png (default: next to --out)")
    p.add_argument("--no-pictures", action="store_true", help="skip the pictures")
    p.set_defaults(func=simulate_command)

    p = subparsers.add_parser("scale", help="scaling study: NRMSE over scale factor and material",
                              description="Simulate the design at several scale factors, with and "
                              "without gravity, for several materials, in parallel (all cores, or a "
                              "Dask cluster with --scheduler). Writes scaling.json, scaling.csv and plots.")
    _common(p)
    p.add_argument("--factors", default="1..6", help="scale factors: 1..6, 1..3:0.5 or 1,2,5 (default 1..6)")
    p.add_argument("--materials", default="limewood,birch-plywood,poplar-plywood",
                   help="comma-separated material ids (default: the paper's three)")
    p.add_argument("--compare-at", type=_positive, default=None, help="factor at which materials are compared (default 5)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--scheduler-timeout", type=_positive, default=10.0,
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=scale_command)


def simulate_command(args) -> int:
    from .. import materials
    from ..files import write_json
    from ..progress import stderr_progress
    from .simulate import sim_document, simulate
    from .sliding import friction_mu
    from .solver import SolverOptions

    if args.points < 6:
        raise EggValueError(f"--points {args.points} is too few; use at least 6")
    friction_mu(args.friction)  # bad flags fail before any work
    if args.material:
        materials.get(args.material)
    design = read_design(args.design)
    progress = stderr_progress()
    out = simulate(design, scale=args.scale, gravity=args.gravity, material=args.material,
                   friction=args.friction, points=args.points, init=args.init,
                   options=SolverOptions(max_iter=args.max_iter), progress=progress)
    doc = sim_document(out, args.design)
    if not args.no_pictures:
        from .pictures import simulation_pictures

        doc["pictures"] = simulation_pictures(out, doc, args.pictures or args.out.parent)
    write_json(args.out, doc)
    d = doc["deviation"]
    verdict = "converged" if doc["converged"] else f"NOT converged ({doc['status']})"
    print(f"{args.out}: {verdict} after {doc['iterations']} iterations in {out.seconds:.1f} s, "
          f"residual force {doc['residual_force']:.2e} N; deviation mean {d['mean'] * 1e3:.2f} mm, "
          f"max {d['max'] * 1e3:.2f} mm, NRMSE {d['nrmse'] * 1e3:.3f} mm; "
          f"breaking lamellas: {', '.join(map(str, doc['breaking'])) or 'none'}")
    return 0 if doc["converged"] else 1


def scale_command(args) -> int:
    import csv
    import io

    from ..files import write_atomic, write_json
    from ..progress import stderr_progress
    from .pictures import scaling_pictures
    from .scaling import parse_factors, run_study, summarise
    from .sliding import friction_mu

    factors = parse_factors(args.factors)
    friction_mu(args.friction)
    materials = [m.strip() for m in args.materials.split(",") if m.strip()]
    if not materials:
        raise EggValueError("--materials is empty; name at least one material id")
    design = read_design(args.design)
    rows = run_study(design, factors, materials, friction=args.friction, points=args.points,
                     workers=args.workers, scheduler=args.scheduler, progress=stderr_progress(),
                     max_iter=args.max_iter, connect_timeout=args.scheduler_timeout)
    summary = summarise(rows, compare_at=args.compare_at)
    pics = scaling_pictures(rows, summary, args.out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_atomic(args.out / "scaling.csv", buf.getvalue())
    write_json(args.out / "scaling.json", {"schema": "egg.scaling/1", "design": str(args.design),
                                           "factors": factors, "rows": rows, "summary": summary,
                                           "pictures": pics})
    for m, info in summary["materials"].items():
        col = info["collapse_factor"]
        print(f"{m:>16}: E/rho = {info['specific_modulus'] / 1e6:5.1f}e6 m^2/s^2, "
              f"collapse at f = {col if col is not None else f'> {max(factors):g}'}")
    print(f"ranking at f = {summary['compare_at']:g}: {', '.join(summary['ranking_at_compare'])}")
    bad = [r for r in rows if not r["converged"]]
    if bad:
        print(f"{len(bad)} of {len(rows)} simulations did not converge (see scaling.csv)")
    print(f"wrote {args.out}/scaling.json, scaling.csv, {Path(pics['nrmse_vs_scale']).name}, {Path(pics['materials']).name}")
    return 0


def demo_step(out_dir: Path, design_path: Path, progress=None) -> dict:
    """The simulation step of ``egg demo`` (called with the demo folder and its design.json).

    Writes ``sim/sim.json`` (with gravity), ``sim/deviation.png`` and ``sim/stress.png`` under
    ``out_dir`` and returns, for the HTML summary, ``{"sim.json": path, "figures": {label:
    value}, "pictures": [paths]}`` with paths relative to ``out_dir``.
    """
    from ..files import write_json
    from .pictures import simulation_pictures
    from .simulate import sim_document, simulate

    out_dir = Path(out_dir)
    folder = out_dir / "sim"
    folder.mkdir(parents=True, exist_ok=True)
    design = read_design(design_path)
    out = simulate(design, gravity=True, progress=progress)
    doc = sim_document(out, design_path)
    pics = simulation_pictures(out, doc, folder)
    doc["pictures"] = {k: Path(v).name for k, v in pics.items()}
    write_json(folder / "sim.json", doc)
    d = doc["deviation"]
    return {
        "sim.json": "sim/sim.json",
        "figures": {
            "converged": doc["converged"] if doc["converged"] else f"NO: {doc['status']}",
            "Newton iterations": doc["iterations"],
            "residual force (N)": f"{doc['residual_force']:.2e} (tolerance {doc['tolerance']:.2e})",
            "simulation time (s)": round(out.seconds, 2),
            "mean / max deviation (mm)": f"{1e3 * d['mean']:.2f} / {1e3 * d['max']:.2f}",
            "NRMSE (mm)": round(1e3 * d["nrmse"], 3),
            "peak bending stress (MPa)": round(max(s["sigma_max"] for s in doc["stress"]) / 1e6, 1),
            "material strength (MPa)": round(doc["stress"][0]["strength"] / 1e6, 1),
            "breaking lamellas": ", ".join(map(str, doc["breaking"])) or "none",
        },
        "pictures": [f"sim/{Path(v).name}" for v in pics.values()],
    }
