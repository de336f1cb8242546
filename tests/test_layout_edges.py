"""Issue 11 at the layout commands: one rule for lengths (a bare number is mm), sanity checks that
catch the common mistakes, outputs that never lose a user's file. Every bad input: exit code 2,
exactly one line on stderr, no traceback, and no file written."""

import json
import os

import numpy as np
import pytest
from test_layout_bad_input import grid, write_obj

from egg.cli import main

CORNERS = ["-0.4,-0.4,0", "0.4,-0.4,0", "0.4,0.4,0", "-0.4,0.4,0"]


@pytest.fixture(scope="module")
def saddle_obj(tmp_path_factory):
    return write_obj(tmp_path_factory.mktemp("mesh") / "s.obj", *grid(41))


@pytest.fixture
def no_layout(monkeypatch):
    """Fail loudly if the long work starts: these inputs must be refused before it."""
    from egg import layout

    def refuse(*args, **kwargs):
        raise AssertionError("the layout started")

    monkeypatch.setattr(layout, "check_patch", refuse)


def files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def refused(capsys, folder, words, *argv):
    """Exit 2, one line on stderr naming ``words``, nothing written into ``folder``."""
    before = files(folder)
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # a usage error found by argparse (one line, exit 2)
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0] and err[0].startswith("egg ")
    for w in words:
        assert w in err[0], err[0]
    assert files(folder) == before
    return err[0]


def test_width_out_of_proportion_to_the_patch(capsys, tmp_path, saddle_obj):
    # issue 11: `--width 10` was 10 m on a 0.85 m patch; with a unit it is still refused when too wide
    refused(capsys, tmp_path, ["--width 200 mm", "20%", "shortest side"], "layout", saddle_obj, "--corners", *CORNERS,
            "--width", "0.2m", "--out", tmp_path / "d.json")


def test_thickness_above_width(capsys, tmp_path, saddle_obj):
    refused(capsys, tmp_path, ["--thickness 20 mm", "width (10 mm)"], "layout", saddle_obj, "--corners", *CORNERS,
            "--width", "10", "--thickness", "20mm", "--out", tmp_path / "d.json")


def test_mesh_in_millimetres_loaded_as_metres_names_the_units(capsys, tmp_path):
    v, f = grid(41)
    path = write_obj(tmp_path / "mm.obj", v * 1000, f)
    mm = [",".join(str(1000 * float(x)) for x in c.split(",")) for c in CORNERS]
    msg = refused(capsys, tmp_path, ["1000 m across", "--units mm"], "layout", path, "--corners", *mm,
                  "--out", tmp_path / "d.json")
    assert "probably in mm" in msg


def test_mesh_in_metres_loaded_as_millimetres_names_the_units(capsys, tmp_path, saddle_obj):
    mm = [",".join(str(1000 * float(x)) for x in c.split(",")) for c in CORNERS]
    refused(capsys, tmp_path, ["less than 1 cm", "--units m"], "check", saddle_obj, "--units", "mm", "--corners", *mm)


def test_corner_far_from_the_surface_is_refused_not_snapped(capsys, tmp_path, saddle_obj):
    far = ["-4,-4,0", *CORNERS[1:]]  # typed ten times too far out
    refused(capsys, tmp_path, ["corner 0 (-4,-4,0)", "from the surface", "mean edge lengths", "--units m"],
            "layout", saddle_obj, "--corners", *far, "--out", tmp_path / "d.json")


def test_corners_on_the_same_vertex_hint_at_units(capsys, tmp_path, saddle_obj):
    close = ["-0.4,-0.4,0", "-0.401,-0.4,0", "0.4,0.4,0", "-0.4,0.4,0"]
    refused(capsys, tmp_path, ["corners 0 and 1 snap to the same mesh vertex", "--units"], "layout", saddle_obj,
            "--corners", *close, "--out", tmp_path / "d.json")


@pytest.mark.parametrize("bad", ["nan,0,0", "0,inf,0", "0,-inf,0", "1,2", "a,b,c"])
def test_non_finite_or_malformed_corners(capsys, tmp_path, saddle_obj, no_layout, bad):
    refused(capsys, tmp_path, ["corner", bad], "layout", saddle_obj, "--corners", bad, *CORNERS[1:],
            "--out", tmp_path / "d.json")


@pytest.mark.parametrize("counts, words", [(("1", "5"), ["member count 1", "2..200"]),
                                           (("100000", "100000"), ["member count 100000", "2..200"]),
                                           (("5", "x"), ["'x' is not a whole number"])])
def test_member_limits_are_named(capsys, tmp_path, no_layout, counts, words):
    refused(capsys, tmp_path, words, "layout", "example:saddle", "--members", *counts, "--out", tmp_path / "d.json")


