"""Issue 11 for egg fab: the output folder (nothing lost, nothing escapes), lengths with units,
the 1 um tolerance on real layouts, labels never dropped, the technician's plan."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from fab_designs import cylinder, layout

import fab
from egg.cli import main


def snapshot(folder):
    """Every file below ``folder`` with its bytes and mtime: what "no user file touched" compares."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.rglob("*"))
            if p.is_file()}


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return cylinder(tmp_path_factory.mktemp("cyl"), n_members=3, width=0.4)


@pytest.fixture
def project(tmp_path, source):
    """A user's project folder: the design, its mesh and the user's notes."""
    proj = tmp_path / "proj"
    proj.mkdir()
    shutil.copy(source, proj / "design.json")
    for mesh in source.parent.glob("*.ply"):
        shutil.copy(mesh, proj / mesh.name)
    (proj / "notes.txt").write_text("my notes")
    return proj


def test_fab_out_is_the_design_folder_refused_issue_11(project, capsys):
    before = snapshot(project)
    assert main(["fab", str(project / "design.json"), "--out", str(project)]) == 2
    line = one_line(capsys)
    assert "--force" in line and "did not write" in line
    assert snapshot(project) == before


def test_fab_force_writes_beside_and_deletes_nothing_issue_11(project):
    user = snapshot(project)
    assert main(["fab", str(project / "design.json"), "--out", str(project), "--force"]) == 0
    after = snapshot(project)
    assert {k: after[k] for k in user} == user  # the user's files are untouched
    assert (project / "job.json").is_file() and (project / "plan.html").is_file()
    owned = set(json.loads((project / ".egg-manifest.json").read_text())["files"])
    assert owned == set(after) - set(user) - {".egg-manifest.json"}
    # a re-run (another bed: other segments) replaces exactly the owned files
    assert main(["fab", str(project / "design.json"), "--out", str(project), "--force", "--bed", "400x400mm"]) == 0
    again = snapshot(project)
    assert {k: again[k] for k in user} == user
    owned2 = set(json.loads((project / ".egg-manifest.json").read_text())["files"])
    assert set(again) == set(user) | owned2 | {".egg-manifest.json"}  # nothing stale left behind


def test_fab_out_a_file_refused_issue_11(project, capsys):
    before = snapshot(project)
    assert main(["fab", str(project / "design.json"), "--out", str(project / "design.json")]) == 2
    assert "not a folder" in one_line(capsys)
    assert snapshot(project) == before


@pytest.mark.parametrize("out", [".", ".."])
def test_fab_out_dot_and_dotdot_no_traceback_issue_11(project, monkeypatch, capsys, out):
    sub = project / "sub"
    sub.mkdir()
    monkeypatch.chdir(sub if out == ".." else project)
    before = snapshot(project)
    assert main(["fab", str(project / "design.json"), "--out", out]) == 2
    assert "did not write" in one_line(capsys)
    assert snapshot(project) == before


def test_fab_out_dot_in_an_empty_folder_works(project, tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["fab", str(project / "design.json"), "--out", "."]) == 0
    assert (work / "job.json").is_file()
    assert main(["fab", str(project / "design.json"), "--out", "."]) == 0  # its own folder: re-run fine


def test_fab_rerun_refuses_a_file_the_user_added(project, tmp_path, capsys):
    out = tmp_path / "fabout"
    assert main(["fab", str(project / "design.json"), "--out", str(out)]) == 0
    (out / "panels" / "my-sketch.txt").write_text("mine")
    capsys.readouterr()
    before = snapshot(out)
    assert main(["fab", str(project / "design.json"), "--out", str(out)]) == 2
    assert "my-sketch.txt" in one_line(capsys)
    assert snapshot(out) == before


def test_fab_nothing_written_outside_the_output_folder(project, tmp_path):
    outside = snapshot(tmp_path)
    out = tmp_path / "fabout"
    assert main(["fab", str(project / "design.json"), "--out", str(out)]) == 0
    after = snapshot(tmp_path)
    new = {k for k in after if k not in outside}
    assert new and all(k.startswith("fabout/") for k in new)
    files = json.loads((out / ".egg-manifest.json").read_text())["files"]
    assert all(".." not in f and not f.startswith("/") for f in files)
    assert {f"fabout/{f}" for f in files} | {"fabout/.egg-manifest.json"} == new


@pytest.mark.parametrize("flags, field, expected", [
    (["--kerf", "0.3"], "kerf_mm", 0.3),             # bare number = mm
    (["--kerf", "0.03cm"], "kerf_mm", 0.3),
    (["--spacing", "0.1in"], "spacing_mm", 2.54),
    (["--panel", "2.5x1.25m"], "panel_mm", [2500.0, 1250.0]),
    (["--bed", "80cmx40cm"], "bed_mm", [800.0, 400.0]),
])
def test_fab_length_flags_take_units_bare_is_mm_issue_11(project, tmp_path, flags, field, expected):
    out = tmp_path / "fabout"
    assert main(["fab", str(project / "design.json"), "--out", str(out), *flags]) == 0
    assert json.loads((out / "job.json").read_text())["settings"][field] == pytest.approx(expected)


