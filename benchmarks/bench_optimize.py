"""Benchmark of inverse design (run as ``python benchmarks/bench_optimize.py [BUDGET] [EXAMPLE ...]``;
not a test).

For the pavilion, the archway and the saddle (egg.examples, default options: alpha auto, uniform
spacing, the default supports): ``egg layout``, then ``egg optimize --budget BUDGET`` (default
10min) as a user runs it, from a fresh process, timed whole. The reference is the untuned design
simulated with the same settings in the same run (the ``untuned`` figure the command records:
``egg simulate`` of the input). Target (issue 16): at the default number of supports the tuned
NRMSE at least 30% lower than the untuned, and the pavilion search within 10 minutes.
Prints one line per example and a JSON summary; writes nothing outside benchmarks/out/.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = ROOT / "out" / "bench_optimize"
EGG = [sys.executable, "-m", "egg.cli"]
EXAMPLES = ("pavilion", "archway", "saddle")


def run(cmd: list[str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT.parent, capture_output=True, text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-400:]}")
    return time.perf_counter() - start


def main() -> int:
    budget = sys.argv[1] if len(sys.argv) > 1 else "10min"
    names = sys.argv[2:] or list(EXAMPLES)
    OUT.mkdir(parents=True, exist_ok=True)
    summary = {}
    for name in names:
        design, tuned = OUT / f"{name}.json", OUT / f"{name}-tuned.json"
        run(EGG + ["layout", f"example:{name}", "--out", str(design), "--force"])
        seconds = run(EGG + ["optimize", str(design), "--out", str(tuned), "--budget", budget, "--force"])
        r = json.loads(tuned.read_text())["optimize"]
        t, u = r["tuned"], r["untuned"]
        summary[name] = {
            "seconds": round(seconds, 1), "evaluations": r["evaluations"],
            "untuned_nrmse_mm": round(1e3 * u["deviation"]["nrmse"], 3),
            "tuned_nrmse_mm": round(1e3 * t["deviation"]["nrmse"], 3),
            "untuned_max_mm": round(1e3 * u["deviation"]["max"], 2),
            "tuned_max_mm": round(1e3 * t["deviation"]["max"], 2),
            "lower_by": round(100 * r["improvement"], 1), "supports": len(t["supports"]),
            "alpha_deg": [round(math.degrees(u["alpha"]), 2), round(math.degrees(t["alpha"]), 2)],
            "spacing_warp": t["spacing_warp"], "target_30pct": r["improvement"] >= 0.30,
        }
        s = summary[name]
        print(f"{name:>9}: NRMSE {s['untuned_nrmse_mm']:.3f} -> {s['tuned_nrmse_mm']:.3f} mm "
              f"({s['lower_by']:.1f}% lower), max {s['untuned_max_mm']:.2f} -> {s['tuned_max_mm']:.2f} mm, "
              f"{s['supports']} supports, alpha {s['alpha_deg'][0]} -> {s['alpha_deg'][1]} deg, "
              f"{s['evaluations']} candidates, {s['seconds']:.0f} s whole command", flush=True)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