def test_members_limit_in_the_library():
    from egg.errors import EggValueError
    from egg.pipeline import run_layout

    with pytest.raises(EggValueError, match="limit of 200 per family"):
        run_layout("example:saddle", members=(201, 5))


def test_out_that_is_an_existing_folder(capsys, tmp_path, no_layout):
    (tmp_path / "here").mkdir()
    refused(capsys, tmp_path, ["is a folder", "give a file name"], "layout", "example:saddle", "--out",
            tmp_path / "here")


def test_out_that_is_a_users_file_is_kept(capsys, tmp_path, no_layout):
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    refused(capsys, tmp_path, ["not an egg.design/1 document", "--force"], "layout", "example:saddle", "--out", notes)
    assert notes.read_text() == "my notes\n"


@pytest.mark.parametrize("where", ["chmod", "sys"])
def test_read_only_output_is_refused_before_the_layout(capsys, tmp_path, no_layout, where):
    if where == "chmod":
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o555)
    else:
        folder = __import__("pathlib").Path("/sys")
    try:
        refused(capsys, tmp_path, ["cannot write there", "writable output folder"], "layout", "example:saddle",
                "--out", folder / "design.json")
        refused(capsys, tmp_path, ["cannot write there"], "layout", "example:saddle", "--out", tmp_path / "d.json",
                "--pictures", folder / "pics")
    finally:
        if where == "chmod":
            folder.chmod(0o755)


@pytest.mark.parametrize("argv, words", [
    (["--split", "0,0", "0,0.45,0"], ["--split point", "'0,0'"]),
    (["--split", "0,-0.45,0"], ["pairs of X,Y,Z points", "got 1 point"]),
    (["--split", "nan,-0.45,0", "0,0.45,0"], ["not finite"]),
    (["--module-grid", "2"], ["--module-grid takes A B"]),
    (["--module-grid", "2", "x", "0,0,0"], ["--module-grid takes A B"]),
    (["--module-grid", "2", "1", "0,0,0"], ["needs 6 corner points", "got 1"]),
    (["--module-grid", "0", "1", "0,0,0", "0,0,0"], ["at least 1 x 1"]),
])
def test_malformed_split_and_module_grid(capsys, tmp_path, no_layout, argv, words):
    refused(capsys, tmp_path, words, "layout", "example:saddle", *argv, "--out", tmp_path / "d.json")


def test_split_point_far_from_the_surface(capsys, tmp_path):
    refused(capsys, tmp_path, ["--split point 0", "from the surface"], "layout", "example:saddle", "--split",
            "0,-4.5,0", "0,0.45,0", "--out", tmp_path / "d.json")


@pytest.mark.parametrize("argv, words", [
    (["--refine", "0"], ["must be more than 0 mm"]),
    (["--refine", "-5mm"], ["must be more than 0 mm"]),
    (["--width", "-3mm"], ["must be more than 0 mm"]),
    (["--notch-tolerance", "-1mm"], ["must be at least 0 mm"]),
    (["--thickness", "1parsec"], ["unknown length unit"]),
    (["--alpha", "95parsec"], ["unknown angle unit"]),
    (["--alpha", "nan"], ["not a finite angle"]),
    (["--alpha", "1e308deg"], ["between 0 and 180 deg"]),
    (["--alpha", "-5"], ["between 0 and 180 deg"]),
])
def test_lengths_and_angles_take_units(capsys, tmp_path, no_layout, argv, words):
    refused(capsys, tmp_path, words, "layout", "example:saddle", *argv, "--out", tmp_path / "d.json")


