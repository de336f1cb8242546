"""Benchmark of the simulation (run as ``python benchmarks/bench_sim.py``; not a test).

1. The pavilion grid (egg layout example:pavilion, 12 + 12 members, 50 points on the longest
   member): time to equilibrium without and with gravity (target: under 10 s).
2. How the time grows with the number of members (k + k members, k = 4 ... 16).
3. The scaling study on the pavilion: serial against the process pool on all cores.
Prints its figures; writes nothing outside benchmarks/out/.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
OUT = ROOT / "out" / "bench_sim"
sys.path.insert(0, str(ROOT.parent))


def layout(k: int) -> Path:
    from egg.cli import main

    path = OUT / f"pavilion_{k}x{k}.json"
    if not path.is_file():
        rc = main(["layout", "example:pavilion", "--members", str(k), str(k), "--out", str(path)])
        if rc != 0:
            raise SystemExit(f"egg layout failed for {k} x {k} members")
    return path


def timed_simulation(design, gravity: bool, points: int = 50):
    from egg.sim.model import from_design
    from egg.sim.simulate import equilibrium

    t0 = time.perf_counter()
    model = from_design(design, gravity=gravity, points=points)
    system = model.structure.build()
    t1 = time.perf_counter()
    res, stages = equilibrium(system, gravity=gravity)
    t2 = time.perf_counter()
    return {"build_s": t1 - t0, "solve_s": t2 - t1, "ndof": system.ndof,
            "iterations": sum(s.iterations for s in stages),
            "converged": all(s.converged for s in stages), "residual": res.residual}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    from egg.contracts.design import read as read_design

    print(f"machine: {os.cpu_count()} cores")
    print("\n1. pavilion 12 + 12 members, 50 points per member")
    design = read_design(layout(12))
    for gravity in (False, True):
        r = timed_simulation(design, gravity)
        print(f"   gravity={gravity!s:5}: {r['ndof']} DOFs, model {r['build_s']:.2f} s, equilibrium "
              f"{r['solve_s']:.2f} s in {r['iterations']} Newton iterations, converged={r['converged']}, "
              f"residual {r['residual']:.1e} N")

    print("\n2. growth with the number of members (no gravity, 50 points on the longest member)")
    rows = []
    for k in (4, 6, 8, 12, 16):
        r = timed_simulation(read_design(layout(k)), gravity=False)
        rows.append((2 * k, r))
        print(f"   {2 * k:3d} members: {r['ndof']:6d} DOFs, {r['iterations']:3d} iterations, "
              f"{r['solve_s']:6.2f} s ({1e3 * r['solve_s'] / max(r['iterations'], 1):6.1f} ms/iteration), "
              f"converged={r['converged']}")
    n = np.array([m for m, _ in rows], float)
    t = np.array([r["solve_s"] / max(r["iterations"], 1) for _, r in rows])
    slope = np.polyfit(np.log(n), np.log(t), 1)[0]
    print(f"   time per iteration grows like (members)^{slope:.2f}")

    print("\n3. scaling study on the pavilion: f = 1, 3, 5, two materials, with and without gravity")
    from egg.sim.scaling import run_study, summarise

    study = dict(factors=[1.0, 3.0, 5.0], materials=["poplar-plywood", "birch-plywood"], points=30)
    t0 = time.perf_counter()
    serial = run_study(design, workers=1, **study)
    t1 = time.perf_counter()
    par = run_study(design, **study)
    t2 = time.perf_counter()
    print(f"   {len(serial)} simulations: serial {t1 - t0:.1f} s, process pool ({os.cpu_count()} cores) {t2 - t1:.1f} s")
    same = all(abs(a.nrmse - b.nrmse) <= 1e-12 * abs(a.nrmse) for a, b in zip(serial, par))
    print(f"   identical results: {same}")
    for r in par:
        print(f"   {r.material:>15} f={r.scale:.0f} gravity={r.gravity!s:5} NRMSE {1e3 * r.nrmse:.3f} mm "
              f"converged={r.converged}")
    s = summarise(par, compare_at=5.0)
    print(f"   ranking at f = 5: {', '.join(s.ranking)}")
    (OUT / "results.json").write_text(json.dumps({"growth": [(m, r) for m, r in rows],
                                                  "study": [c.to_dict() for c in par]}, indent=1))


if __name__ == "__main__":
    main()
