"""`egg deploy` at the edges (issue 11): honest exit codes, one line and nothing written for bad
input, units on every length flag, an output folder that belongs to the command, safe names,
special files written into, a report page that fits a tablet."""

import json
import warnings

import cv2
import numpy as np
import pytest

from deploy_assist import synthetic as S
from egg.cli import main
from egg.contracts import camera as camera_contract
from egg.contracts import design as design_contract
from egg.contracts.design import cylinder_grid
from egg.outputs import MANIFEST

TAG = 0.05


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """design.json, camera.json and three photo folders: the grid as designed, with node 4 pushed
    30 mm along its normal, and photos that show no tag."""
    root = tmp_path_factory.mktemp("site")
    design = cylinder_grid(root, n_members=3, width=0.5, radius=2.0, thickness=0.003)
    design_contract.write(root / "design.json", design)
    cam = S.phone_camera(900, 675)
    camera_contract.write(root / "camera.json", cam)
    poses = S.viewpoints(3, [0, 0, 0], 1.0, elevation_deg=65)
    push = {4: 0.03 * np.array(design.connection_by_id[4].normal)}
    for name, disp in (("good", None), ("pushed", push)):
        (root / name).mkdir()
        scene = S.deployed_scene(design, disp, tag_size=TAG)
        for i, im in enumerate(S.photos(scene, cam, poses)):
            cv2.imwrite(str(root / name / f"p{i}.png"), im)
    (root / "blank").mkdir()
    for i in range(2):
        cv2.imwrite(str(root / "blank" / f"b{i}.png"), np.full((675, 900), 120, np.uint8))
    return root


def _check(site, photos, out, *extra):
    return main(["deploy", "check", str(site / photos), "--design", str(site / "design.json"),
                 "--camera", str(site / "camera.json"), "--tag-size", "50mm", "--out", str(out), *extra])


def _one_line(capsys, *words) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    last = err[-1]
    for w in words:
        assert w in last, last
    return last


def test_exit_0_only_when_every_node_is_measured_and_ok(site, tmp_path, capsys):
    out = tmp_path / "report"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # nothing numpy says may reach the terminal
        assert _check(site, "good", out) == 0
    doc = json.loads((out / "report.json").read_text())
    assert doc["summary"]["ok"] == 9 and doc["summary"]["unmeasured"] == 0
    assert "nothing to do: every node is within tolerance" in (out / "index.html").read_text()
    owned = json.loads((out / MANIFEST).read_text())
    assert owned["command"] == "egg deploy check" and "report.json" in owned["files"]
    assert sorted(p.name for p in (out / "photos").iterdir()) == ["p0.jpg", "p1.jpg", "p2.jpg"]
    # nodes off: exit 1, with the reason on stderr
    capsys.readouterr()
    assert _check(site, "pushed", tmp_path / "pushed") == 1
    _one_line(capsys, "check failed", "1 node(s) off")
    assert json.loads((tmp_path / "pushed" / "report.json").read_text())["nodes"][4]["verdict"] == "off"
    # nothing measured: exit 1 (it used to say "nothing to do" and exit 0)
    assert _check(site, "blank", tmp_path / "blank") == 1
    _one_line(capsys, "nothing was measured")
    page = (tmp_path / "blank" / "index.html").read_text()
    assert "nothing was measured" in page and "nothing to do" not in page


def test_the_report_folder_belongs_to_the_command(site, tmp_path, capsys):
    out = tmp_path / "report"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    assert _check(site, "good", out) == 2
    _one_line(capsys, "notes.txt", "--force")
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert _check(site, "good", out, "--force") == 0
    assert (out / "notes.txt").read_text() == "my notes" and (out / "report.json").is_file()
    # a re-run replaces exactly its own files; photos it no longer writes go
    (site / "two").mkdir(exist_ok=True)
    for i in range(2):
        (site / "two" / f"p{i}.png").write_bytes((site / "good" / f"p{i}.png").read_bytes())
    assert _check(site, "two", out, "--force") in (0, 1)
    assert sorted(p.name for p in (out / "photos").iterdir()) == ["p0.jpg", "p1.jpg"]
    assert (out / "notes.txt").read_text() == "my notes"


