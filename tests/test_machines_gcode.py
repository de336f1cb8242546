"""G-code generation and path ordering (machines.gcode, machines.ordering, machines.presets)."""

import numpy as np
import pytest
from machines_testjobs import circle, vector_job

from egg.contracts import fabjob, vectorjob
from egg.errors import EggValueError
from machines import gcode, jobs, ordering, presets, program
from machines.grbl_sim import GrblSim


def _gen(doc=None, **opts):
    job = vectorjob.from_dict(doc or vector_job())
    return job, gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"), gcode.GcodeOptions(**opts))


def test_presets_have_the_papers_materials():
    ply = presets.material("poplar-plywood-3mm")
    assert set(ply.processes) >= {"cut", "engrave", "mark"}
    assert "cut" in presets.material("ptfe-foil").processes
    assert presets.material("ptfe-foil").warning  # PTFE fumes
    with pytest.raises(EggValueError, match="choose one of"):
        presets.material("balsa")


def test_header_footer_and_modal_words():
    _, text = _gen()
    prog = program.parse(text)
    texts = [l.text for l in prog.lines]
    assert texts[0] == "G21G90G94" and texts[1] == "M5" and texts[2] == "M4S0"
    first_motion = next(i for i, l in enumerate(prog.lines) if l.motion)
    assert first_motion > 2
    assert texts[-3:-1] == ["M5", "M9"] and texts[-1].startswith("G0") and texts[-1].endswith("S0")
    assert "M8" in texts and texts.index("M8") > first_motion  # air assist on for the cut layers only
    header = "\n".join(t for t in text.splitlines() if t.startswith(";"))
    assert "$30=1000" in header and "$32=1" in header


def test_s_only_on_motion_lines_and_never_on_travels():
    _, text = _gen()
    for l in program.parse(text).lines:
        ws = program.words(l.text)
        letters = [k for k, _ in ws]
        if "S" in letters:
            assert l.motion or "M" in letters, l.text  # never a bare S line (it would stall the planner)
        if any(k == "G" and v == 0 for k, v in ws):
            assert ("S", 0.0) in ws and "F" not in letters  # every travel switches the beam off itself


def test_feed_power_and_passes_follow_the_preset():
    job, text = _gen()
    prog = program.parse(text)
    mat, mach = presets.material(job.material), presets.machine("grbl-laser")
    # executed on the simulator: beam-on length per power level equals (path length x passes)
    sim = GrblSim(rx_size=1 << 20)
    sim.feed((text).encode())
    sim.run_until_idle()
    for layer in job.layers:
        proc = mat.process(layer.process)
        expect = proc.passes * sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in layer.paths)
        got = sum(np.hypot(m.end[0] - m.start[0], m.end[1] - m.start[1]) for m in sim.toolpath
                  if m.beam and abs(m.s - proc.s_value(mach.s_max)) < 1e-6 and
                  abs(m.feed_mm_min - min(proc.speed_mm_min, mach.max_feed_mm_min)) < 1e-6)
        if layer.process == "cut":  # HOLES and CUT share parameters
            expect = proc.passes * sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
                                       for l in job.layers if l.process == "cut" for p in l.paths)
        assert got == pytest.approx(expect, rel=1e-6)
    assert all(not m.beam for m in sim.toolpath if m.feed_mm_min == pytest.approx(mach.max_feed_mm_min))  # rapids off
    assert max(l.modal.s for l in prog.lines) == pytest.approx(mach.s_max)


def test_holes_before_outlines_even_if_listed_after():
    doc = vector_job()
    doc["layers"] = [doc["layers"][3], doc["layers"][2]]  # CUT listed before HOLES
    job, text = _gen(doc)
    prog = program.parse(text)
    outline_pts = {tuple(p) for path in job.layers[0].paths for p in path.tolist()}
    hole_pts = {tuple(np.round(p, 3)) for path in job.layers[1].paths for p in path.tolist()}
    ends = [tuple(np.round(l.end[:2], 3)) for l in prog.lines if l.beam]
    last_hole = max(i for i, e in enumerate(ends) if e in hole_pts)
    first_outline = min(i for i, e in enumerate(ends) if e in outline_pts)
    assert last_hole < first_outline


