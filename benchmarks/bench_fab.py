"""Benchmark of egg fab: timings, nesting yield against its lower bounds, segments, laser time.

Run: python benchmarks/bench_fab.py   (writes into benchmarks/out/fab-*)
Cases: the real pavilion layout (desktop scale, limewood) and a medium-scale grid like the
paper's 3.1 x 2.1 m poplar-plywood model (synthetic flat layout with notches).
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from fab import cli, synthetic  # noqa: E402
from fab.pipeline import FabOptions  # noqa: E402


def case(name: str, design_path: Path, opts: FabOptions) -> dict:
    out = ROOT / "out" / f"fab-{name}"
    t = time.perf_counter()
    doc = cli.run(design_path, out, opts)
    dt = time.perf_counter() - t
    s, n = doc["summary"], doc["nesting"]
    files = sum(1 for _ in out.rglob("*") if _.is_file())
    return {"case": name, "seconds": round(dt, 2), "files": files, "members": s["members"], "pieces": s["pieces"],
            "splice plates": s["splice_plates"], "stock panels": s["stock_panels"], "area lower bound": n["stock_panels_area_lower_bound"],
            "yield %": round(100 * s["yield"], 1), "strip lower bound in panels": n["stock_panels_strip_lower_bound"], "strips": n["strips"], "strips lower bound": n["strips_lower_bound"],
            "boards": s["boards"], "segments": s["segments"], "stickers": doc["stickers"], "notches": doc["notches"],
            "supports": len(doc["supports"]), "laser min": round(s["laser_time_min"], 1),
            "concrete l": round(s["concrete_volume_l"], 2)}


def main() -> int:
    (ROOT / "out").mkdir(exist_ok=True)
    rows = []
    try:
        from egg.cli import main as egg

        pav = ROOT / "out" / "pavilion-design.json"
        t = time.perf_counter()
        if egg(["layout", "example:pavilion", "--out", str(pav)]) == 0:
            print(f"layout of example:pavilion: {time.perf_counter() - t:.1f} s", file=sys.stderr)
            rows.append(case("pavilion", pav, FabOptions()))
    except ImportError:
        print("egg layout not available: pavilion case skipped", file=sys.stderr)
    medium = ROOT / "out" / "medium-design.json"
    medium.write_text(json.dumps(synthetic.grid_design(n_g=12, n_h=16, spacing=0.19, width=0.04, thickness=0.003,
                                                       alpha=math.radians(80), notch_amp=0.02)))
    rows.append(case("medium-3mm-poplar", medium, FabOptions()))
    rows.append(case("medium-common-line", medium, FabOptions(common_line=True)))
    keys = list(rows[0])
    kw = max(len(k) for k in keys)
    cw = [max(len(str(v)) for v in r.values()) + 2 for r in rows]
    for k in keys:
        print(f"{k:<{kw}}" + "".join(f"{str(r[k]):>{w}}" for r, w in zip(rows, cw)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
