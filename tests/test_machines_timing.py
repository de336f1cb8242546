"""The fast planner model (machines.timing, machines.planner.timeline) against the event-by-event
simulator and against a streamed `egg machine simulate` (issue 10: one process table, one model)."""

import math

import numpy as np
import pytest
from machines_testjobs import circle, vector_job

from egg.contracts import vectorjob
from machines import gcode, presets, program
from machines.grbl_sim import ideal_time
from machines.simulate import simulate
from machines.timing import estimate_seconds, program_time


def dense_engraving(n=6):
    """Short segments (0.2-0.5 mm) at engraving speed: the planner's look-ahead matters."""
    paths = []
    for k in range(n):
        t = np.linspace(0, 4 * np.pi, 120)
        r = 3 + 0.5 * t
        paths.append(np.c_[40 + 30 * k + r * np.cos(t), 60 + r * np.sin(t)].tolist())
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": "dense", "bed": [400, 400], "material": "limewood-1mm",
            "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": paths},
                       {"name": "CUT", "process": "cut", "paths": [circle(100, 200, 30, 48)]}]}


def sticker_sheet():
    sq = lambda x, y: [[x, y], [x + 20, y], [x + 20, y + 20], [x, y + 20], [x, y]]  # noqa: E731
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": "sheet", "bed": [1000, 500],
            "material": "ptfe-foil-0.1mm", "layers": [{"name": "CUT", "process": "cut",
                                                       "paths": [sq(20 + 30 * i, 20 + 30 * j) for i in range(8) for j in range(3)]}]}


JOBS = {"lamellas": (vector_job(n_parts=2), "grbl-laser"), "dense": (dense_engraving(), "grbl-laser"),
        "sheet-1000x500": (sticker_sheet(), "grbl-laser-1000x500")}


@pytest.fixture(scope="module", params=sorted(JOBS))
def case(request):
    doc, machine_id = JOBS[request.param]
    job = vectorjob.from_dict(doc)
    machine = presets.machine(machine_id)
    prog = program.parse(gcode.generate(job, presets.material(job.material), machine))
    return job, machine, prog


def test_timeline_equals_the_event_by_event_simulator(case):
    """Same model, computed block by block: the total and every line's completion time agree."""
    _, machine, prog = case
    ref, ref_done = ideal_time([l.text for l in prog.lines], settings=machine.grbl_settings(),
                               planner_blocks=machine.planner_blocks)
    fast, done = program_time(prog, machine.grbl_settings(), machine.planner_blocks)
    assert fast == pytest.approx(ref, rel=1e-9)
    assert np.allclose(done, ref_done, rtol=0, atol=1e-6)


def test_estimate_agrees_with_the_streamed_simulation(case):
    """fab's estimate (estimate_seconds) against the job streamed through the real sender into the
    simulator (115200 baud, 128-byte buffer, 5 Hz polls): within 5 % (issue 10), in fact 1 %."""
    job, machine, prog = case
    est = estimate_seconds(job, machine)
    rep = simulate(prog, settings=machine.grbl_settings())
    assert rep["status"] == "done"
    assert est == pytest.approx(rep["job_time_s"], rel=0.01)
    assert est == pytest.approx(rep["planner_ideal_s"], abs=1e-3)  # the report rounds to ms


def test_timeline_closed_forms():
    a, v = 1000.0, 100.0
    t, _ = program_time(program.parse("G1X100F6000\n"))
    assert t == pytest.approx(100.0 / v + v / a, rel=1e-9)  # trapezoid L/v + v/a
    # a sync (M5 with the spindle on) stops the planner between two collinear moves; a dwell adds
    together, _ = program_time(program.parse("M4S0\nG1X50F6000\nG1X100\n"))
    apart, _ = program_time(program.parse("M4S0\nG1X50F6000\nM5\nG4P1.5\nG1X100\n"))
    assert together == pytest.approx(t, rel=1e-9)
    assert apart == pytest.approx(2 * (50.0 / v + v / a) + 1.5, rel=1e-9)
    # a reversal stops at the corner: two full trapezoids
    back, _ = program_time(program.parse("G1X100F6000\nG1X0\n"))
    assert back == pytest.approx(2 * t, rel=1e-9)
    # 3-4-5 move: rate and acceleration limited per axis (GRBL limit_value_by_axis_maximum)
    diag, _ = program_time(program.parse("G0X30Y40\n"))
    rate, acc = v / 0.8, a / 0.8
    assert diag == pytest.approx(50.0 / rate + rate / acc, rel=1e-9)


def test_air_assist_switch_syncs_like_the_firmware():
    """M8/M9 wait for the planner to empty (gcode.c coolant_sync), in the simulator and the model."""
    text = "G1X50F6000\nM8\nG1X100\n"
    ref, _ = ideal_time(text.split())
    fast, _ = program_time(program.parse(text))
    assert fast == pytest.approx(ref, rel=1e-9)
    assert fast == pytest.approx(2 * (50.0 / 100.0 + 100.0 / 1000.0), rel=1e-9)


def test_estimate_follows_the_process_table():
    """Twice the passes of the cut: the cut part of the time doubles (the one process table)."""
    import dataclasses

    job = vectorjob.from_dict({"schema": "egg.vectorjob/1", "units": "mm", "name": "l", "bed": [400, 400],
                               "material": "poplar-plywood-3mm",
                               "layers": [{"name": "CUT", "process": "cut", "paths": [[[10, 10], [310, 10]]]}]})
    mat = presets.material(job.material)
    one = dataclasses.replace(mat, processes={**mat.processes, "cut": dataclasses.replace(mat.processes["cut"], passes=1)})
    t1, t2 = estimate_seconds(job, material=one), estimate_seconds(job, material=mat)
    v, rapid, a = mat.processes["cut"].speed_mm_min / 60.0, 100.0, 1000.0  # mm/s, mm/s, mm/s^2 (grbl-laser)

    def trapezoid(d, top):
        return d / top + top / a

    # travel to the start, the cut, the park at the origin (the corners' junction speeds save a little)
    assert t1 == pytest.approx(trapezoid(math.hypot(10, 10), rapid) + trapezoid(300, v) + trapezoid(math.hypot(310, 10), rapid),
                               rel=0.005)
    assert t2 - t1 == pytest.approx(trapezoid(300, rapid) + trapezoid(300, v), rel=0.005)  # the travel back, the cut again
