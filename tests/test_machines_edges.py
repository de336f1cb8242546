"""Issue 11 for machines/: names never become paths, the machine stage's files live outside fab's
folder, special files are written into, honest exit codes, exclusive ports, G-code that is safe
in any sender, units on every numeric flag."""

import json
import os
import shutil
import stat

import pytest
from machines_testjobs import fab_job, vector_job

from egg.cli import main
from egg.contracts import vectorjob
from machines import gcode, presets, program, session
from machines.grbl_sim import Fault, GrblSim
from machines.sim_link import SimSerial, SimServer
from machines.stream import StreamOptions


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def test_vector_job_name_is_never_a_path_issue11(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    deep.mkdir(parents=True)
    doc = vector_job(name="../../../x\nM3 S1000", bed=(1000.0, 500.0))
    (deep / "seg.json").write_text(json.dumps(doc))
    assert main(["machine", "spool", str(deep / "seg.json"), "--queue", str(tmp_path / "q"), "--yes"]) == 0
    outside = [f for f in _files(tmp_path) if not f.startswith(("a/b/c/", "q/"))]
    assert outside == [], outside  # before: x.svg and x.pdf three folders up
    svg = [f for f in _files(deep) if f.endswith(".svg")]
    assert svg == ["machine/trotec/seg/x_M3_S1000.svg"]
    # the G-code names the job in a comment that cannot end and start a G-code line
    assert main(["machine", "gcode", str(deep / "seg.json"), "--out", str(deep / "seg.gcode")]) == 0
    lines = (deep / "seg.gcode").read_text().splitlines()
    assert not any(line.startswith("M3") for line in lines) and lines[0].startswith("; egg machine gcode")


def test_panel_index_is_never_a_path_issue11(tmp_path, capsys):
    job = fab_job(tmp_path / "fab", n_segments=1, n_parts=1)
    doc = json.loads(job.read_text())
    doc["panels"][0]["index"] = "/../../../../x"
    job.write_text(json.dumps(doc))
    # the fab job contract refuses an index that is not an integer, before anything is written
    assert main(["machine", "gcode", str(job), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "panels[0].index is '/../../../../x', not an integer id" in err[0]
    assert not [f for f in _files(tmp_path) if not f.startswith("fab/")]


@pytest.mark.parametrize("vector", ["../outside.json", "/etc/passwd"])
def test_vector_paths_stay_inside_the_job_folder_issue11(tmp_path, capsys, vector):
    job = fab_job(tmp_path / "fab", n_segments=1, n_parts=1)
    (tmp_path / "outside.json").write_text(json.dumps(vector_job()))
    doc = json.loads(job.read_text())
    doc["panels"][0]["segments"][0]["vector"] = vector
    job.write_text(json.dumps(doc))
    assert main(["machine", "gcode", str(job), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "points outside the job's folder" in err[0]
    assert not (tmp_path / "out").exists()


def test_resume_works_after_egg_fab_ran_again_issue11(tmp_path, capsys):
    """The journal lives in machine/ beside the fab folder: replacing the fab folder keeps it."""
    job = fab_job(tmp_path / "proj" / "fab", n_segments=1, n_parts=2)
    sim = GrblSim(faults=[Fault("disconnect", time_s=150.0)], settings={22: 1})  # about half way through
    with SimServer(sim, time_scale=100.0) as server:
        assert main(["machine", "stream", str(job), "--port", server.url, "--wake", "0.2", "--home"]) == 1
    jpath = tmp_path / "proj" / "machine" / "panel-0-segment-00.gcode.journal.json"
    first = json.loads(jpath.read_text())
    assert first["state"] == "lost" and first["resume_index"] > 0
    shutil.rmtree(tmp_path / "proj" / "fab")  # `egg fab` again: its folder is written anew
    job = fab_job(tmp_path / "proj" / "fab", n_segments=1, n_parts=2)
    sim2 = GrblSim(settings={22: 1})
    with SimServer(sim2, time_scale=300.0) as server:
        assert main(["machine", "stream", str(job), "--port", server.url, "--wake", "0.2", "--resume", "--home"]) == 0
    assert json.loads(jpath.read_text())["state"] == "done"
    with server.lock:
        got = [line for line in sim2.received if not line.startswith("$")]
    prog = program.read(tmp_path / "proj" / "machine" / "panel-0-segment-00.gcode")
    assert len(got) < len(prog.lines)  # resumed from the boundary, not from the start
    assert not list((tmp_path / "proj" / "fab").rglob("*.gcode*"))  # nothing of ours inside fab's folder


def test_output_folder_with_user_files_is_refused_issue11(tmp_path, capsys):
    job = fab_job(tmp_path / "fab", n_segments=1, n_parts=1)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["machine", "gcode", str(job), "--out", str(out)]) == 2
    assert "did not write" in capsys.readouterr().err
    assert main(["machine", "gcode", str(job), "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine" and (out / "panel-0-segment-00.gcode").is_file()


def test_simulate_report_into_dev_null_issue11(tmp_path):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    assert main(["machine", "simulate", str(vj), "--report", "/dev/null"]) == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    fifo = tmp_path / "report.fifo"
    os.mkfifo(fifo)
    import threading

    got = {}
    reader = threading.Thread(target=lambda: got.update(text=fifo.read_text()))
    reader.start()
    assert main(["machine", "simulate", str(vj), "--report", str(fifo)]) == 0
    reader.join(timeout=30)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and json.loads(got["text"])["status"] == "done"


def test_stream_exit_codes_and_closed_stdin_issue11(tmp_path, capsys, monkeypatch):
    job = fab_job(tmp_path / "fab", n_segments=2, n_parts=1)

    def closed(prompt=""):
        raise EOFError

    monkeypatch.setattr("builtins.input", closed)
    with SimServer(GrblSim(), time_scale=300.0) as server:
        assert main(["machine", "stream", str(job), "--port", server.url, "--wake", "0.2"]) == 2
    got = capsys.readouterr()
    err = got.err.strip().splitlines()
    assert "standard input is closed" in err[-1] and "--yes" in err[-1] and "Traceback" not in "".join(err)
    assert "stopped before panel-0-segment-01" in err[-1] and "lines streamed" in got.out  # segment 0 ran and says so
    assert main(["machine", "spool", str(job), "--queue", str(tmp_path / "q")]) == 2
    assert "1 of 2 placed" in capsys.readouterr().err
    with SimServer(GrblSim(faults=[Fault("error", line=30, code=22)]), time_scale=300.0) as server:
        assert main(["machine", "stream", str(job), "--port", server.url, "--wake", "0.2", "--yes"]) == 1
    assert "error:22" in capsys.readouterr().out


def test_serial_port_is_opened_exclusively_issue11():
    pty = pytest.importorskip("pty")
    from egg.errors import EggValueError
    from machines.link import open_port

    master, slave = pty.openpty()
    try:
        first = open_port(os.ttyname(slave))
        with pytest.raises(EggValueError, match="in use by another program"):
            open_port(os.ttyname(slave))
        first.close()
        open_port(os.ttyname(slave)).close()  # free again once the first sender let go
    finally:
        os.close(master)
        os.close(slave)


def _travels_with_beam(prog):
    """G0 lines that would fire on a controller without laser mode: spindle on and S > 0."""
    return [line.text for line in prog.lines if line.motion and line.modal.motion == 0
            and line.modal.spindle in ("M3", "M4") and line.modal.s > 0]


@pytest.mark.parametrize("laser", ["M4", "M3"])
def test_gcode_is_safe_in_any_sender_issue11(laser):
    job = vectorjob.from_dict(vector_job(n_parts=3))
    text = gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"), gcode.GcodeOptions(laser=laser))
    prog = program.parse(text)
    assert prog.boundaries and _travels_with_beam(prog) == []
    # the file as it was before (no S0 on travels): every travel but the first relied on $32=1
    old = program.parse(text.replace(" S0\n", "\n").replace(f"{laser}\n", f"{laser} S0\n"))
    assert len(_travels_with_beam(old)) >= len(prog.boundaries) - 2

    def beam_travel(p):
        sim = GrblSim(settings={32: 0})  # a controller without laser mode
        res, _ = session.stream(session.connect(SimSerial(sim)), p, StreamOptions(), check_settings=False,
                                with_estimate=False)
        assert res.status == "done"
        cuts = {(line.start[:2], line.end[:2]) for line in p.lines if line.motion and line.modal.motion == 1}
        return [m for m in sim.toolpath if m.beam and (m.start[:2], m.end[:2]) not in cuts]

    assert beam_travel(prog) == []
    assert len(beam_travel(old)) > 0  # the simulator does see the difference


@pytest.mark.parametrize("flags, message", [
    (["--s-max", "-5"], "s-max '-5' must be more than 0"),
    (["--s-max", "5mm"], "takes no unit"),
    (["--feed", "0"], "feed '0' must be more than 0"),
    (["--feed", "3m/h"], "write mm/min or mm/s"),
    (["--wake", "soon"], "cannot read 'soon'"),
    (["--baud", "0"], "baud 0 is out of range"),
])
def test_numeric_flags_are_checked_issue11(tmp_path, capsys, flags, message):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    with pytest.raises(SystemExit) as exc:
        main(["machine", "frame", str(vj), "--port", "loop://"] + flags)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_feed_units():
    from machines.cli import feed_arg

    parse = feed_arg()
    assert parse("3000") == 3000.0 and parse("3000mm/min") == 3000.0
    assert parse("50mm/s") == pytest.approx(3000.0) and parse("0.05m/s") == pytest.approx(3000.0)


def test_resume_a_job_of_several_segments(tmp_path):
    """--resume on a fab job: the finished segment is skipped, the interrupted one resumes from its
    journal (the library call, on the simulator in simulated time)."""
    import machines

    job = fab_job(tmp_path / "fab", n_segments=2, n_parts=2)
    first = machines.run_stream(job, SimSerial(GrblSim(faults=[Fault("disconnect", line=367)], settings={22: 1})),
                                home=True)  # lost in segment 1
    assert not first["ok"] and [seg["status"] for seg in first["segments"]] == ["done", "lost"]
    folder = tmp_path / "machine"
    rec = json.loads((folder / "panel-0-segment-01.gcode.journal.json").read_text())
    assert rec["state"] == "lost" and rec["resume_index"] > 0
    asked = []
    sim = GrblSim(settings={22: 1})
    again = machines.run_stream(job, SimSerial(sim), resume=True, home=True,
                                wait=lambda prompt: asked.append(prompt) or True)
    assert again["ok"] and again["segments"][0]["message"] == "panel-0-segment-00: already done (its journal says so), skipped"
    assert asked == []  # nothing ran before segment 1 in this run: no push-through prompt
    got = [line for line in sim.received if not line.startswith("$")]
    seg1 = program.read(folder / "panel-0-segment-01.gcode")
    assert got[-1] == "G4P0" and got[-2] == seg1.lines[-1].text
    assert len(got) == len(seg1.resume_lines(rec["resume_index"])) + 1  # the preamble, the rest of segment 1, G4 P0
    assert len(got) < len(seg1.lines)
    assert json.loads((folder / "panel-0-segment-01.gcode.journal.json").read_text())["state"] == "done"


def test_simulate_gcode_uses_the_machine_its_header_names(tmp_path):
    """A .gcode made for the 1000 x 500 mm profile simulates on that profile (its bed and speeds),
    not on the generic one; a file that names no known machine falls back to grbl-laser."""
    import machines

    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1, bed=(1000.0, 500.0))))
    out = tmp_path / "big.gcode"
    machines.run_gcode(vj, out, machine="grbl-laser-1000x500")
    rep = machines.run_simulate(out)
    assert rep["machine"] == "grbl-laser-1000x500" and rep["status"] == "done"
    other = tmp_path / "other.gcode"
    other.write_text("; egg machine gcode: job x, material y, machine nowhere-9000\nG21G90\nG0X1Y1\n")
    warned = []
    assert machines.run_simulate(other, warn=warned.append)["machine"] == "grbl-laser"
    assert warned and "nowhere-9000" in warned[0]


def test_key_repeats_count_as_held_until_a_repeat_is_missed():
    """Terminals report no key release: the key is up when no repeat came for 1.5 repeat
    intervals (measured from the repeats); another key ends the hold and is kept."""
    from machines.console import REPEAT_S, KeyRepeats

    t = [0.0]
    stream = []

    def next_key(timeout):
        return stream.pop(0) if stream and t[0] >= 0 else None

    keys = KeyRepeats(next_key, "right", lambda: t[0])
    assert keys.held() and keys.release_s == pytest.approx(1.5 * REPEAT_S)
    t[0] = 1.5 * REPEAT_S + 0.001
    assert not keys.held()  # no repeat yet: a tap
    for k in range(6):  # repeats every 30 ms
        t[0] = 1.0 + 0.03 * k
        stream.append("right")
        assert keys.held()
    assert keys.release_s == pytest.approx(0.045)
    t[0] += 0.044
    assert keys.held()
    t[0] += 0.002
    assert not keys.held()  # 46 ms without a repeat: released
    stream.append("up")
    keys.last = t[0]
    assert not keys.held() and keys.pending == "up"