def test_bare_numbers_are_millimetres(tmp_path, capsys):
    # issue 11: a bare number is mm on every length flag (--width 10 is 10 mm, --refine 60 is 60 mm)
    out = tmp_path / "d.json"
    assert main(["layout", "example:saddle", "--members", "5", "5", "--width", "10", "--thickness", "1.5",
                 "--notch-tolerance", "0.5", "--refine", "60", "--alpha", "60", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["lamella"]["width"] == pytest.approx(0.010) and doc["lamella"]["thickness"] == pytest.approx(0.0015)
    assert doc["notch_tolerance"] == pytest.approx(0.0005) and doc["surface"]["refine"] == pytest.approx(0.060)
    assert doc["alpha"] == pytest.approx(np.radians(60))
    # every notch slides more than the tolerance (0.5 mm, not 0.5 m)
    assert doc["notches"] and all(abs(n["to"] - n["from"]) > 0.0005 for n in doc["notches"])


def test_pictures_folder_holding_a_users_files(tmp_path, capsys):
    pics = tmp_path / "pics"
    pics.mkdir()
    (pics / "mine.txt").write_text("keep\n")
    refused(capsys, tmp_path, ["did not write", "--force"], "layout", "example:saddle", "--members", "5", "5",
            "--out", tmp_path / "d.json", "--pictures", pics)
    assert main(["layout", "example:saddle", "--members", "5", "5", "--out", str(tmp_path / "d.json"),
                 "--pictures", str(pics), "--force"]) == 0
    assert (pics / "mine.txt").read_text() == "keep\n" and (pics / "surface.png").is_file()


def test_out_to_dev_null_is_written_into(capsys):
    assert main(["layout", "example:saddle", "--members", "5", "5", "--out", "/dev/null"]) == 0
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_check_of_an_infeasible_patch_exits_1_with_its_report(tmp_path, capsys):
    out = tmp_path / "check.json"
    assert main(["check", "example:cylinder", "--json", str(out)]) == 1  # ran, and found the patch infeasible
    doc = json.loads(out.read_text())
    assert doc["feasible"] is False and "developable" in doc["problem"]
    assert "infeasible:" in capsys.readouterr().out


def test_progress_is_one_line_per_finished_step_when_not_a_terminal():
    import io

    from egg.progress import stderr_progress

    stream = io.StringIO()
    progress = stderr_progress(stream)
    for k in range(4):
        progress("distance map", k, 3)
    progress("members", 1, 1)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in stream.getvalue()
    assert lines[0].endswith("distance map: done (3)") and lines[1].endswith("members: done")


def test_progress_draws_bars_on_a_terminal():
    import io

    from egg.progress import stderr_progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    progress = stderr_progress(stream)
    for k in range(4):
        progress("distance map", k, 3)
    text = stream.getvalue()
    assert text.count("\r") == 4 and "[########################] 3/3" in text and text.endswith("\n")


@pytest.fixture
def layout_only_demo(monkeypatch):
    """The demo with one small stand-in stage that, like egg simulate, keeps an owned folder of
    its own (with its own manifest) inside the demo's folder."""
    import types

    from egg import demo
    from egg.outputs import OutputFolder

    def demo_step(out_dir, design_path, progress):
        with OutputFolder(out_dir / "extra", "egg extra") as folder:
            folder.write("result.txt", design_path.name + "\n")
        return {"figures": {"result": "extra/result.txt"}}

    stage = types.ModuleType("extra_stage")
    stage.demo_step = demo_step
    monkeypatch.setitem(__import__("sys").modules, "extra_stage", stage)
    monkeypatch.setattr(demo, "STAGES", (demo.Stage("Extra", ("extra_stage",), "extra"),))
    return demo


def test_demo_folder_is_owned_re_run_and_guarded(tmp_path, capsys, layout_only_demo):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    manifest = json.loads((out / ".egg-manifest.json").read_text())
    assert manifest["command"] == "egg demo"
    assert set(manifest["files"]) == {"design.json", "index.html", "view.html", "layout/surface.png", "layout/planar.png",
                                      "layout/distance_maps.png", "layout/criterion.png"}
    assert manifest["folders"] == ["extra"]  # handed to the stage, which owns it with its own manifest
    page = (out / "index.html").read_text()
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    for pic in ("layout/surface.png", "layout/planar.png"):
        assert f"src='{pic}'" in page
    # a re-run replaces its own files (the stage's own manifest in extra/ is the demo's too) ...
    assert main(["demo", "--out", str(out)]) == 0
    assert (out / "extra" / "result.txt").read_text() == "design.json\n"
    # ... a user's file in the folder stops it (before the work) unless --force
    (out / "notes.txt").write_text("mine\n")
    capsys.readouterr()
    refused(capsys, tmp_path, ["did not write", "notes.txt", "--force"], "demo", "--out", out)
    assert main(["demo", "--out", str(out), "--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine\n"
    assert "notes.txt" not in json.loads((out / ".egg-manifest.json").read_text())["files"]


def test_demo_refuses_a_read_only_folder_before_the_layout(capsys, tmp_path, no_layout, layout_only_demo):
    refused(capsys, tmp_path, ["cannot write there"], "demo", "--out", "/sys/demo-out")


def test_out_dash_writes_the_document_alone_to_stdout(capsys):
    assert main(["layout", "example:saddle", "--members", "5", "5", "--out", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "egg.design/1" and len(doc["connections"]) == 25


def test_corner_vertex_id_beyond_the_mesh(capsys, tmp_path, saddle_obj, no_layout):
    refused(capsys, tmp_path, ["corner 3 is vertex 99999", "vertices 0..1680"], "layout", saddle_obj,
            "--corners", "0", "40", "1680", "99999", "--out", tmp_path / "d.json")
