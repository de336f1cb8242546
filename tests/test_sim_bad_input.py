"""Issue 11 for `egg simulate` and `egg scale`: bad input is one line and exit 2 with nothing
written; outputs are written only where the command owns them; exit 1 when the solver did not
converge; the Dask scheduler only over TLS or on this machine."""

import json
import os
import socket
import stat
import sys
import threading

import pytest

from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts import sim as sim_contract
from egg.contracts.design import cylinder_grid
from egg.errors import EggValueError
from egg.sim.cluster import check_address

SMALL = ["--points", "12"]


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    return cylinder_grid(tmp_path_factory.mktemp("cylinder"), n_members=3, points=21)


@pytest.fixture(scope="module")
def design_file(grid, tmp_path_factory):
    return design_contract.write(tmp_path_factory.mktemp("design") / "design.json", grid)


def one_line_error(capsys, argv, *words, code=2):
    """Run ``egg argv``; the exit code is ``code`` and stderr one line naming ``words`` (a flag
    value refused by its argparse type ends the parse with SystemExit(2), the same one line)."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == code, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for w in words:
        assert w in err[0], err[0]
    return err[0]


def broken_design(tmp_path, design_file, edit):
    doc = json.loads(design_file.read_text())
    edit(doc)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(doc))  # NaN is written as the literal NaN, which JSON readers accept
    return path


# -- egg simulate: flags ---------------------------------------------------------------------

@pytest.mark.parametrize("value, words", [
    ("inf", ["--scale", "finite"]), ("nan", ["--scale", "finite"]), ("0", ["--scale", "more than 0"]),
    ("-2", ["--scale", "more than 0"]), ("101", ["--scale", "at most 100"]), ("2mm", ["--scale", "no unit"]),
])
def test_simulate_refuses_scale_factors_that_cannot_be_meant(value, words, design_file, tmp_path, capsys):
    out = tmp_path / "sim.json"
    one_line_error(capsys, ["simulate", design_file, "--scale", value, "--out", out], *words)
    assert not out.exists() and not (tmp_path / "sim-pictures").exists()


@pytest.mark.parametrize("value", ["-0.1", "nan", "inf", "11", "sticky"])
def test_simulate_refuses_bad_friction(value, design_file, tmp_path, capsys):
    out = tmp_path / "sim.json"
    one_line_error(capsys, ["simulate", design_file, "--friction", value, "--out", out], "friction")
    assert not out.exists()


@pytest.mark.parametrize("flag, value, words", [
    ("--points", "3", ["--points", "6..2000"]), ("--points", "5000", ["--points", "6..2000"]),
    ("--points", "many", ["--points", "whole number"]), ("--max-iter", "0", ["--max-iter"]),
])
def test_simulate_refuses_counts_out_of_range(flag, value, words, design_file, tmp_path, capsys):
    out = tmp_path / "sim.json"
    one_line_error(capsys, ["simulate", design_file, flag, value, "--out", out], *words)
    assert not out.exists()


def test_simulate_refuses_a_model_too_large_to_be_meant(tmp_path, capsys):
    big = design_contract.write(tmp_path / "big.json", cylinder_grid(tmp_path, n_members=51, points=5))
    one_line_error(capsys, ["simulate", big, "--points", "2000", "--out", tmp_path / "sim.json"],
                   "limit of 200000", "--points")
    assert not (tmp_path / "sim.json").exists()


# -- egg simulate: broken designs (refused by the design contract) ----------------------------

@pytest.mark.parametrize("edit, words", [
    (lambda d: d["connections"][4].update(members=[1, 99]), ["connection 4 names member 99"]),
    (lambda d: d["members"][2].pop("surface"), ["members[2].surface"]),
    (lambda d: d["members"][1].update(id="1"), ["members[1].id", "not an integer id"]),
    (lambda d: d["members"][0]["surface"][3].__setitem__(1, float("nan")), ["members[0].surface", "NaN"]),
    (lambda d: d["supports"][0].update(normal=[0, 0, 0]), ["supports[0].normal is zero"]),
])
def test_simulate_refuses_broken_designs_in_one_line(edit, words, design_file, tmp_path, capsys):
    path = broken_design(tmp_path, design_file, edit)
    out = tmp_path / "sim.json"
    one_line_error(capsys, ["simulate", path, "--out", out], "regenerate it with `egg layout`", *words)
    assert not out.exists() and not (tmp_path / "sim-pictures").exists()


def test_simulate_refuses_a_design_that_is_a_json_array(tmp_path, capsys):
    path = tmp_path / "design.json"
    path.write_text("[1, 2, 3]")
    one_line_error(capsys, ["simulate", path, "--out", tmp_path / "sim.json"], "not an egg.design/1 document")


def test_simulate_names_a_missing_surface_file(grid, tmp_path, capsys):
    from dataclasses import replace

    moved = replace(grid, surface=replace(grid.surface, path=str(tmp_path / "gone" / "mesh.ply")))
    path = design_contract.write(tmp_path / "sub" / "design.json", moved)
    one_line_error(capsys, ["simulate", path, "--out", tmp_path / "sim.json"], "mesh.ply", "no such surface file")


def test_the_surface_is_found_beside_a_moved_design(grid, tmp_path):
    """A project folder moved as a whole: the recorded absolute path is gone, the mesh lies
    beside design.json."""
    import shutil
    from dataclasses import replace

    from egg.sim import run_simulate

    folder = tmp_path / "moved"
    folder.mkdir()
    shutil.copy(grid.surface.path, folder / "mesh.ply")
    moved = replace(grid, surface=replace(grid.surface, path=str(tmp_path / "old" / "mesh.ply")))
    path = design_contract.write(folder / "design.json", moved)
    assert run_simulate(path, points=12).converged


# -- egg simulate: outputs ---------------------------------------------------------------------

def test_simulate_refuses_an_output_that_is_not_its_own(design_file, tmp_path, capsys):
    notes = tmp_path / "notes.json"
    notes.write_text('{"mine": true}\n')
    one_line_error(capsys, ["simulate", design_file, "--out", notes, "--no-pictures", *SMALL],
                   "not an egg.sim/1 document", "--force")
    assert notes.read_text() == '{"mine": true}\n'
    one_line_error(capsys, ["simulate", design_file, "--out", tmp_path, "--no-pictures"], "is a folder")
    # --force replaces it with sim.json; a re-run replaces its own sim.json without --force
    assert main(["simulate", str(design_file), "--out", str(notes), "--no-pictures", "--force", *SMALL]) == 0
    assert sim_contract.read(notes).converged
    assert main(["simulate", str(design_file), "--out", str(notes), "--no-pictures", *SMALL]) == 0


def test_simulate_pictures_folder_is_owned(design_file, tmp_path, capsys):
    pics = tmp_path / "pics"
    pics.mkdir()
    (pics / "mine.txt").write_text("my notes")
    out = tmp_path / "sim.json"
    one_line_error(capsys, ["simulate", design_file, "--out", out, "--pictures", pics, *SMALL],
                   "did not write", "--force")
    assert not out.exists() and sorted(p.name for p in pics.iterdir()) == ["mine.txt"]
    assert main(["simulate", str(design_file), "--out", str(out), "--pictures", str(pics), "--force", *SMALL]) == 0
    assert (pics / "mine.txt").read_text() == "my notes"
    assert (pics / "deviation.png").is_file() and (pics / "stress.png").is_file()
    manifest = json.loads((pics / ".egg-manifest.json").read_text())
    assert manifest["command"] == "egg simulate" and manifest["files"] == ["deviation.png", "stress.png"]
    assert sim_contract.read(out).pictures == {"deviation": "pics/deviation.png", "stress": "pics/stress.png"}


def test_simulate_into_a_folder_of_its_own_owns_sim_json_too(design_file, tmp_path):
    """The demo's layout: sim.json and its pictures in one folder, all listed in its manifest;
    the design beside it is an input, never touched."""
    from egg.sim import run_simulate

    folder = tmp_path / "sim"
    for _ in range(2):  # a re-run replaces exactly its own files
        run_simulate(design_file, points=12, out=folder / "sim.json", pictures=folder)
    manifest = json.loads((folder / ".egg-manifest.json").read_text())
    assert manifest["files"] == ["deviation.png", "sim.json", "stress.png"]
    assert sim_contract.read(folder / "sim.json").pictures == {"deviation": "deviation.png", "stress": "stress.png"}


def test_simulate_writes_into_dev_null_and_to_stdout(design_file, tmp_path, capsys):
    assert main(["simulate", str(design_file), "--out", os.devnull, *SMALL]) == 0
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    capsys.readouterr()
    assert main(["simulate", str(design_file), "--out", "-", *SMALL]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)  # stdout holds only the document; the summary went to stderr
    assert doc["schema"] == "egg.sim/1" and "pictures" not in doc
    assert "converged after" in captured.err
    assert not any(p.name.endswith("-pictures") for p in tmp_path.iterdir())


def test_simulate_exits_1_when_the_solver_does_not_converge(design_file, tmp_path, capsys):
    out = tmp_path / "sim.json"
    assert main(["simulate", str(design_file), "--max-iter", "1", "--out", str(out), "--no-pictures", *SMALL]) == 1
    sim = sim_contract.read(out)
    assert not sim.converged and "not converged" in sim.status
    assert "NOT converged" in capsys.readouterr().out


# -- egg scale ---------------------------------------------------------------------------------

@pytest.mark.parametrize("factors, words", [
    ("1,inf", ["positive finite", "--factors 1..6"]), ("0..3", ["positive finite"]), ("1,101", ["limit of 100"]),
    ("1..1000000:0.5", ["more than 1000 factors"]), ("a..b", ["cannot read factors"]),
])
def test_scale_refuses_factors_that_cannot_be_meant(factors, words, design_file, tmp_path, capsys):
    one_line_error(capsys, ["scale", design_file, "--factors", factors, "--out", tmp_path / "study"], *words)
    assert not (tmp_path / "study").exists()


def test_scale_refuses_bad_flags(design_file, tmp_path, capsys):
    study = tmp_path / "study"
    one_line_error(capsys, ["scale", design_file, "--friction", "-1", "--out", study], "friction")
    one_line_error(capsys, ["scale", design_file, "--workers", "0", "--out", study], "--workers")
    one_line_error(capsys, ["scale", design_file, "--materials", ",", "--out", study], "no materials")
    one_line_error(capsys, ["scale", design_file, "--materials", "cheese", "--out", study], "unknown material")
    assert not study.exists()


def test_scale_out_folder_is_owned(design_file, tmp_path, capsys):
    study = tmp_path / "study"
    study.mkdir()
    (study / "mine.txt").write_text("keep")
    argv = ["scale", design_file, "--factors", "1", "--materials", "limewood", "--workers", "1", *SMALL,
            "--out", study]
    one_line_error(capsys, argv, "did not write", "--force")
    assert sorted(p.name for p in study.iterdir()) == ["mine.txt"]
    assert main([str(a) for a in argv] + ["--force"]) == 0
    assert (study / "mine.txt").read_text() == "keep"
    files = json.loads((study / ".egg-manifest.json").read_text())["files"]
    assert files == ["materials.png", "nrmse_vs_scale.png", "scaling.csv", "scaling.json"]


def test_scale_exits_1_when_a_case_does_not_converge(design_file, tmp_path, capsys):
    rc = main(["scale", str(design_file), "--factors", "1", "--materials", "limewood", "--workers", "1",
               "--max-iter", "1", *SMALL, "--out", str(tmp_path / "study")])
    assert rc == 1
    assert "did not converge" in capsys.readouterr().out


def test_scheduler_addresses_tls_or_this_machine_only():
    for ok in ("tls://10.0.0.5:8786", "tcp://127.0.0.1:8786", "localhost:8786", "tcp://[::1]:8786",
               "inproc://10.0.0.5/123/1"):
        assert check_address(ok) == ok
    for bad in ("tcp://10.0.0.5:8786", "10.0.0.5:8786", "tcp://scheduler.example:8786"):
        with pytest.raises(EggValueError, match="pickle"):
            check_address(bad)
        assert check_address(bad, allow_insecure=True) == bad
    for junk in ("http://localhost:8786", "tcp://localhost:port", ""):
        with pytest.raises(EggValueError):
            check_address(junk)


def test_scale_refuses_an_insecure_scheduler_and_names_the_risk(design_file, tmp_path, capsys):
    line = one_line_error(capsys, ["scale", design_file, "--scheduler", "tcp://10.0.0.5:8786",
                                   "--out", tmp_path / "study"], "--allow-insecure-scheduler", "pickle")
    assert "tls://" in line
    assert not (tmp_path / "study").exists()
    with pytest.raises(SystemExit):
        main(["scale", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "pickle" in text and "no authentication" in text and "--allow-insecure-scheduler" in text


@pytest.fixture
def not_a_scheduler():
    """A local TCP server that answers like a web server."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.2)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            with conn:
                try:
                    conn.recv(64)
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 3)
                except OSError:
                    pass

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join(2)
    server.close()


