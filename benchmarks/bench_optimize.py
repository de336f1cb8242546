"""Benchmark of inverse design (run as ``python benchmarks/bench_optimize.py [BUDGET] [EXAMPLE ...]
[--no-warm-start]``; not a test).

For the pavilion, the archway and the saddle (egg.examples, default options: alpha auto, uniform
spacing, the default supports): ``egg layout``, then ``egg optimize --budget BUDGET`` (default
10min) as a user runs it, from a fresh process, timed whole. The reference is the untuned design
simulated with the same settings in the same run (the ``untuned`` figure the command records:
``egg simulate`` of the input). Target (issue 16): at the default number of supports the tuned
NRMSE at least 30% lower than the untuned, and the pavilion search within 10 minutes.
Before that, the warm start (issue 16, round 2): on the pavilion, the first ``MOVES`` support moves
of the default supports, each simulated from the design surface and warm-started from the
default supports' equilibrium, interleaved, without and with gravity (search settings: 25 and 50
points); the ratio of the summed wall times is the speed-up.
When the search changed the lamella thickness (the default search tries the stocks of the
design's material), the line also gives the shares: the input's layout at the tuned thickness
against the input (thickness alone), and the tuned design against that (the layout).
Prints one line per example, with the load average, and a JSON summary; writes nothing outside
benchmarks/out/.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = ROOT / "out" / "bench_optimize"
EGG = [sys.executable, "-m", "egg.cli"]
EXAMPLES = ("pavilion", "archway", "saddle")
MOVES = 8


def warm_start(design_path: Path) -> dict:
    """Cold against warm-started simulations of support moves (module doc): seconds, solver
    iterations and the largest NRMSE difference (mm), per gravity setting."""
    from egg import design_space as space
    from egg import evaluation
    from egg.contracts import design as design_contract
    from egg.optimize import job_of
    from egg.sim.document import sim_document

    design = design_contract.read(design_path)
    ids = tuple(s.connection for s in design.supports)
    moves = space.support_moves(space.boundary_loop(design), ids, space.corner_ids(design))[:MOVES]
    out = {}
    for gravity in (False, True):
        job = job_of(design, gravity, "paper", 50 if gravity else 25, 300)
        base = evaluation.design_of(job, space.Candidate(alpha=float(design.alpha)))
        start = evaluation.simulate_outcome(job, base).result
        seconds, iterations, nrmse = {}, {}, {}
        for x in moves:
            moved = space.with_supports(base, x)
            for warm in (False, True):
                t0 = time.perf_counter()
                o = evaluation.simulate_outcome(job, moved, initial=start if warm else None)
                seconds[warm] = seconds.get(warm, 0.0) + time.perf_counter() - t0
                iterations[warm] = iterations.get(warm, 0) + o.iterations
                nrmse.setdefault(warm, []).append(sim_document(o).deviation.nrmse)
        out["gravity" if gravity else "no gravity"] = {
            "moves": len(moves), "cold_s": round(seconds[False], 2), "warm_s": round(seconds[True], 2),
            "speed_up": round(seconds[False] / seconds[True], 2),
            "cold_iterations": iterations[False], "warm_iterations": iterations[True],
            "largest_nrmse_difference_mm": round(1e3 * max(abs(a - b) for a, b in zip(nrmse[False], nrmse[True])), 4)}
    return out


def load() -> str:
    """The 1, 5 and 15 minute load averages (the machine is shared: report them with every time)."""
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def run(cmd: list[str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT.parent, capture_output=True, text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-400:]}")
    return time.perf_counter() - start


def main() -> int:
    args = [a for a in sys.argv[1:] if a != "--no-warm-start"]
    budget = args[0] if args else "10min"
    names = args[1:] or list(EXAMPLES)
    OUT.mkdir(parents=True, exist_ok=True)
    summary = {}
    if "pavilion" in names and "--no-warm-start" not in sys.argv:
        design = OUT / "pavilion.json"
        run(EGG + ["layout", "example:pavilion", "--out", str(design), "--force"])
        summary["warm_start"] = warm_start(design)
        print("warm start:", json.dumps(summary["warm_start"]), flush=True)
    for name in names:
        design, tuned = OUT / f"{name}.json", OUT / f"{name}-tuned.json"
        run(EGG + ["layout", f"example:{name}", "--out", str(design), "--force"])
        seconds = run(EGG + ["optimize", str(design), "--out", str(tuned), "--budget", budget, "--force"])
        r = json.loads(tuned.read_text())["optimize"]
        t, u = r["tuned"], r["untuned"]
        summary[name] = {
            "seconds": round(seconds, 1), "load": load(), "evaluations": r["evaluations"],
            "untuned_nrmse_mm": round(1e3 * u["deviation"]["nrmse"], 3),
            "tuned_nrmse_mm": round(1e3 * t["deviation"]["nrmse"], 3),
            "untuned_max_mm": round(1e3 * u["deviation"]["max"], 2),
            "tuned_max_mm": round(1e3 * t["deviation"]["max"], 2),
            "lower_by": round(100 * r["improvement"], 1), "supports": len(t["supports"]),
            "alpha_deg": [round(math.degrees(u["alpha"]), 2), round(math.degrees(t["alpha"]), 2)],
            "spacing_warp": t["spacing_warp"], "target_30pct": r["improvement"] >= 0.30,
            "written": r["written"], "thickness_mm": [1e3 * u["thickness"], 1e3 * t["thickness"]],
            "untuned_midsurface_mm": round(1e3 * u["deviation_midsurface"]["nrmse"], 3),
            "tuned_midsurface_mm": round(1e3 * t["deviation_midsurface"]["nrmse"], 3),
        }
        if "shares" in r:  # the thickness changed: how much the thickness alone gives, and the layout
            summary[name].update({
                "untuned_at_tuned_thickness_nrmse_mm": round(
                    1e3 * r["shares"]["untuned_at_tuned_thickness"]["deviation"]["nrmse"], 3),
                "lower_by_thickness": round(100 * r["shares"]["thickness"], 1),
                "lower_by_layout": round(100 * r["shares"]["layout"], 1)})
        s = summary[name]
        print(f"{name:>9}: NRMSE {s['untuned_nrmse_mm']:.3f} -> {s['tuned_nrmse_mm']:.3f} mm "
              f"({s['lower_by']:.1f}% lower), max {s['untuned_max_mm']:.2f} -> {s['tuned_max_mm']:.2f} mm, "
              f"{s['supports']} supports, alpha {s['alpha_deg'][0]} -> {s['alpha_deg'][1]} deg, "
              f"thickness {s['thickness_mm'][0]:g} -> {s['thickness_mm'][1]:g} mm"
              + (f" (thickness alone {s['lower_by_thickness']:.1f}%, layout at that thickness {s['lower_by_layout']:.1f}%)"
                 if "lower_by_layout" in s else "")
              + f", {s['evaluations']} candidates, {s['seconds']:.0f} s whole command, load {load()}", flush=True)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
