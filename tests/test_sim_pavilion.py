"""Integration with the layout engine: egg layout example:pavilion, then egg simulate."""

import json

import numpy as np
import pytest

from egg.cli import main


@pytest.fixture(scope="module")
def pavilion(tmp_path_factory):
    pytest.importorskip("egg.layout")
    d = tmp_path_factory.mktemp("pavilion")
    design = d / "design.json"
    assert main(["layout", "example:pavilion", "--members", "6", "6", "--out", str(design)]) == 0
    return design


def test_simulate_pavilion_converges_close_to_the_design(pavilion, tmp_path):
    out = tmp_path / "sim.json"
    rc = main(["simulate", str(pavilion), "--gravity", "--points", "30", "--out", str(out), "--no-pictures"])
    doc = json.loads(out.read_text())
    design = json.loads(pavilion.read_text())
    assert rc == 0 and doc["converged"], doc["stages"]
    assert len(doc["nodes"]) == len(design["connections"])
    # the supports hold: anchored screws sit at their support points
    nodes = {n["connection"]: np.array(n["point"]) for n in doc["nodes"]}
    for s in design["supports"]:
        assert np.linalg.norm(nodes[s["connection"]] - np.array(s["point"])) < 1e-3
    # the deployed grid stays near its design surface: well within a lamella width on average
    assert doc["deviation"]["mean"] < 0.5 * design["lamella"]["width"]
    assert not doc["breaking"]


def test_demo_step_returns_files_and_figures(pavilion, tmp_path):
    from egg.sim.cli import demo_step

    calls = []
    res = demo_step(tmp_path, pavilion, lambda step, done, total: calls.append(step))
    assert res["figures"]["converged"] is True
    assert json.loads((tmp_path / res["sim.json"]).read_text())["schema"] == "egg.sim/1"
    assert len(res["pictures"]) == 2
    for pic in res["pictures"]:
        assert (tmp_path / pic).stat().st_size > 10_000
    assert calls
