"""Layout speed and memory: the whole ``egg layout`` command in a fresh process against 100
heat-method distance solves (potpourri3d) measured in the same run (issue 12, item 6).

Run: ``.venv/bin/python benchmarks/bench_layout.py [--vertices 50000] [--members 20 20] [--runs 3]``.
It writes the pavilion (the bumps) at about ``--vertices`` vertices as an OBJ file, then, each in
a fresh process, times (a) ``egg layout FILE --corners ... --members NG NH`` from start to exit
and (b) the reference: reading the same OBJ, building ``MeshHeatMethodDistanceSolver`` and 100
``compute_distance`` calls from vertices spread over the mesh (timed inside its process). With
``--runs N`` the two alternate N times. Prints both as wall time and as CPU time (user + system:
on a shared, loaded machine the CPU time of a process varies less than its wall time), their
ratios (target <= 0.6 at 50k vertices, 20 + 20 members; the median over the runs), the load
average and the peak resident memory of the layout process (target < 3 GB at 1M vertices); with
``--memory`` also the peak memory of the layout and the children it forks together (PSS: the
pages they share counted once).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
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
start, cpu = time.perf_counter(), time.process_time()
solver = pp3d.MeshHeatMethodDistanceSolver(v, f)
for k in np.linspace(0, len(v) - 1, 100).astype(int):
    solver.compute_distance(int(k))
print(time.perf_counter() - start, time.process_time() - cpu)
"""


#: the project this benchmark belongs to: its code is the code measured (not whatever ``-m egg.cli``
#: would find from the current folder)
ROOT = Path(__file__).resolve().parents[1]


def run_timed(argv: list[str], cwd: Path, memory: bool = False) -> tuple[float, float, float, float, str]:
    """Wall time (s), CPU time (s, user + system, of the process and the children it forks),
    peak resident memory (GB: getrusage's largest finished process, so call it for the process
    to measure before any larger one), with ``memory`` the peak proportional set size of the
    process and its children together (GB, sampled every 0.2 s: pages they share count once;
    else NaN), and standard output of one fresh process, run in ``cwd`` with this project first
    on its path."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(argv, stdout=out, stderr=err, text=True, cwd=cwd, env=env)
        together = _peak_pss(proc) if memory else float("nan")
        proc.wait()
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv[:4])} ... failed ({proc.returncode}): {stderr.strip()[-400:]}")
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu, after.ru_maxrss / 1024**2, together, stdout


def _peak_pss(proc: subprocess.Popen) -> float:
    """The largest sum of PSS (GB) of ``proc`` and its descendants seen until it ends."""
    import psutil

    peak, root = 0.0, psutil.Process(proc.pid)
    while proc.poll() is None:
        total = 0
        try:
            family = [root, *root.children(recursive=True)]
        except psutil.Error:
            break
        for p in family:
            try:
                total += p.memory_full_info().pss
            except psutil.Error:  # ended meanwhile
                pass
        peak = max(peak, total / 1024**3)
        time.sleep(0.2)
    return peak


def main() -> None:
    import numpy as np
    import trimesh

    from egg import examples

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vertices", type=int, default=50_000)
    parser.add_argument("--members", type=int, nargs=2, default=(20, 20))
    parser.add_argument("--runs", type=int, default=1, help="layout and reference alternately, this many times each")
    parser.add_argument("--memory", action="store_true",
                        help="also sample the memory of the layout and its forked children together (PSS); this "
                             "takes CPU time of its own, so time without it")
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
        load = os.getloadavg()[0]
        print(f"surface: {len(v)} vertices, {len(f)} faces; {args.members[0]} + {args.members[1]} members; "
              f"load average {load:.2f}")
        walls, cpus = [], []
        for run in range(args.runs):
            wall, cpu, rss, pss, _ = run_timed(layout_argv, Path(tmp), memory=args.memory)  # first: the peak is its own
            _, _, _, _, printed = run_timed([sys.executable, "-c", REFERENCE, str(mesh)], Path(tmp))
            ref_wall, ref_cpu = map(float, printed.strip().splitlines()[-1].split())
            walls.append(wall / ref_wall)
            cpus.append(cpu / ref_cpu)
            together = f" (all its processes together: {pss:.2f} GB PSS)" if args.memory else ""
            print(f"run {run + 1}: egg layout (fresh process) {wall:.2f} s wall, {cpu:.2f} s CPU, peak RSS {rss:.2f} GB"
                  f"{together}; "
                  f"100 heat solves incl. factorisation {ref_wall:.2f} s wall, {ref_cpu:.2f} s CPU; "
                  f"ratios {walls[-1]:.2f} wall, {cpus[-1]:.2f} CPU")
        doc = json.loads(out.read_text())
    print(f"{len(doc['members'])} members written; load average {load:.2f} before, {os.getloadavg()[0]:.2f} after")
    print(f"ratio egg layout / 100 heat solves (median of {args.runs}): {statistics.median(walls):.2f} wall, "
          f"{statistics.median(cpus):.2f} CPU (target <= 0.6)")


if __name__ == "__main__":
    main()
