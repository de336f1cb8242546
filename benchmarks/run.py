"""``make bench``: every benchmark, each in a fresh process, then the user's commands timed whole.

The per-stage benchmarks (bench_*.py) time the library steps; the command timings below run
``egg`` exactly as a user does, from a fresh process (start-up, loading and writing included),
each against a reference measured in the same run: ``egg --version`` (interpreter and import
start-up alone). Output: the benchmarks' own lines, then a table of command times (best of N).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the `egg` command as installed (not `python -m`, which would put the working folder, and the
#: output folders in it such as fab/, first on the import path)
EGG = [str(Path(sys.executable).parent / "egg")]


def timed(cmd: list[str], cwd: Path, repeat: int = 1) -> tuple[float, int]:
    """Best wall time (s) of ``repeat`` runs of ``cmd`` and its exit code (0 or 1; else it stops)."""
    best, code = float("inf"), 0
    for _ in range(repeat):
        start = time.perf_counter()
        done = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        elapsed = time.perf_counter() - start
        if done.returncode not in (0, 1):
            raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip().splitlines()[-1:]}")
        best, code = min(best, elapsed), done.returncode
    return best, code


def commands(work: Path) -> list[tuple[str, list[str], int]]:
    return [
        ("egg --version (start-up reference)", EGG + ["--version"], 3),
        ("egg layout example:pavilion --thickness 1mm", EGG + ["layout", "example:pavilion", "--thickness", "1mm",
                                                      "--out", "design.json"], 3),
        ("egg simulate design.json", EGG + ["simulate", "design.json", "--out", "sim.json"], 1),
        ("egg fab design.json", EGG + ["fab", "design.json", "--out", "fab"], 1),
        ("egg demo", EGG + ["demo", "--out", "demo"], 1),
    ]


def main() -> int:
    only = sys.argv[1:]
    for bench in sorted(HERE.glob("bench_*.py")):
        if only and bench.stem not in only:
            continue
        print(f"== {bench.name}", flush=True)
        subprocess.run([sys.executable, str(bench)], check=False)
    if only and "commands" not in only:
        return 0
    print("== whole commands from a fresh process (best of N)", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for title, cmd, repeat in commands(work):
            seconds, code = timed(cmd, work, repeat)
            print(f"{title:<46} {seconds:7.2f} s  (best of {repeat}, exit {code})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
