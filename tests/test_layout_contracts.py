"""The layout's documents through their contracts (egg.check/1, egg.modules/1, egg.design/1):
what the library call returns is what is written and what reads back; a reader names every
problem at once; the commands are library calls without an import cycle."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import example_surface

from egg.contracts import check as check_contract
from egg.contracts import design as design_contract
from egg.contracts import modules as modules_contract
from egg.errors import EggValueError
from egg.pipeline import run_check, run_layout


@pytest.fixture(scope="module")
def saddle():
    return example_surface("saddle", (61, 61))


@pytest.fixture(scope="module")
def saddle_grid(tmp_path_factory):
    surf, _ = example_surface("saddle", (81, 81))
    out = tmp_path_factory.mktemp("grid") / "grid.json"
    pts = [(-0.4, -0.4, 0), (0, -0.4, -0.08), (0.4, -0.4, 0), (-0.4, 0.4, 0), (0, 0.4, -0.08), (0.4, 0.4, 0)]
    doc = run_layout(surf, module_grid=((2, 1), pts), members=(9, 7), out=out)
    return doc, out


def test_check_report_round_trip(saddle, tmp_path):
    surf, corners = saddle
    report = run_check(surf, corners, out=tmp_path / "check.json")
    assert report.feasible and report.problem is None
    lo, hi = report.alpha_domain
    assert 0 < lo < hi < np.pi
    # the criterion holds (negative product) wherever alpha is feasible
    assert np.all(report.criterion.value[report.criterion.feasible] < 0)
    # the sides of the saddle patch: about 0.8 m each (corners 0.8 m apart, a gently curved surface)
    assert np.all((report.side_lengths > 0.8) & (report.side_lengths < 0.9))
    back = check_contract.read(tmp_path / "check.json")
    assert back.to_dict() == report.to_dict()
    assert back.source is not None and len(back.source.sha256) == 64


def test_check_reader_names_every_problem_at_once(saddle, tmp_path):
    surf, corners = saddle
    doc = run_check(surf, corners).to_dict()
    doc["side_lengths"] = [1.0, 2.0]
    doc["feasible"] = "yes"
    doc["criterion"]["feasible"] = doc["criterion"]["feasible"][:-1]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError) as err:
        check_contract.read(path)
    msg = str(err.value)
    assert "problems" in msg and "side_lengths" in msg and "feasible is 'yes'" in msg and "same length" in msg
    assert "\n" not in msg and "egg check --json" in msg


def test_modules_document_round_trip(saddle_grid):
    doc, out = saddle_grid
    assert isinstance(doc, modules_contract.Modules)
    assert doc.grid_shape == (2, 1) and len(doc.modules) == 2 and doc.nodes.shape == (3, 2, 3)
    assert all(isinstance(m, design_contract.Design) for m in doc.modules)
    back = modules_contract.read(out)
    assert back.to_dict() == doc.to_dict()
    # every module design is also a design file of its own, identical to the one inside
    for name, module in zip(back.module_files, back.modules):
        alone = design_contract.read(out.parent / name)
        assert alone.to_dict() == module.to_dict()
    # the shared lamella carries the same connections in both modules (a boundary member)
    (shared,) = back.shared_lamellas
    a, b = (back.modules[k].connection_by_id for k in shared.modules)
    for ca, cb in shared.connections:
        assert np.linalg.norm(a[ca].point - b[cb].point) <= shared.max_offset + 1e-12


def test_modules_reader_names_every_problem_at_once(saddle_grid, tmp_path):
    _, out = saddle_grid
    doc = json.loads(out.read_text())
    doc["module_files"][0] = "../escape.json"
    doc["modules"][1]["members"][0]["length"] = "long"
    doc["shared_lamellas"][0]["modules"] = [0, 7]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError) as err:
        modules_contract.read(path)
    msg = str(err.value)
    assert "3 problems" in msg and "not a plain file name" in msg and "members[0].length" in msg
    assert "names a module that does not exist" in msg


def test_design_of_run_layout_is_what_is_written(saddle, tmp_path):
    surf, corners = saddle
    design = run_layout(surf, corners, members=(5, 5), out=tmp_path / "d.json")
    assert design.to_dict() == design_contract.read(tmp_path / "d.json").to_dict()
    assert len(design.connections) == 25 and len(design.members) == 10


def test_demo_and_library_do_not_import_the_command_line():
    code = ("import sys, egg.demo, egg.pipeline; "
            "print(sorted(m for m in sys.modules if m.endswith('_cli') or m.endswith('.cli')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_demo_stage_hooks_are_found_in_the_library_module(monkeypatch):
    import types

    from egg import demo

    lib = types.ModuleType("fake_stage")
    monkeypatch.setitem(sys.modules, "fake_stage", lib)
    stage = demo.Stage("Fake", ("fake_stage",), "fake")
    assert stage.find() is None  # a library without the hook: the stage is skipped
    lib.demo_step = lambda *a: "library"
    assert stage.find()() == "library"
    assert demo.Stage("Missing", ("no_such_package_xyz",), "x").find() is None


def test_summary_page_fits_a_tablet():
    from egg.demo import summary_page

    page = summary_page([("Layout", {"figures": {"a very long key " * 5: "x" * 300}, "pictures": ["a.png"],
                                     "design": "design.json"})])
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    assert "img{max-width:100%" in page and "overflow-x:auto" in page and "<div class='table'><table>" in page
