"""``egg machine simulate``: run a program through the real sender on the GRBL simulator.

The report gives what a technician wants before cutting: the job's time (as streamed, and the
planner-ideal time), cut and travel lengths, the bounding box, whether any byte was dropped or
the beam was left on, and a PNG of the executed toolpath.
"""

from __future__ import annotations

import math

from egg.outputs import write_output_json

from . import session
from .grbl_sim import GrblSim
from .program import Program
from .sim_link import SimSerial
from .stream import StreamOptions
from .timing import program_time


def simulate(program: Program, faults=(), png: str | None = None, report: str | None = None,
             report_buffer: bool = False, title: str = "", settings: dict | None = None, rx_size: int = 128,
             planner_blocks: int = 15, machine: str = "") -> dict:
    """Stream ``program`` into a simulated controller with GRBL ``settings``, an RX buffer of
    ``rx_size`` bytes and ``planner_blocks`` blocks; returns the report dict (times s, lengths mm;
    ``machine`` the profile id the settings came from)."""
    sim = GrblSim(rx_size=rx_size, planner_blocks=planner_blocks, faults=faults, report_buffer=report_buffer or None,
                  settings=settings)
    link = session.connect(SimSerial(sim))
    t_start = sim.t
    res, _ = session.stream(link, program, StreamOptions(), with_estimate=False)
    ideal, _ = program_time(program, settings=sim.settings, planner_blocks=sim.planner_blocks)
    cut = sum(math.dist(m.start[:2], m.end[:2]) for m in sim.toolpath if m.beam)
    travel = sum(math.dist(m.start[:2], m.end[:2]) for m in sim.toolpath if not m.beam)
    pts = [p[:2] for m in sim.toolpath if m.beam for p in (m.start, m.end)]
    bbox = [min(p[0] for p in pts), min(p[1] for p in pts), max(p[0] for p in pts), max(p[1] for p in pts)] if pts else None
    gaps = [b - a for a, b in zip(sim.status_times, sim.status_times[1:])]
    rep = {
        "status": res.status, "message": res.message, "machine": machine, "lines": len(program.lines),
        "job_time_s": round(res.elapsed_s, 3), "planner_ideal_s": round(ideal, 3),
        "throughput": round(ideal / res.elapsed_s, 4) if res.status == "done" and res.elapsed_s > 0 else None,
        "sim_time_s": round(sim.t - t_start, 3),
        "cut_length_mm": round(cut, 2), "travel_length_mm": round(travel, 2), "bbox_mm": bbox,
        "moves": len(sim.toolpath), "dropped_bytes": sim.dropped, "max_rx_bytes": sim.max_rx,
        "fastest_status_poll_hz": round(1.0 / min(gaps), 2) if gaps and min(gaps) > 0 else None,
        "beam_on_at_end": sim.laser_on, "controller_state": sim.state,
        "last_executed_line": res.last_executed_line,
    }
    if png:
        from .render import draw_toolpath

        bed = (sim.settings[130], sim.settings[131])
        draw_toolpath(sim.toolpath, png, bed_mm=bed, title=f"{title}: {rep['job_time_s']:.1f} s, cut {cut / 1000:.2f} m")
        rep["png"] = str(png)
    if report:
        write_output_json(report, {"schema": "egg.machinesim/1", **rep})  # into /dev/null, never over it
    return rep
