"""egg fab on bad input: one line on stderr, exit 2, nothing written (issue 4)."""

from __future__ import annotations

import json

import pytest

from egg.cli import main
from fab import synthetic


@pytest.fixture
def design(tmp_path):
    path = tmp_path / "design.json"
    path.write_text(json.dumps(synthetic.grid_design(n_g=3, n_h=3, spacing=0.2)))
    return path


@pytest.mark.parametrize("argv_tail, words", [
    (["--kerf=-0.1mm"], "negative"),
    (["--bed", "3000x2000mm"], "larger than the panel"),
    (["--panel", "2500x20mm"], "wider than"),
    (["--bed", "1000by500"], "WIDTHxDEPTH"),
    (["--material", "cardboard"], "unknown panels preset"),
])
def test_fab_bad_input_exits_2_and_writes_nothing(tmp_path, design, capsys, argv_tail, words):
    out = tmp_path / "out"
    rc = main(["fab", str(design), "--out", str(out), *argv_tail])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and words in err[0]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["design.json"]  # no temp folder left behind


def test_fab_missing_design_file(tmp_path, capsys):
    rc = main(["fab", str(tmp_path / "nope.json"), "--out", str(tmp_path / "out")])
    assert rc == 2 and "no such design file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_fab_lamella_wider_than_panel(tmp_path, capsys):
    path = tmp_path / "wide.json"
    path.write_text(json.dumps(synthetic.grid_design(n_g=3, n_h=3, spacing=0.6, width=0.5, thickness=0.003)))
    rc = main(["fab", str(path), "--out", str(tmp_path / "out"), "--panel", "2500x400mm"])
    assert rc == 2 and "wider" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_fab_cross_grain_refused_unless_allowed(tmp_path, design, capsys):
    out = tmp_path / "out"
    rc = main(["fab", str(design), "--out", str(out), "--cross-grain"])
    err = capsys.readouterr().err
    assert rc == 2 and "1/5" in err and "--allow-cross-grain" in err and not out.exists()
    rc = main(["fab", str(design), "--out", str(out), "--cross-grain", "--allow-cross-grain"])
    assert rc == 0
    doc = json.loads((out / "job.json").read_text())
    assert any("1/5" in n for n in doc["notes"])  # the stiffness penalty is stated
    lam = [p for p in doc["placements"] if p["kind"] == "lamella"]
    assert lam and not any(p["along_grain"] for p in lam)
    for p in lam:  # long axis across the grain (panel x), still inside the board
        x0, y0, x1, y1 = p["bbox_mm"]
        board = doc["panels"][p["panel"]]["size_mm"]
        assert x1 - x0 > y1 - y0 and 0 <= x0 and x1 <= board[0] and 0 <= y0 and y1 <= board[1]


def test_fab_across_grain_material_is_cut_along_the_grain_with_a_note(tmp_path, capsys):
    path = tmp_path / "birch.json"
    path.write_text(json.dumps(synthetic.grid_design(n_g=3, n_h=3, spacing=0.2, material="birch-plywood")))
    assert main(["fab", str(path), "--out", str(tmp_path / "out"), "--material", "birch-plywood-3mm"]) == 0
    doc = json.loads((tmp_path / "out" / "job.json").read_text())
    assert all(p["along_grain"] for p in doc["placements"] if p["kind"] == "lamella")
    assert any("simulated" in n for n in doc["notes"])


def test_fab_replaces_existing_output_folder_whole(tmp_path, design):
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    assert main(["fab", str(design), "--out", str(out)]) == 0
    assert not (out / "stale.txt").exists() and (out / "job.json").is_file()
    doc = json.loads((out / "job.json").read_text())
    for key in ("schema", "panels", "placements", "sticker_sheets", "supports", "bom", "plan"):
        assert key in doc
    assert doc["schema"] == "egg.fab/1"
    for panel in doc["panels"]:
        for rel in (panel["dxf"], panel["svg"], panel["png"]):
            assert (out / rel).is_file()
        for seg in panel["segments"]:
            assert (out / seg["vector"]).is_file() and (out / seg["dxf"]).is_file()


def test_fab_demo_step_writes_beside_the_design_and_links_exist(tmp_path, design):
    from fab.cli import demo_step

    (tmp_path / "keep.txt").write_text("the demo's other files stay")
    info = demo_step(tmp_path, design, None)
    assert (tmp_path / "keep.txt").is_file() and design.is_file()
    for key, value in info.items():
        if key == "figures":
            assert info["figures"]["PTFE stickers (= notches)"].split()[0] == str(len(json.loads(design.read_text())["notches"]))
        elif key == "pictures":
            assert value and all((tmp_path / p).is_file() for p in value)
        else:
            assert (tmp_path / value).is_file()
