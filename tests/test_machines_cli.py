"""The ``egg machine`` command, end to end, including streaming over socket:// to the simulator."""

import json
import threading

import pytest
from machines_testjobs import fab_job, vector_job

from egg.cli import main
from machines import program
from machines.grbl_sim import GrblSim
from machines.sim_link import SimServer
from machines.stream import SYNC_LINE


def test_gcode_per_segment(tmp_path):
    job = fab_job(tmp_path / "fab", n_segments=2, n_parts=1)
    assert main(["machine", "gcode", str(job), "--out", str(tmp_path / "g")]) == 0
    files = sorted(p.name for p in (tmp_path / "g").glob("*.gcode"))
    assert files == ["panel-0-segment-00.gcode", "panel-0-segment-01.gcode"]
    prog = program.read(tmp_path / "g" / files[0])
    assert prog.max_s == 1000 and prog.s_max == 1000


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "egg.vectorjob/1", "units": "in", "bed": [1, 1], "layers": []}))
    assert main(["machine", "gcode", str(bad), "--out", str(tmp_path / "o.gcode")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "units is 'in', must be 'mm'" in err[0] and "no paths" in err[0]
    assert not (tmp_path / "o.gcode").exists()
    assert main(["machine", "simulate", str(tmp_path / "x.gcode"), "--fault", "boom@1"]) == 2


def test_simulate_report_and_png(tmp_path, capsys):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    rc = main(["machine", "simulate", str(vj), "--png", str(tmp_path / "p.png"), "--report", str(tmp_path / "r.json")])
    assert rc == 0
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["status"] == "done" and rep["dropped_bytes"] == 0 and not rep["beam_on_at_end"]
    assert rep["throughput"] >= 0.9 and rep["fastest_status_poll_hz"] <= 5.0
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "machine" / "seg.gcode").is_file()  # the G-code goes to machine/ beside the job
    assert main(["machine", "simulate", str(tmp_path / "machine" / "seg.gcode"), "--fault", "error@20:22"]) == 1


def test_spool_cli(tmp_path):
    job = fab_job(tmp_path / "fab", n_segments=2, n_parts=1)
    assert main(["machine", "spool", str(job), "--queue", str(tmp_path / "q"), "--yes"]) == 0
    assert sorted(p.name for p in (tmp_path / "q").iterdir()) == ["000-panel-0-segment-00", "001-panel-0-segment-01", "spool.json"]


def test_stream_over_socket_end_to_end(tmp_path, capsys):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    assert main(["machine", "gcode", str(vj), "--out", str(tmp_path / "seg.gcode")]) == 0
    prog = program.read(tmp_path / "seg.gcode")
    sim = GrblSim()
    with SimServer(sim, time_scale=200.0) as server:
        result = {}
        t = threading.Thread(target=lambda: result.update(rc=main(
            ["machine", "stream", str(tmp_path / "seg.gcode"), "--port", server.url, "--wake", "0.3"])))
        t.start()
        t.join(timeout=60)
        assert not t.is_alive(), "streaming over socket:// did not finish in 60 s"
        assert main(["machine", "status", "--port", server.url, "--wake", "0.2"]) == 0
    assert result["rc"] == 0
    with server.lock:
        got = [l for l in sim.received if not l.startswith("$")]
        assert got == [l.text for l in prog.lines] + [SYNC_LINE]
        assert sim.dropped == 0 and not sim.laser_on
    out = capsys.readouterr().out
    assert "lines streamed" in out and "RX buffer 128 bytes" in out


def test_status_writes_settings_with_send_response(tmp_path, capsys):
    sim = GrblSim(settings={32: 0})
    with SimServer(sim, time_scale=50.0) as server:
        assert main(["machine", "status", "--port", server.url, "--wake", "0.2"]) == 1  # laser mode off: warned
        assert main(["machine", "status", "--port", server.url, "--wake", "0.2", "--set", "32=1"]) == 0
    with server.lock:
        assert sim.settings[32] == 1 and sim.dropped == 0
    assert "laser mode is off" in capsys.readouterr().out


def test_port_urls(tmp_path):
    from egg.errors import EggValueError
    from machines.link import Link, open_port

    link = Link(open_port("loop://", timeout=0.05))  # pyserial's loopback: what is written comes back
    link.write(b"ok\r\n")
    assert link.read_lines(0.2) == ["ok"]
    with pytest.raises(EggValueError, match="socket://"):
        open_port("nosuchscheme://x")


def test_machines_imports_no_geometry():
    """machines/ knows polylines only: it may use egg's errors, files, outputs, units, progress and the
    contracts of the documents it reads (vector job, fab job, journal), never fab/ or the layout."""
    import ast
    from pathlib import Path

    import machines

    allowed = {"egg.errors", "egg.files", "egg.progress", "egg.outputs", "egg.units", "egg.tolerances", "egg.contracts",
               "egg.contracts.vectorjob", "egg.contracts.fabjob", "egg.contracts.journal", "egg.contracts.document"}
    for path in Path(machines.__file__).parent.glob("*.py"):
        if path.name == "camera.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else []
            for name in names:
                top = name.split(".")[0]
                assert top != "fab", f"{path.name} imports {name}"
                if top == "egg":
                    assert name in allowed or name == "egg.cli", f"{path.name} imports {name}"


def test_stream_refuses_laser_mode_off_unless_set(tmp_path, capsys):
    vj = tmp_path / "seg.json"
    vj.write_text(json.dumps(vector_job(n_parts=1)))
    sim = GrblSim(settings={32: 0})
    with SimServer(sim, time_scale=200.0) as server:
        args = ["machine", "stream", str(vj), "--port", server.url, "--wake", "0.2"]
        assert main(args) == 2
        assert "laser mode is off ($32=0)" in capsys.readouterr().err
        assert main(args + ["--set", "32=1"]) == 0
    with server.lock:
        assert sim.settings[32] == 1 and sim.dropped == 0 and not sim.laser_on


def test_stream_fab_job_waits_for_the_operator_between_segments(tmp_path, monkeypatch):
    job = fab_job(tmp_path / "fab", n_segments=2, n_parts=1)
    prompts = []
    monkeypatch.setattr("builtins.input", lambda prompt="": prompts.append(prompt) or "")
    sim = GrblSim()
    with SimServer(sim, time_scale=300.0) as server:
        assert main(["machine", "stream", str(job), "--port", server.url, "--wake", "0.2"]) == 0
    assert len(prompts) == 1 and "panel-0-segment-01" in prompts[0]
    gdir = tmp_path / "machine"  # beside the fab folder, which `egg fab` owns and replaces
    for key in ("panel-0-segment-00", "panel-0-segment-01"):
        rec = json.loads((gdir / f"{key}.gcode.journal.json").read_text())
        assert rec["state"] == "done"
    # atomic writes leave no temporaries; the folder's manifest lists what egg machine owns there
    assert [p.name for p in gdir.iterdir() if p.name.startswith(".")] == [".egg-manifest.json"]