def test_fab_panel_message_names_the_flags_form(project, capsys):
    assert main(["fab", str(project / "design.json"), "--out", str(project / "x"), "--panel", "2500"]) == 2
    line = one_line(capsys)
    assert "--panel" in line and "LENGTHxWIDTH" in line


def test_fab_sticker_jobs_fit_the_bed_given_issue_11(project, tmp_path):
    doc = fab.run_fab(project / "design.json", tmp_path / "fabout", bed=(0.4, 0.2))
    from egg.contracts import vectorjob

    assert doc.sticker_sheets
    for sheet in doc.sticker_sheets:
        assert sheet.size_mm[0] <= 400 and sheet.size_mm[1] <= 200
        for seg in sheet.segments:
            job = vectorjob.read(tmp_path / "fabout" / seg.vector)
            assert job.bed_mm == (400.0, 200.0)
            x0, y0, x1, y1 = job.bounds_mm
            assert x0 >= 0 and y0 >= 0 and x1 <= 400 and y1 <= 200
    assert any("trim them to 200 x 200 mm" in n for n in doc.notes)


def test_fab_plan_steps_placements_mould_warnings_viewport_issue_11(tmp_path):
    # a strongly curved cylinder: supports at very different heights, blocks taller than wide
    path = cylinder(tmp_path / "curved", n_members=3, width=1.2, radius=1.0)
    doc = fab.run_fab(path, tmp_path / "fabout").to_dict()
    page = (tmp_path / "fabout" / "plan.html").read_text()
    assert "<meta name='viewport' content='width=device-width, initial-scale=1'>" in page
    steps = [int(n) for n in re.findall(r"<h2>Step (\d+):", page)]
    assert steps == list(range(1, len(steps) + 1)) and len(steps) >= 6
    assert "place the supports on site" in page
    for s in doc["supports"]:
        p = s["placement"]
        assert p["centre_xy_mm"] == pytest.approx(s["point_mm"][:2], abs=s["footprint_mm"][0] * 0.5)
        x, y = p["centre_xy_mm"]
        assert f"{x:.0f}, {y:.0f}" in page
        tall = max(s["corner_heights_mm"]) > s["footprint_mm"][0]
        assert any("taller than wide" in w for w in s["warnings"]) == tall
    assert any("taller than wide" in w for s in doc["supports"] for w in s["warnings"])
    assert any("more than a printer makes" in w for s in doc["supports"] for w in s["warnings"])
    assert any("plywood formwork" in n for n in doc["notes"])
    assert "overflow-x:auto" in page  # wide tables scroll inside their box on a 768 px tablet


# -- real layouts at the 1 um tolerance (issue 11): the pavilion 20 x 20 and 10 x 14 ------------------

@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    """The whole fabrication plan (fab.pipeline.plan, what run_fab computes before writing) of the
    pavilion with 20 x 20 and 10 x 14 members. The planner-model estimate of every segment is
    replaced by 0 here (it is tested in test_fab_timing.py), and the files are not written
    (tested above), to keep this fast."""
    import fab.job
    from egg.contracts import design as contract
    from fab import pipeline

    mp = pytest.MonkeyPatch()
    mp.setattr(fab.job, "seconds", lambda job, machine: 0.0)
    out = {}
    try:
        for members in ((20, 20), (10, 14)):
            path = layout(tmp_path_factory.mktemp(f"pavilion{members[0]}x{members[1]}"), "pavilion", members=members)
            out[members] = (path, pipeline.plan(contract.read(path).mm(), pipeline.FabOptions()))
    finally:
        mp.undo()
    return out


@pytest.mark.parametrize("members", [(20, 20), (10, 14)])
def test_fab_pavilion_within_1um_of_member_ends_fabs_issue_11(dense, members):
    path, fp = dense[members]
    design = json.loads(path.read_text())
    assert len(fp.design.members) == members[0] + members[1] and len(fp.stickers) == len(design["notches"])
    assert sum(len(b.segments) for b in fp.boards) >= 1
    lengths = {m["id"]: m["length"] for m in design["members"]}
    over = [c for c in design["connections"] for k, m in enumerate(c["members"]) if c["s_plane"][k] > lengths[m]]
    assert members != (20, 20) or over  # the case of the issue: positions a fraction of a um past the end
    for c in over:  # each such hole is drawn on its piece, at its position
        for k, m in enumerate(c["members"]):
            piece = [p for p in fp.pieces if p.member == m and p.u0 <= c["s_plane"][k] * 1000 <= p.u1]
            assert len(piece) == 1
            assert any(f.meta.get("connection") == c["id"] for f in piece[0].features if f.layer == "HOLES")


def test_fab_pavilion_20x20_every_piece_has_its_member_id_and_arrow_issue_11(dense):
    _, fp = dense[(20, 20)]
    assert len(fp.pieces) == 40
    for p in fp.pieces + fp.plates:
        texts = [f.meta.get("text", "") for f in p.features if f.layer == "ENGRAVE"]
        assert any(t.split()[0] == p.info["label"].split()[0] for t in texts if t), p.key  # member id
        assert "direction" in texts, p.key  # the arrow
    missing = fp.lamella_stats["labels_missing"]
    assert all(not any("over a hole" in t for t in v) for v in missing.values())
    if missing:  # labels that found no place are named in a warning
        assert any("label(s) found no free place" in n and sorted(missing)[0] in n for n in fp.notes)
