"""egg fab on bad input: one line on stderr, exit 2, nothing written (issue 4); the stock rule
and the library call (issue 10)."""

from __future__ import annotations

import json
import shutil

import pytest
from fab_designs import cylinder

from egg.cli import main


@pytest.fixture(scope="module")
def design_source(tmp_path_factory):
    return cylinder(tmp_path_factory.mktemp("cyl"), n_members=3, width=0.4)


@pytest.fixture
def design(tmp_path, design_source):
    path = tmp_path / "design.json"
    shutil.copy(design_source, path)
    return path


@pytest.mark.parametrize("argv_tail, words", [
    (["--kerf=-0.1mm"], "negative"),
    (["--bed", "3000x2000mm"], "larger than the panel"),
    (["--panel", "2500x20mm"], "wider than"),
    (["--bed", "1000by500"], "WIDTHxDEPTH"),
    (["--panel", "2500by500"], "LENGTHxWIDTH"),
    (["--material", "cardboard"], "unknown panels preset"),
    (["--stock", "cardboard"], "unknown panels preset"),
    (["--material", "limewood-1mm"], "--stock limewood-1mm"),
    (["--spacing", "0"], "overlap"),
    (["--spacing=-3mm"], "overlap"),
    (["--end-allowance=-20mm"], "negative"),
    (["--tab=-1mm"], "negative"),
    (["--kerf", "5mm"], "implausible"),
    (["--bed", "100000x500mm"], "larger than"),
    (["--kerf", "0.2furlong"], "unknown length unit"),
])
def test_fab_bad_input_exits_2_and_writes_nothing(tmp_path, design, capsys, argv_tail, words):
    out = tmp_path / "out"
    rc = main(["fab", str(design), "--out", str(out), *argv_tail])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and words in err[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["design.json"]  # no temp folder left behind


def test_fab_missing_design_file(tmp_path, capsys):
    rc = main(["fab", str(tmp_path / "nope.json"), "--out", str(tmp_path / "out")])
    assert rc == 2 and "no such file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_fab_lamella_wider_than_panel(tmp_path, capsys):
    path = cylinder(tmp_path / "wide", n_members=3, width=2.0, radius=3.0, lamella_width=0.5)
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
    path = cylinder(tmp_path / "birch", n_members=3, width=0.4, material="birch-plywood")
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


def test_fab_no_matching_stock_is_an_error_listing_the_stocks_issue_10(tmp_path, capsys):
    path = cylinder(tmp_path / "lime", n_members=3, width=0.4, thickness=0.0017, material="limewood")
    out = tmp_path / "out"
    assert main(["fab", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1.70 mm" in err[0] and "--stock" in err[0]
    for stock in ("poplar-plywood-3mm (poplar-plywood, 3 mm)", "limewood-1mm (limewood, 1 mm)"):
        assert stock in err[0]
    assert not out.exists()
    # an explicit --stock plans on it, and says so
    assert main(["fab", str(path), "--out", str(out), "--stock", "limewood-1mm"]) == 0
    doc = json.loads((out / "job.json").read_text())
    assert doc["settings"]["material"] == "limewood-1mm" and doc["settings"]["stock_explicit"]
    assert any("as asked" in n and "1.70 mm" in n for n in doc["notes"])
    assert all(p["thickness_mm"] == 1.0 for p in doc["panels"])


def test_fab_run_fab_takes_metres_and_returns_the_document_it_wrote_issue_10(tmp_path, design):
    import fab
    from egg.contracts import fabjob

    doc = fab.run_fab(design, tmp_path / "out", kerf=0.0003, bed=(0.8, 0.4), spacing=0.003)
    assert isinstance(doc, fabjob.FabDocument)
    assert doc.settings.kerf_mm == pytest.approx(0.3) and doc.settings.bed_mm == pytest.approx((800.0, 400.0))
    assert doc.settings.spacing_mm == pytest.approx(3.0)
    on_disk = json.loads((tmp_path / "out" / "job.json").read_text())
    assert on_disk == json.loads(json.dumps(doc.to_dict()))
    back = fabjob.read(tmp_path / "out" / "job.json")  # the reading side machines uses
    assert len(back.segments) == sum(len(p.segments) for p in doc.panels + doc.sticker_sheets)
    assert all(s.vector.is_file() for s in back.segments)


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