@pytest.mark.parametrize("flags, words", [
    (["--tolerance", "0mm"], ["tolerance", "more than 0 mm"]),
    (["--tolerance", "-5mm"], ["tolerance", "more than 0 mm"]),
    (["--tag-size", "0"], ["tag-size", "more than 0 mm"]),
    (["--tag-size", "-40mm"], ["tag-size", "more than 0 mm"]),
    (["--tag-size", "4 0mm"], ["tag-size", "cannot read"]),
])
def test_bad_lengths_are_one_line_usage_errors(site, tmp_path, capsys, flags, words):
    with pytest.raises(SystemExit) as exc:
        _check(site, "good", tmp_path / "out", *flags)
    assert exc.value.code == 2
    _one_line(capsys, *words)
    assert not (tmp_path / "out").exists()


def test_bad_documents_and_paths_are_one_line_errors_and_write_nothing(site, tmp_path, capsys):
    out = tmp_path / "out"
    doc = json.loads((site / "design.json").read_text())
    (tmp_path / "array.json").write_text(json.dumps([doc]))
    del doc["connections"][3]["point"]
    camera_contract.write(tmp_path / "square.json", camera_contract.nominal((1000, 1000)))
    (tmp_path / "nopoint.json").write_text(json.dumps(doc))
    cases = [
        (["--design", str(tmp_path / "array.json")], ["array.json", "not an egg.design/1 document", "a JSON list"]),
        (["--design", str(tmp_path / "nopoint.json")], ["nopoint.json", "connections[3].point"]),
        (["--camera", str(tmp_path / "none.json")], ["none.json: no such file", "egg deploy calibrate"]),
        (["--target", str(site / "camera.json")], ["camera.json", "not an egg.sim/1 document"]),
        (["--camera", str(tmp_path / "square.json")], ["another aspect ratio than the calibration (1000x1000)"]),
    ]
    for flags, words in cases:
        args = ["deploy", "check", str(site / "good"), "--design", str(site / "design.json"), "--camera",
                str(site / "camera.json"), "--tag-size", "50mm", "--out", str(out)]
        for k in range(0, len(flags), 2):  # the later flag wins
            args += flags[k:k + 2]
        assert main(args) == 2, flags
        _one_line(capsys, *words)
        assert not out.exists()
    assert main(["deploy", "check", str(tmp_path / "no-such-folder"), "--design", str(site / "design.json"),
                 "--tag-size", "50mm", "--out", str(out)]) == 2
    _one_line(capsys, "no-such-folder", "no such folder")
    (tmp_path / "empty").mkdir()
    assert main(["deploy", "check", str(tmp_path / "empty"), "--design", str(site / "design.json"),
                 "--tag-size", "50mm", "--out", str(out)]) == 2
    _one_line(capsys, "holds no photos")
    assert not out.exists()


def test_bare_lengths_are_mm_and_photo_names_become_safe_file_names(site, tmp_path):
    photos = tmp_path / "odd names"
    photos.mkdir()
    for name in ("a b#1.png", "a b#1.jpg", ".hidden.png"):
        (photos / name).write_bytes((site / "good" / "p0.png").read_bytes())
    out = tmp_path / "rep"
    assert main(["deploy", "check", str(photos), "--design", str(site / "design.json"), "--camera",
                 str(site / "camera.json"), "--tag-size", "50", "--tolerance", "0.01m", "--tag-offset", "1.5",
                 "--out", str(out)]) in (0, 1)
    doc = json.loads((out / "report.json").read_text())
    assert doc["settings"]["tag_size"] == pytest.approx(0.05) and doc["settings"]["tolerance"] == pytest.approx(0.01)
    assert doc["settings"]["tag_offset"] == pytest.approx(0.0015)
    assert sorted(p.name for p in (out / "photos").iterdir()) == ["a_b_1-2.jpg", "a_b_1.jpg", "hidden.png".replace(
        ".png", ".jpg")]


def test_report_page_fits_a_tablet(site, tmp_path):
    assert _check(site, "pushed", tmp_path / "r") == 1
    page = (tmp_path / "r" / "index.html").read_text()
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    # nothing wider than the screen: images scale down, long words wrap, the table scrolls in its box
    assert "img{max-width:100%" in page and "overflow-wrap:anywhere" in page
    assert '<div class="scroll"><table' in page and ".scroll{max-width:100%;overflow-x:auto}" in page


