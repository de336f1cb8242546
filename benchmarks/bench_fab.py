"""Benchmark of egg fab: timings, nesting yield against its lower bounds, segments, laser time.

Run: python benchmarks/bench_fab.py   (writes into benchmarks/out/fab-*)
Cases: the real pavilion layout (desktop scale, limewood; its default 17 x 1.7 mm section has no
stock of its own, so it is planned on --stock limewood-1mm as the old default did) and a
medium-scale grid like the paper's 3.1 x 2.1 m poplar-plywood model (the exact cylinder grid of
egg.contracts.design.cylinder_grid, 3 mm poplar, with notches). Laser times are the planner
model of `egg machine simulate` (machines.timing) with machines/data/processes.toml.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

import fab  # noqa: E402
from egg.contracts import design as contract  # noqa: E402


def case(name: str, design_path: Path, **kw) -> dict:
    out = ROOT / "out" / f"fab-{name}"
    t = time.perf_counter()
    doc = fab.run_fab(design_path, out, **kw)
    dt = time.perf_counter() - t
    s, n = doc.summary, doc.nesting
    files = sum(1 for _ in out.rglob("*") if _.is_file())
    return {"case": name, "seconds": round(dt, 2), "files": files, "members": s["members"], "pieces": s["pieces"],
            "splice plates": s["splice_plates"], "stock panels": s["stock_panels"], "area lower bound": n["stock_panels_area_lower_bound"],
            "yield %": round(100 * s["yield"], 1), "strip lower bound in panels": n["stock_panels_strip_lower_bound"], "strips": n["strips"], "strips lower bound": n["strips_lower_bound"],
            "boards": s["boards"], "segments": s["segments"], "stickers": doc.stickers, "notches": doc.notches,
            "supports": len(doc.supports), "laser min": round(s["laser_time_min"], 1),
            "sticker laser min": round(s["sticker_laser_time_min"], 1), "concrete l": round(s["concrete_volume_l"], 2)}


def main() -> int:
    (ROOT / "out").mkdir(exist_ok=True)
    rows = []
    from egg.cli import main as egg

    pav = ROOT / "out" / "pavilion-design.json"
    t = time.perf_counter()
    if egg(["layout", "example:pavilion", "--out", str(pav)]) == 0:
        print(f"layout of example:pavilion: {time.perf_counter() - t:.1f} s", file=sys.stderr)
        rows.append(case("pavilion", pav, stock="limewood-1mm"))
    folder = ROOT / "out" / "medium"
    medium = folder / "design.json"
    contract.write(medium, contract.cylinder_grid(folder, n_members=12, width=2.6, radius=3.0, lamella_width=0.04,
                                                  thickness=0.003, notch_slack=0.02))
    rows.append(case("medium-3mm-poplar", medium))
    rows.append(case("medium-common-line", medium, common_line=True))
    keys = list(rows[0])
    kw = max(len(k) for k in keys)
    cw = [max(len(str(v)) for v in r.values()) + 2 for r in rows]
    for k in keys:
        print(f"{k:<{kw}}" + "".join(f"{str(r[k]):>{w}}" for r, w in zip(rows, cw)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
