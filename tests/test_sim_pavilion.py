"""Integration with the layout engine: egg layout example:pavilion, then egg simulate."""

import numpy as np
import pytest

from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts import sim as sim_contract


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
    sim = sim_contract.read(out)
    design = design_contract.read(pavilion)
    assert rc == 0 and sim.converged, sim.stages
    assert len(sim.nodes) == len(design.connections)
    # the supports hold: anchored screws sit at their support points
    nodes = sim.node_by_connection
    for s in design.supports:
        assert np.linalg.norm(nodes[s.connection].point - s.point) < 1e-3
    # the deployed grid stays near its design surface: well within a lamella width on average
    assert sim.deviation.mean < 0.5 * design.lamella.width
    assert not sim.breaking


def test_demo_step_returns_files_and_figures(pavilion, tmp_path):
    from egg.sim import demo_step

    calls = []
    res = demo_step(tmp_path, pavilion, lambda step, done, total: calls.append(step))
    assert res["figures"]["converged"] is True
    assert sim_contract.read(tmp_path / res["sim.json"]).converged
    assert len(res["pictures"]) == 2
    for pic in res["pictures"]:
        assert (tmp_path / pic).stat().st_size > 10_000
    assert calls