def test_missing_pupil_apriltags_is_a_clear_message(site, tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pupil_apriltags" else real(name, *a))
    assert _check(site, "good", tmp_path / "r", "--detector", "pupil") == 2
    _one_line(capsys, "pupil-apriltags", "--detector opencv")
    assert not (tmp_path / "r").exists()
    assert _check(site, "good", tmp_path / "r", "--detector", "auto") == 0  # falls back to opencv


def test_printed_material_outputs(site, tmp_path, capsys):
    # a user's own .json where the id map would go is not replaced without --force
    (tmp_path / "tags.json").write_text('{"mine": true}')
    args = ["deploy", "tags", str(site / "design.json"), "--size", "30mm", "--out", str(tmp_path / "tags.pdf")]
    assert main(args) == 2
    _one_line(capsys, "tags.json", "--force")
    assert json.loads((tmp_path / "tags.json").read_text()) == {"mine": True}
    assert main(args + ["--force"]) == 0
    assert json.loads((tmp_path / "tags.json").read_text())["schema"] == "egg.tags/1"
    # a special file is written into; nothing is put beside it
    assert main(["deploy", "tags", str(site / "design.json"), "--size", "30", "--out", "/dev/null"]) == 0
    assert not any(p.name.startswith("null") for p in __import__("pathlib").Path("/dev").iterdir() if p.name != "null")
    assert main(["deploy", "board", "--out", str(tmp_path / "board.pdf"), "--square", "3.5cm", "--marker", "26"]) == 0
    assert json.loads((tmp_path / "board.json").read_text())["square"] == pytest.approx(0.035)
    with pytest.raises(SystemExit) as exc:
        main(["deploy", "tags", str(site / "design.json"), "--resolution", "4000x-3"])
    assert exc.value.code == 2
    _one_line(capsys, "resolution", "whole numbers")
    # calibrate refuses to replace a file that is not a camera.json
    (tmp_path / "camera.json").write_text('{"mine": true}')
    assert main(["deploy", "calibrate", str(site / "good"), "--out", str(tmp_path / "camera.json")]) == 2
    _one_line(capsys)
    assert json.loads((tmp_path / "camera.json").read_text()) == {"mine": True}


def test_watch_replays_a_folder_and_exits_like_check(site, tmp_path, capsys):
    base = ["deploy", "watch", "--design", str(site / "design.json"), "--calibration", str(site / "camera.json"),
            "--tag-size", "50mm"]
    assert main(base + ["--camera", str(site / "pushed"), "--out", str(tmp_path / "live")]) == 1
    out = capsys.readouterr()
    # the folder's photos are all there at the first look: one update with all of them
    assert out.out.count("update ") == 1 and "3 photo(s) so far" in out.out and "1 node(s) off" in out.err
    assert json.loads((tmp_path / "live" / MANIFEST).read_text())["command"] == "egg deploy watch"
    assert main(base + ["--camera", str(site / "blank"), "--out", str(tmp_path / "none")]) == 1
    _one_line(capsys, "no frame or photo showed at least 4 known tags")
    assert not (tmp_path / "none").exists()
    # the check's folder is not the watch's to rewrite
    assert _check(site, "good", tmp_path / "checked") == 0
    assert main(base + ["--camera", str(site / "good"), "--out", str(tmp_path / "checked")]) == 2
    _one_line(capsys, "egg deploy check", "--force")


def test_issue15_same_photo_names_from_two_folders_stay_apart(site, tmp_path):
    """good/p0.png and pushed/p0.png: two photos in the report and two files in photos/; a tag
    rejected as seen in one photo only names that photo."""
    import deploy_assist

    rep = deploy_assist.run_check(site / "design.json", [site / "good" / "p0.png", site / "good" / "p1.png",
                                                         site / "pushed" / "p0.png"],
                                  camera=site / "camera.json", tag_size=TAG, out=tmp_path / "r")
    names = [p["name"] for p in rep.photos]
    assert names == ["p0.png", "p1.png", "pushed/p0.png"]
    assert sorted(p.name for p in (tmp_path / "r" / "photos").iterdir()) == ["p0.jpg", "p1.jpg", "pushed_p0.jpg"]
    assert all(r["photo"] for r in rep.rejected)