def test_m3_option_and_bed_check():
    _, text = _gen(laser="M3")
    assert "M3 S0" in text and "M4" not in text.replace("laser=M3", "")
    doc = vector_job()
    doc["layers"][3]["paths"].append([[0, 0], [500, 0]])
    with pytest.raises(EggValueError, match="outside"):
        _gen(doc)


def test_ordering_on_a_line_is_optimal():
    rng = np.random.default_rng(1)
    segs = [np.array([[k, 0.0], [k + 0.5, 0.0]]) for k in range(1, 30)]
    shuffled = [segs[i][::-1] if rng.random() < 0.5 else segs[i] for i in rng.permutation(len(segs))]
    out = ordering.order_paths(shuffled, start=(0.0, 0.0))
    # closed form: walk from the origin to x=1, then 0.5 mm gaps between consecutive segments
    assert ordering.travel_length(out) == pytest.approx(1.0 + 0.5 * (len(segs) - 1))
    assert sorted(map(lambda p: tuple(sorted(map(tuple, p.tolist()))), out)) == \
        sorted(map(lambda p: tuple(sorted(map(tuple, p.tolist()))), segs))


def test_ordering_never_worse_and_closed_paths_rotated():
    rng = np.random.default_rng(2)
    paths = [np.array(circle(*rng.uniform(10, 300, 2), 3.0, 8)) for _ in range(40)]
    paths += [rng.uniform(0, 300, (3, 2)) for _ in range(20)]
    out = ordering.order_paths(paths, start=(0.0, 0.0))
    assert ordering.travel_length(out) <= ordering.travel_length(paths)
    assert len(out) == len(paths)
    for p in out:
        if vectorjob.is_closed(p):
            assert np.allclose(p[0], p[-1])
    # a closed path is entered at its vertex nearest to the previous exit
    a = np.array(circle(100, 100, 10, 8))
    only = ordering.order_paths([a], start=(100.0, 80.0))[0]
    assert np.allclose(only[0], [100, 90], atol=1e-9)


def test_presets_cover_the_ids_fab_writes_and_beds_pick_a_machine():
    for pid in ("poplar-plywood-3mm", "birch-plywood-3mm", "limewood-1mm", "ptfe-foil-0.1mm"):
        assert "cut" in presets.material(pid).processes
    assert presets.machine_for_bed((400, 400)).id == "grbl-laser"
    assert presets.machine_for_bed((1000, 500)).id == "grbl-laser-1000x500"
    assert presets.machine_for_bed((1000, 500), "trotec").id == "trotec-speedy-500"
    with pytest.raises(EggValueError, match="no grbl machine profile"):
        presets.machine_for_bed((3000, 2000))


def test_fab_segments_panels_then_sticker_sheets(tmp_path):
    from machines_testjobs import fab_job

    job = fab_job(tmp_path, n_segments=2, n_parts=1, sticker_sheet=True)
    segs = fabjob.read(job).segments
    assert [(s.sheet, s.panel, s.index) for s in segs] == [("panel", "0", 0), ("panel", "0", 1), ("sheet", "0", 0)]
    assert [s.key for s in jobs.select_segments(segs, "sheet-0:0")] == ["sheet-0-segment-00"]
    assert jobs.select_segments(segs, "0:1")[0].push_mm == 350.0
    assert jobs.select_segments(segs, "2") == [segs[2]]
    assert vectorjob.read(segs[1].vector).align_marks_mm == ((5.0, 5.0), (300.0, 5.0))
    with pytest.raises(EggValueError, match="known: 0:0, 0:1, sheet-0:0"):
        jobs.select_segments(segs, "7:7")
    with pytest.raises(EggValueError, match="no segment '-1'"):
        jobs.select_segments(segs, "-1")