def test_scale_on_something_that_is_not_a_scheduler_is_one_line(not_a_scheduler, design_file, tmp_path, capsys):
    pytest.importorskip("distributed")
    one_line_error(capsys, ["scale", design_file, "--scheduler", not_a_scheduler, "--scheduler-timeout", "3",
                            "--out", tmp_path / "study"], "does not answer as a Dask scheduler")
    assert not (tmp_path / "study").exists()


def test_scale_on_tls_without_certificates_says_so(design_file, tmp_path, capsys):
    pytest.importorskip("distributed")
    one_line_error(capsys, ["scale", design_file, "--scheduler", "tls://127.0.0.1:1", "--scheduler-timeout", "1",
                            "--out", tmp_path / "study"], "no TLS certificates", "distributed.comm.tls")
    assert not (tmp_path / "study").exists()


def test_scale_without_dask_names_the_extra(design_file, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    one_line_error(capsys, ["scale", design_file, "--scheduler", "tcp://127.0.0.1:8786",
                            "--out", tmp_path / "study"], "pip install 'egg-toolkit[cluster]'")
    assert not (tmp_path / "study").exists()


# -- library calls on designs made in memory (issue 13): one-line errors, no traceback --------

def _edited(grid, what):
    from dataclasses import replace

    import numpy as np

    ms, cs = list(grid.members), list(grid.connections)
    if what == "missing member":
        return replace(grid, connections=tuple([replace(cs[0], members=(cs[0].members[0], 99))] + cs[1:]))
    if what == "no surface":
        return replace(grid, members=tuple([replace(ms[0], surface=None)] + ms[1:]))
    pts = ms[0].surface.copy()
    pts[2, 1] = np.nan
    return replace(grid, members=tuple([replace(ms[0], surface=pts)] + ms[1:]))


@pytest.mark.parametrize("what, words", [
    ("missing member", "connection 0 names member 99"), ("no surface", "member 0 has no surface polyline"),
    ("nan", "member 0's surface polyline has a NaN"),
])
def test_library_refuses_broken_designs_in_memory(what, words, grid):
    from egg.sim import run_simulate
    from egg.sim.scaling import run_scale

    for call in (lambda d: run_simulate(d, points=12), lambda d: run_scale(d, factors=[1.0], materials=["limewood"])):
        with pytest.raises(EggValueError, match="regenerate it with `egg layout`") as err:
            call(_edited(grid, what))
        assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("kw, words", [
    ({"scale": float("inf")}, "not a positive finite number"), ({"scale": float("nan")}, "not a positive finite"),
    ({"friction": -0.1}, "must be a number from 0 to 10"),
])
def test_library_refuses_bad_settings(kw, words, grid):
    from egg.sim.simulate import simulate

    with pytest.raises(EggValueError, match=words):
        simulate(grid, points=12, **kw)
