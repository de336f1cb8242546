"""Benchmark of the machine link: streaming throughput against the planner-ideal, on the GRBL simulator.

Run: python benchmarks/bench_machines.py  (about half a minute on 2 cores)

The planner-ideal time is the time the controller's own planner needs when its queue is never
starved (lines fed with no transmission delay into an unbounded buffer). The streamed time is the
same job sent by the real sender (character counting, 5 Hz status polls) over a modelled 115200 baud
wire into the 128-byte RX buffer. Throughput = ideal / streamed (target >= 90 %). For contrast the
same job is sent with send-response (one line at a time), the safe but slow method.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from egg.contracts import vectorjob  # noqa: E402
from machines import gcode, ordering, presets, program, session  # noqa: E402
from machines.grbl_sim import GrblSim, ideal_time  # noqa: E402
from machines.sim_link import SimSerial, SimServer  # noqa: E402
from machines.stream import SYNC_LINE, StreamOptions  # noqa: E402
from machines.timing import estimate_seconds, program_time  # noqa: E402


def lamella_job(n=12, holes=8, rng=None):
    """Outlines of n lamellas 360 x 14 mm with round holes (24-gons) and engraved labels."""
    rng = rng or np.random.default_rng(0)
    cut, hole, eng = [], [], []
    for k in range(n):
        y = 10 + 30 * k
        cut.append([[10, y], [370, y], [370, y + 14], [10, y + 14], [10, y]])
        for j in range(holes):
            a = np.linspace(0, 2 * np.pi, 25)
            c = (30 + 42 * j, y + 7)
            pts = np.c_[c[0] + 2 * np.cos(a), c[1] + 2 * np.sin(a)]
            pts[-1] = pts[0]
            hole.append(pts.tolist())
        for j in range(6):  # label strokes: short polylines
            x0 = 15 + 2.5 * j
            eng.append((np.c_[x0 + rng.uniform(0, 2, 6), y + 3 + np.linspace(0, 8, 6)]).tolist())
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": "lamellas", "bed": [400, 400],
            "material": "poplar-plywood-3mm",
            "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": eng},
                       {"name": "HOLES", "process": "cut", "paths": hole},
                       {"name": "CUT", "process": "cut", "paths": cut}]}


def big_segment_job(n=30, holes=20, rng=None):
    """A full 1000 x 500 mm segment: 30 lamellas 970 x 12 mm with 20 holes each and labels (~32k lines)."""
    rng = rng or np.random.default_rng(0)
    cut, hole, eng = [], [], []
    for k in range(n):
        y = 10 + 16 * k
        cut.append([[10, y], [980, y], [980, y + 12], [10, y + 12], [10, y]])
        for j in range(holes):
            a = np.linspace(0, 2 * np.pi, 25)
            pts = np.c_[30 + 47 * j + 2 * np.cos(a), y + 6 + 2 * np.sin(a)]
            pts[-1] = pts[0]
            hole.append(pts.tolist())
        for j in range(8):
            eng.append((np.c_[15 + 2.5 * j + rng.uniform(0, 2, 6), y + 2 + np.linspace(0, 8, 6)]).tolist())
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": "segment", "bed": [1000, 500],
            "material": "poplar-plywood-3mm",
            "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": eng},
                       {"name": "HOLES", "process": "cut", "paths": hole},
                       {"name": "CUT", "process": "cut", "paths": cut}]}


def fine_engrave_job(n=40):
    """Dense engraving of short segments (0.1-0.2 mm) at F6000: the hard case for a sender."""
    paths = []
    for k in range(n):
        t = np.linspace(0, 4 * np.pi, 400)
        r = 4 + 0.5 * t
        paths.append(np.c_[40 + 9 * (k % 8) * 4 + r * np.cos(t) * 0.5, 40 + 40 * (k // 8) + r * np.sin(t) * 0.5].tolist())
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": "fine", "bed": [400, 400], "material": "poplar-plywood-3mm",
            "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": paths}]}


LATENCY_S = 0.004  # reply latency of the USB-serial adapter (1-16 ms in practice)


def send_response_time(prog) -> float:
    sim = GrblSim()
    link = session.connect(SimSerial(sim, reply_latency_s=LATENCY_S))
    t0 = sim.t
    for line in [l.text for l in prog.lines] + [SYNC_LINE]:
        link.command(line, timeout=600)
    return sim.t - t0


def bench(doc, engrave_speed=None):
    import dataclasses

    job = vectorjob.from_dict(doc)
    mat = presets.material(job.material)
    if engrave_speed:  # a faster engraving preset: the sender has to keep up with short blocks
        procs = dict(mat.processes)
        procs["engrave"] = dataclasses.replace(procs["engrave"], speed_mm_min=engrave_speed)
        mat = dataclasses.replace(mat, processes=procs)
    t0 = time.perf_counter()
    text = gcode.generate(job, mat, presets.machine("grbl-laser"))
    t_gen = time.perf_counter() - t0
    prog = program.parse(text)
    ideal, _ = ideal_time([l.text for l in prog.lines] + [SYNC_LINE])
    sim = GrblSim()
    link = session.connect(SimSerial(sim, baud=115200, reply_latency_s=LATENCY_S))
    t0 = time.perf_counter()
    res, _ = session.stream(link, prog, StreamOptions(), with_estimate=False)
    wall = time.perf_counter() - t0
    assert res.status == "done" and sim.dropped == 0
    sr = send_response_time(prog)
    model, _ = program_time(prog)
    travel_given = ordering.travel_length([p for l in job.layers for p in l.paths])
    travel_ordered = sum(np.hypot(*(np.subtract(m.end[:2], m.start[:2]))) for m in sim.toolpath if not m.beam)
    print(f"{job.name:>9}: {len(prog.lines):6d} lines  gcode {t_gen * 1000:7.1f} ms  ideal {ideal:8.1f} s  "
          f"streamed {res.elapsed_s:8.1f} s  throughput {100 * ideal / res.elapsed_s:6.2f} %  "
          f"send-response {100 * ideal / sr:6.2f} %  dropped {sim.dropped}  max RX {sim.max_rx} B  "
          f"sim wall {wall:5.2f} s  travel {travel_given:7.0f} -> {travel_ordered:7.0f} mm (incl. passes)  "
          f"timing model {model:8.1f} s ({100 * (model / res.elapsed_s - 1):+.2f} % of streamed)")
    return ideal / res.elapsed_s


def bench_socket(doc, scale=50.0):
    job = vectorjob.from_dict(doc)
    text = gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"))
    prog = program.parse(text)
    ideal, _ = ideal_time([l.text for l in prog.lines] + [SYNC_LINE])
    sim = GrblSim()
    with SimServer(sim, time_scale=scale) as server:
        link = session.connect(server.url, wake_s=0.3)
        t0 = time.monotonic()
        res, _ = session.stream(link, prog, StreamOptions(), with_estimate=False)
        wall = time.monotonic() - t0
        link.close()
    with server.lock:
        ok = [l for l in sim.received if not l.startswith("$")] == [l.text for l in prog.lines] + [SYNC_LINE]
    print(f"   socket: {job.name}, x{scale:g} real time: {res.status}, {len(prog.lines)} lines in order: {ok}, "
          f"dropped {sim.dropped}, throughput {100 * ideal / (wall * scale):.1f} % (wall {wall:.1f} s, "
          f"includes the host's scheduling at x{scale:g})")


def bench_timing(doc, repeat=3):
    """fab's estimate (machines.timing.estimate_seconds) on a full segment: wall time of the block-by-block
    planner model against the event-by-event simulator (the same model), and their agreement."""
    job = vectorjob.from_dict(doc)
    machine = presets.machine_for_bed(job.bed_mm)
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        est = estimate_seconds(job, machine)
        walls.append(time.perf_counter() - t0)
    prog = program.parse(gcode.generate(job, presets.material(job.material), machine))
    t0 = time.perf_counter()
    ref, _ = ideal_time([l.text for l in prog.lines] + [SYNC_LINE], settings=machine.grbl_settings())
    t_ref = time.perf_counter() - t0
    t0 = time.perf_counter()
    model, _ = program_time(prog, machine.grbl_settings())
    t_model = time.perf_counter() - t0
    print(f"   timing: {job.name} {job.bed_mm[0]:g} x {job.bed_mm[1]:g} mm, {len(prog.lines)} lines, {est / 60:.1f} min: "
          f"estimate_seconds {min(walls):.2f} s wall (G-code + parse + model; model alone {t_model:.2f} s), "
          f"event-by-event simulator {t_ref:.2f} s; difference {abs(est - ref) / ref:.1e}")


if __name__ == "__main__":
    print("egg machine benchmark: streaming throughput on the GRBL 1.1 simulator (128 B RX, 15-block planner, 115200 baud)")
    print(f"(replies reach the host {LATENCY_S * 1000:g} ms after the controller sends them)")
    worst = min(bench(lamella_job()), bench(fine_engrave_job(), engrave_speed=6000.0))
    bench_socket(lamella_job(n=2, holes=3), scale=50.0)
    bench_timing(big_segment_job())
    print(f"worst throughput {100 * worst:.2f} % (target >= 90 %)")
