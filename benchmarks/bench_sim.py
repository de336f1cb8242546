"""Benchmark of the simulation (run as ``python benchmarks/bench_sim.py``; not a test).

Every timing runs in a fresh process (``bench_sim.py --one ...``), against a reference measured
in the same run:

1. The equilibrium of the pavilion grid (egg layout example:pavilion --members k k, 50 points
   on the longest member, no gravity) for k = 8, 12, 20, 32 with the solver's defaults
   (CHOLMOD, fixed Hessian pattern, projected stretching) against the previous solver
   (``SolverOptions(factorization="superlu", project_stretch=False)``: SuperLU with COLAMD,
   COO -> CSR every step): seconds, iterations, the ratio, and the difference of the NRMSE
   (targets: 20 + 20 under 2.5 s, 32 + 32 under 10 s, the same NRMSE to 1e-6).
2. Heavy gravity: birch plywood at f = 5 with gravity on 12 + 12 (the previous solver needed
   862 iterations and 911 s, or --max-iter 1500).
3. Friction that follows the deployment (``--only 3``): ``egg simulate --init flat`` (deployed
   along the paper's path: two corners pulled apart, then the supports fixed) against
   ``--init surface`` (target: within 3x, in Newton iterations and in wall time of the whole
   command, each a fresh process, no pictures) at --friction 0 (the same state),
   plywood-plywood (0.273) and stuck (1.0), on the 12 + 12 pavilion and the archway
   (``egg layout example:archway``).
4. ``egg simulate`` as a user runs it (fresh process, no pictures) on 20 + 20, against
   ``egg --version`` (start-up alone).
Prints its figures; writes nothing outside benchmarks/out/. ``--only 1,3`` runs those parts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = ROOT / "out" / "bench_sim"
sys.path.insert(0, str(ROOT.parent))
PREVIOUS = {"factorization": "superlu", "project_stretch": False}


def layout(k: int) -> Path:
    from egg.cli import main

    path = OUT / f"pavilion_{k}x{k}.json"
    if not path.is_file():
        rc = main(["layout", "example:pavilion", "--members", str(k), str(k), "--out", str(path)])
        if rc != 0:
            raise SystemExit(f"egg layout failed for {k} x {k} members")
    return path


def example(name: str) -> Path:
    """design.json of ``egg layout example:NAME`` (default flags), made once."""
    from egg.cli import main

    path = OUT / f"{name}.json"
    if not path.is_file() and main(["layout", f"example:{name}", "--out", str(path)]) != 0:
        raise SystemExit(f"egg layout failed for example:{name}")
    return path


def simulate_command(design: Path, friction: str, init: str) -> dict:
    """``egg simulate`` as a user runs it (fresh process, no pictures), timed as a whole, and
    what its sim.json says: iterations (and per stage), convergence, NRMSE, node points."""
    from egg.contracts.sim import read

    out = OUT / f"{design.stem}_{friction}_{init}.json"
    cmd = [str(Path(sys.executable).parent / "egg"), "simulate", str(design), "--friction", friction,
           "--init", init, "--no-pictures", "--force", "--out", str(out)]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT.parent)})
    seconds = time.perf_counter() - t0
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed: {done.stderr.strip().splitlines()[-1:]}")
    sim = read(out)
    return {"command_seconds": seconds, "solve_seconds": sim.seconds, "iterations": sim.iterations,
            "per_stage": [st.iterations for st in sim.stages], "converged": sim.converged,
            "nrmse": sim.deviation.nrmse, "points": sim.node_points}


def one(args: dict) -> dict:
    """One measurement in this process: the equilibrium of a design (see :func:`main`)."""
    import numpy as np

    from egg.contracts.design import read
    from egg.sim.document import sim_document
    from egg.sim.model import from_design
    from egg.sim.simulate import simulate
    from egg.sim.solver import SolverOptions

    design = read(args["design"])
    kw = dict(scale=args.get("scale", 1.0), gravity=args.get("gravity", False), material=args.get("material"),
              friction=args.get("friction", "paper"))
    model = from_design(design, **kw)  # the model (and the surface it reloads) outside the timing
    t0 = time.perf_counter()
    out = simulate(design, **kw, init=args.get("init", "surface"), model=model,
                   options=SolverOptions(**args.get("options", {})))
    seconds = time.perf_counter() - t0
    sim = sim_document(out)
    return {"seconds": seconds, "iterations": out.iterations, "converged": out.converged, "ndof": out.system.ndof,
            "nrmse": sim.deviation.nrmse, "points": np.asarray(sim.node_points).tolist(),
            "status": sim.status}


def run_one(args: dict) -> dict:
    done = subprocess.run([sys.executable, __file__, "--one", json.dumps(args)], capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"measurement {args} failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(parts=(1, 2, 3, 4)) -> None:
    import numpy as np

    OUT.mkdir(parents=True, exist_ok=True)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    results = {}
    if 1 in parts:
        print("\n1. equilibrium of the pavilion k + k, 50 points, no gravity: defaults against the previous solver")
        for k in (8, 12, 20, 32):
            path = str(layout(k))
            new = run_one({"design": path})
            old = run_one({"design": path, "options": PREVIOUS})
            dn = abs(new["nrmse"] - old["nrmse"])
            dp = float(np.max(np.linalg.norm(np.array(new["points"]) - np.array(old["points"]), axis=1)))
            results[f"{k}+{k}"] = {"new": {k_: v for k_, v in new.items() if k_ != "points"},
                                   "previous": {k_: v for k_, v in old.items() if k_ != "points"}}
            print(f"   {k:2d}+{k:<2d} {new['ndof']:6d} DOFs: {new['seconds']:6.2f} s in {new['iterations']:3d} iterations "
                  f"(previous {old['seconds']:6.2f} s in {old['iterations']:3d}): {old['seconds'] / new['seconds']:5.1f}x; "
                  f"NRMSE {1e3 * new['nrmse']:.6f} mm, difference {dn:.1e} m, nodes within {dp:.1e} m; "
                  f"converged {new['converged']}/{old['converged']}", flush=True)

    if 2 in parts:
        print("\n2. heavy gravity: birch plywood, f = 5, with gravity, 12 + 12")
        r = run_one({"design": str(layout(12)), "scale": 5.0, "gravity": True, "material": "birch-plywood"})
        results["birch f=5 gravity"] = {k_: v for k_, v in r.items() if k_ != "points"}
        print(f"   {r['seconds']:.2f} s in {r['iterations']} iterations, converged {r['converged']}, "
              f"NRMSE {1e3 * r['nrmse']:.3f} mm", flush=True)

    if 3 in parts:
        print("\n3. `egg simulate --init flat` (the paper's path) against `--init surface`, whole commands, no gravity")
        for name, path in (("pavilion 12+12", layout(12)), ("archway", example("archway"))):
            for friction in ("0", "plywood-plywood", "stuck"):
                runs = {init: simulate_command(path, friction, init) for init in ("surface", "flat")}
                surf, flat = runs["surface"], runs["flat"]
                dp = float(np.max(np.linalg.norm(np.array(surf["points"]) - np.array(flat["points"]), axis=1)))
                results[f"{name}, friction {friction}"] = {
                    init: {k_: v for k_, v in r.items() if k_ != "points"} for init, r in runs.items()} | {
                    "nodes_apart_m": dp}
                print(f"   {name:14} friction {friction:15}: flat {flat['command_seconds']:5.2f} s, "
                      f"{flat['iterations']:3d} iterations {flat['per_stage']}; surface "
                      f"{surf['command_seconds']:5.2f} s, {surf['iterations']:3d}: "
                      f"{flat['command_seconds'] / surf['command_seconds']:.2f}x time, "
                      f"{flat['iterations'] / surf['iterations']:.2f}x iterations; NRMSE "
                      f"{1e3 * flat['nrmse']:.3f} / {1e3 * surf['nrmse']:.3f} mm, nodes {1e3 * dp:.4f} mm apart; "
                      f"converged {flat['converged']}/{surf['converged']}", flush=True)

    if 4 in parts:
        print("\n4. `egg simulate` from a fresh process (no pictures), 20 + 20")
        egg = [str(Path(sys.executable).parent / "egg")]
        times = {}
        for name, cmd in (("egg --version", egg + ["--version"]),
                          ("egg simulate", egg + ["simulate", str(layout(20)), "--no-pictures", "--force",
                                                  "--out", str(OUT / "sim_20x20.json")])):
            t0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=False, env={**os.environ, "PYTHONPATH": str(ROOT.parent)})
            times[name] = time.perf_counter() - t0
            print(f"   {name:<28} {times[name]:6.2f} s", flush=True)
        results["commands"] = times
    (OUT / "results.json").write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--one":
        print(json.dumps(one(json.loads(sys.argv[2]))))
    elif len(sys.argv) == 3 and sys.argv[1] == "--only":
        main(tuple(int(p) for p in sys.argv[2].split(",")))
    else:
        main()
