"""`egg machine` commands as library calls (machines.commands) and the stream journal contract."""

import json

import pytest
from machines_testjobs import fab_job, vector_job

import machines
from egg.contracts import fabjob, journal, vectorjob
from egg.errors import EggValueError
from machines import program
from machines.timing import estimate_seconds


@pytest.fixture()
def job(tmp_path):
    return fab_job(tmp_path / "proj" / "fab", n_segments=2, n_parts=1, sticker_sheet=True)


def test_run_gcode_is_the_command_and_its_times_are_fabs_estimates(job, tmp_path):
    out = tmp_path / "g"
    doc = machines.run_gcode(job, out, machine="grbl-laser")
    keys = [f["segment"] for f in doc["files"]]
    assert keys == ["panel-0-segment-00", "panel-0-segment-01", "sheet-0-segment-00"]
    segs = fabjob.read(job).segments
    for f, seg in zip(doc["files"], segs):
        prog = program.read(f["path"])
        assert len(prog.lines) == f["lines"]
        # the time fab plans with (estimate_seconds on the vector job) is the G-code's planner time
        est = estimate_seconds(vectorjob.read(seg.vector), machines.presets.machine("grbl-laser"))
        assert f["planner_time_s"] == pytest.approx(est, abs=1e-3)
    # one segment to standard output: the G-code and nothing else
    one = machines.run_gcode(job, "-", segment="0:1")
    assert one["files"][0]["segment"] == "panel-0-segment-01"
    with pytest.raises(EggValueError, match="has 3 segments"):
        machines.run_gcode(job, tmp_path / "one.gcode")


def test_run_gcode_to_stdout(job, capsys):
    machines.run_gcode(job, "-", segment="sheet-0:0")
    text = capsys.readouterr().out
    assert text.startswith("; egg machine gcode") and text.rstrip().endswith("; end")


def test_run_simulate_and_run_spool(job, tmp_path):
    rep = machines.run_simulate(job)  # the first segment by default
    assert rep["status"] == "done" and rep["dropped_bytes"] == 0
    assert (tmp_path / "proj" / "machine" / "panel-0-segment-00.gcode").is_file()
    doc = machines.run_spool(job, tmp_path / "queue")
    assert doc["ok"] and doc["placed"] == ["000-panel-0-segment-00", "001-panel-0-segment-01", "002-sheet-0-segment-00"]
    ticket = json.loads((tmp_path / "proj" / "machine" / "trotec" / "panel-0-segment-00" / "ticket.json").read_text())
    cut = next(c for c in ticket["colours"] if c["layer"] == "CUT")
    proc = machines.presets.material("poplar-plywood-3mm").process("cut")
    assert (cut["air"], cut["focus_mm"], cut["passes"], cut["speed_mm_min"]) == (proc.air, proc.focus_mm, proc.passes,
                                                                                proc.speed_mm_min)


def test_process_table_has_air_and_focus_and_checks_them(tmp_path):
    for mat in machines.presets.materials().values():
        for proc in mat.processes.values():
            assert isinstance(proc.air, bool) and 0 <= proc.focus_mm <= mat.thickness_mm
    bad = tmp_path / "p.toml"
    bad.write_text('[m]\nname = "m"\nthickness_mm = 3.0\n[m.cut]\npower_pct = 50.0\nspeed_mm_min = 100.0\nair = "yes"\n')
    with pytest.raises(EggValueError, match="air true or false"):
        machines.presets.materials(str(bad))


def test_journal_contract_roundtrip_and_audit(tmp_path):
    rec = journal.JournalRecord(program="a.gcode", sha256="ab" * 32, lines=10, state="lost", resume_index=4,
                                last_executed_line=7)
    path = journal.write(tmp_path / "a.gcode.journal.json", rec)
    back = journal.read(path, sha256="ab" * 32)
    assert back.updated and back == journal.JournalRecord(**{**rec.__dict__, "updated": back.updated})
    assert json.loads(path.read_text())["schema"] == journal.SCHEMA
    with pytest.raises(EggValueError, match="different version"):
        journal.read(path, sha256="cd" * 32)
    doc = json.loads(path.read_text())
    doc.update(lines="ten", state="sleeping", last_acked_line=1.5)
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError, match="3 problems: lines is 'ten', not an integer id; last_acked_line is 1.5") as exc:
        journal.read(path)
    assert "\n" not in str(exc.value) and "state is 'sleeping'" in str(exc.value)
    doc.update(lines=10, state="lost", last_acked_line=3, resume_index=99)
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError, match="resume_index 99 lies outside 0..10"):
        journal.read(path)


def test_vector_job_input_keeps_its_gcode_beside_it(tmp_path):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    with pytest.raises(EggValueError, match="--segment applies to fab/job.json"):
        machines.run_gcode(vj, tmp_path / "o.gcode", segment="0")
    doc = machines.run_gcode(vj, tmp_path / "o.gcode")
    assert doc["files"][0]["path"] == str(tmp_path / "o.gcode")
