"""Layout speed: the whole layout of a ~50,000-vertex surface with 20 + 20 members.

Run: ``.venv/bin/python benchmarks/bench_layout.py`` (one process, so one core). Prints the
time of each stage and the total from a validated Surface to the finished layout, including
the construction of geometry-central's tracer and edge-flip solver.
"""

import time

import numpy as np

from egg import examples, layout, surface


def main() -> None:
    ex = examples.get("pavilion")
    v, f = examples.grid_mesh(ex.shape, ex.domain, (265, 189))
    surf = surface.from_arrays(v, f, path="pavilion-50k")
    print(f"surface: {len(surf.vertices)} vertices, {len(surf.faces)} faces")
    marks = {}
    start = time.perf_counter()

    def progress(step, done, total):
        if done >= total:
            marks[step] = time.perf_counter() - start

    best = None
    for run in range(3):
        surf = surface.from_arrays(v, f, path="pavilion-50k")  # fresh caches: solvers rebuilt each run
        marks.clear()
        start = time.perf_counter()
        result = layout.layout(surf, ex.corners, members=(20, 20), progress=progress)
        total = time.perf_counter() - start
        best = total if best is None else min(best, total)
        print(f"run {run + 1}: {total:.2f} s  (" + ", ".join(f"{k} done at {t:.2f} s" for k, t in marks.items()) + ")")
    mismatch = max(abs(m.length - m.plane_length) / m.length for m in result.members)
    print(f"best of 3: {best:.2f} s for {len(result.members)} members, {len(result.connections)} connections, "
          f"{len(result.notches)} notches; worst relative length mismatch {mismatch:.1e}; "
          f"alpha {np.degrees(result.alpha):.2f} deg")


if __name__ == "__main__":
    main()
