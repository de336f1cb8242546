"""fab's laser time comes from the one process table and the planner model of `egg machine
simulate` (issue 10): per segment within 5% of the simulated GRBL job."""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import pytest
from fab_designs import cylinder

import fab
from egg.cli import main


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("timing")
    path = cylinder(tmp, n_members=3, width=0.7, radius=1.0)
    doc = fab.run_fab(path, tmp / "fab", bed=(0.4, 0.4), panel=(1.0, 0.4))
    return tmp / "fab", doc


def test_fab_segment_time_agrees_with_egg_machine_simulate_issue_10(job, tmp_path):
    out, doc = job
    segs = [s for p in doc.panels for s in p.segments][:2] + [doc.sticker_sheets[0].segments[0]]
    assert len(segs) == 3  # two panel segments (pass-through) and one foil sheet
    for seg in segs:
        report = tmp_path / f"{seg.vector.replace('/', '-')}.report.json"
        assert main(["machine", "simulate", str(out / seg.vector), "--report", str(report)]) == 0
        simulated = json.loads(report.read_text())["job_time_s"]
        assert seg.laser_time_min * 60 == pytest.approx(simulated, rel=0.05), seg.vector
    s = doc.summary
    panel_total = sum(seg.laser_time_min for p in doc.panels for seg in p.segments)
    assert s["laser_time_min"] == pytest.approx(panel_total, abs=1e-2)
    assert s["sticker_laser_time_min"] == pytest.approx(
        sum(seg.laser_time_min for sh in doc.sticker_sheets for seg in sh.segments), abs=1e-2)


def test_fab_time_scales_with_the_process_table_passes_and_speed(job):
    """A closed form: the cut layers take at least passes x length / speed of the table."""
    from egg.contracts import vectorjob
    from machines import presets

    out, doc = job
    seg = doc.panels[0].segments[0]
    vj = vectorjob.read(out / seg.vector)
    proc = presets.material(vj.material).process("cut")
    cut_mm = seg.path_length_mm.get("CUT", 0) + seg.path_length_mm.get("HOLES", 0)
    lower = proc.passes * cut_mm / proc.speed_mm_min  # minutes, at full speed, no travel
    assert lower > 0 and seg.laser_time_min >= lower * 0.999
    assert seg.laser_time_min < 3 * lower + 5  # travel, engraving and acceleration do not dominate


def test_fab_processes_come_from_the_one_table_issue_10():
    from machines import presets

    panels = tomllib.loads(resources.files("fab").joinpath("data/panels.toml").read_text())
    foil = tomllib.loads(resources.files("fab").joinpath("data/foil.toml").read_text())
    for table in (panels, foil):
        for key, preset in table.items():
            assert not [k for k in preset if "speed" in k], key  # no second source of speeds
            material = presets.material(preset["process"])  # the process id exists in processes.toml
            for process in ("cut", "engrave", "mark"):
                assert material.process(process).speed_mm_min > 0
