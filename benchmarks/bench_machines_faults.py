"""Benchmark: randomized fault injection against REAL GRBL 1.1h firmware, more seeds than the suite.

Run: python benchmarks/bench_machines_faults.py [SEEDS_PER_KIND]  (default 5; 10-15 s per case)

Builds grbl-sim from ``EGG_GRBL_SIM_DIR`` (default /work/shared/grbl-sim) and runs the check of
``tests/test_machines_firmware.py`` (``_fault_case``: a fault at a seeded line, the file fixed, the
job resumed; the firmware's own step log must show the program's path run once, in order, on the
right positions; the beam off by the next status report) for every kind (error, alarm, reset,
cut, and error on the strict firmware) and seed. Prints one JSON line per case and a summary;
"busy" counts runs where grbl-sim's stall rescue fired (a loaded host), which judge nothing.
Exit 1 if any case failed.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import test_machines_firmware as fw  # noqa: E402  (the check lives with the tests)


def main() -> int:
    seeds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    work = Path(tempfile.mkdtemp(prefix="egg-faults-"))
    build = Path(os.environ.get("EGG_GRBL_SIM_DIR", "/work/shared/grbl-sim")) / "build.sh"
    fw.build_firmware(build, work / "grbl")  # build.sh, then the harness fix of the serial rings
    tally: dict[str, dict[str, int]] = {}
    for kind, strict in [("error", False), ("alarm", False), ("reset", False), ("cut", False), ("error", True)]:
        name = kind + ("-strict" if strict else "")
        counts = tally.setdefault(name, {"ok": 0, "failed": 0, "busy": 0})
        for seed in range(100, 100 + seeds):
            t0 = time.monotonic()
            try:
                fw._fault_case(work / "grbl", work / f"{name}-{seed}", kind, seed, strict=strict)
                outcome = "ok"
            except fw.HostTooBusy:
                outcome = "busy"
            except AssertionError as exc:
                outcome = "failed"
                print(f"# {name} seed {seed}: {str(exc)[:300]}", file=sys.stderr)
            counts[outcome] += 1
            print(json.dumps({"kind": name, "seed": seed, "outcome": outcome,
                              "seconds": round(time.monotonic() - t0, 1)}), flush=True)
    print(json.dumps({"summary": tally}))
    return 1 if any(c["failed"] for c in tally.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
