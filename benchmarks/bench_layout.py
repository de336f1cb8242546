"""Layout speed and memory: the whole ``egg layout`` command in a fresh process against 100
heat-method distance solves (potpourri3d) measured in the same run (issue 12, item 6).

Run: ``.venv/bin/python benchmarks/bench_layout.py [--vertices 50000] [--members 20 20]``.
It writes the pavilion (the bumps) at about ``--vertices`` vertices as an OBJ file, then, each in
a fresh process, times (a) ``egg layout FILE --corners ... --members NG NH`` from start to exit
and (b) the reference: reading the same OBJ, building ``MeshHeatMethodDistanceSolver`` and 100
``compute_distance`` calls from vertices spread over the mesh. Prints both, their ratio (target
<= 0.6 at 50k vertices, 20 + 20 members) and the peak resident memory of the layout process
(target < 3 GB at 1M vertices).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REFERENCE = """
import sys, time
import numpy as np, trimesh, potpourri3d as pp3d
mesh = trimesh.load(sys.argv[1], process=False, force="mesh")
v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
start = time.perf_counter()
solver = pp3d.MeshHeatMethodDistanceSolver(v, f)
for k in np.linspace(0, len(v) - 1, 100).astype(int):
    solver.compute_distance(int(k))
print(time.perf_counter() - start)
"""


def run_timed(argv: list[str]) -> tuple[float, float, str]:
    """Wall time (s), peak resident memory (GB: getrusage's largest finished child, so call it
    for the process to measure before any larger one) and standard output of one fresh process."""
    import resource

    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv[:4])} ... failed ({done.returncode}): {done.stderr.strip()[-400:]}")
    return wall, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024**2, done.stdout


def main() -> None:
    import numpy as np
    import trimesh

    from egg import examples

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vertices", type=int, default=50_000)
    parser.add_argument("--members", type=int, nargs=2, default=(20, 20))
    args = parser.parse_args()
    ex = examples.get("pavilion")
    u0, u1, v0, v1 = ex.domain
    nu = int(round(np.sqrt(args.vertices * (u1 - u0) / (v1 - v0))))
    nv = int(round(args.vertices / nu))
    v, f = examples.grid_mesh(ex.shape, ex.domain, (nu, nv))
    with tempfile.TemporaryDirectory() as tmp:
        mesh = Path(tmp) / "pavilion.obj"
        trimesh.Trimesh(v, f, process=False).export(mesh)
        # the example's corners lifted onto its surface (its corner points are at z = 0)
        on = [ex.shape(np.array(c[0]), np.array(c[1])) for c in ex.corners]
        corners = [",".join(f"{float(x):.6f}" for x in c) for c in on]
        out = Path(tmp) / "design.json"
        layout_argv = [sys.executable, "-m", "egg.cli", "layout", str(mesh), "--corners", *corners,
                       "--members", *map(str, args.members), "--out", str(out)]
        wall, rss, _ = run_timed(layout_argv)  # first: the peak memory is then this process's
        reference_wall, _, printed = run_timed([sys.executable, "-c", REFERENCE, str(mesh)])
        reference = float(printed.strip().splitlines()[-1])
        doc = json.loads(out.read_text())
    print(f"surface: {len(v)} vertices, {len(f)} faces; {args.members[0]} + {args.members[1]} members "
          f"({len(doc['members'])} written)")
    print(f"egg layout (fresh process, wall): {wall:.2f} s, peak RSS {rss:.2f} GB")
    print(f"reference: 100 heat solves incl. factorisation {reference:.2f} s (its process: {reference_wall:.2f} s)")
    print(f"ratio egg layout / 100 heat solves: {wall / reference:.2f} (target <= 0.6)")


if __name__ == "__main__":
    main()
