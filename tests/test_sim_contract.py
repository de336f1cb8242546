"""The sim.json and scaling.json contracts (egg.contracts.sim, egg.contracts.scaling): what the
simulator writes reads back unchanged, and a broken document is refused in one line that names
every problem."""

import json
import math

import numpy as np
import pytest

from egg.contracts import scaling as scaling_contract
from egg.contracts import sim as sim_contract
from egg.contracts.design import cylinder_grid
from egg.errors import EggValueError
from egg.sim import run_simulate
from egg.sim.scaling import run_case, summarise


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    design = cylinder_grid(tmp_path_factory.mktemp("cylinder"), n_members=3, points=21, notch_slack=0.004)
    return run_simulate(design, gravity=True, points=12)


def test_a_simulation_reads_back_unchanged(sim, tmp_path):
    path = sim_contract.write(tmp_path / "sim.json", sim)
    back = sim_contract.read(path)
    assert back.to_dict() == sim.to_dict()
    assert back.source.path == str(path) and len(back.source.sha256) == 64
    assert back.design is None  # simulated from a design made in memory
    # the arrays a deployment target takes, in one order
    assert back.node_points.shape == (9, 3) and back.node_normals.shape == (9, 3)
    assert list(back.node_ids) == [n.connection for n in back.nodes]
    assert np.allclose(back.node_points[4], back.node_by_connection[int(back.node_ids[4])].point)
    # the one inner connection slides in its 4 mm notch, padded by the notch tolerance
    (slide,) = back.sliding
    assert slide.bounds[1] - slide.bounds[0] == pytest.approx(0.004 + 2e-4, rel=1e-6)
    assert slide.bounds[0] <= slide.s <= slide.bounds[1]


def test_fields_beyond_the_contract_are_kept(sim, tmp_path):
    doc = sim.to_dict()
    doc["my_note"] = {"by": "a planning script"}
    path = tmp_path / "sim.json"
    path.write_text(json.dumps(doc))
    assert sim_contract.read(path).to_dict()["my_note"] == {"by": "a planning script"}


def test_a_broken_document_names_every_problem_in_one_line(sim, tmp_path):
    doc = sim.to_dict()
    doc["nodes"][0]["connection"] = "0"
    doc["nodes"][1]["point"] = [0.0, float("nan"), 0.0]
    doc["nodes"][2]["connection"] = doc["nodes"][3]["connection"]
    doc["settings"]["scale"] = -1
    doc["centerlines"]["left"] = []
    del doc["stress"]
    path = tmp_path / "sim.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError) as err:
        sim_contract.read(path)
    assert str(err.value) == f"{path}: 1 problem: lacks stress; re-run `egg simulate` on the design"
    doc["stress"] = []
    path.write_text(json.dumps(doc))
    with pytest.raises(EggValueError) as err:
        sim_contract.read(path)
    line = str(err.value)
    assert "\n" not in line and "5 problems" in line
    for words in ("nodes[0].connection is '0', not an integer id", "nodes[1].point holds 1 value(s) that are NaN",
                  f"nodes list connection {doc['nodes'][3]['connection']} twice", "settings.scale is -1",
                  "centerlines key 'left' is not a member id"):
        assert words in line


def test_another_document_is_refused(tmp_path):
    path = tmp_path / "design.json"
    path.write_text(json.dumps({"schema": "egg.design/1"}))
    with pytest.raises(EggValueError, match="not an egg.sim/1 document"):
        sim_contract.read(path)


def test_a_failed_case_is_written_as_null_and_read_as_nan(tmp_path):
    design = cylinder_grid(tmp_path, n_members=3, points=21)
    ok = run_case(design, "limewood", 1.0, False, points=12)
    failed = run_case(design, "limewood", 1.0, True, points=12, max_iter=1)
    from dataclasses import replace

    crashed = replace(ok, scale=2.0, gravity=True, converged=False, nrmse=math.nan, mean=math.nan, max=math.nan,
                      sigma_max=math.nan, status="failed: LinAlgError: singular")
    study = summarise([ok, failed, crashed], compare_at=1.0)
    path = scaling_contract.write(tmp_path / "scaling.json", study)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text  # standard JSON
    back = scaling_contract.read(path)
    assert back.to_dict() == study.to_dict()
    assert '"nrmse": null' in text
    assert [c.converged for c in back.cases] == [True, False, False]
    assert math.isnan(back.cases[2].nrmse)
    # a gravity run that did not converge is a failure of the solver, not a collapse (issue 13)
    assert back.material("limewood").collapse_factor is None
    assert back.material("limewood").unconverged == (1.0, 2.0)
    assert back.failed == back.cases[1:]
    assert back.csv().splitlines()[0] == ",".join(scaling_contract.COLUMNS)
    assert math.isfinite(back.cases[0].nrmse)


def test_collapse_is_a_converged_state_far_from_the_design_or_off_a_support(tmp_path):
    from dataclasses import replace

    design = cylinder_grid(tmp_path, n_members=3, points=21)
    ng = run_case(design, "limewood", 1.0, False, points=12)
    g = run_case(design, "limewood", 1.0, True, points=12)
    assert ng.converged and g.converged and not g.lost_support
    assert 0 <= g.support_gap < 1e-3  # the supports hold: far below a lamella thickness
    rows = [ng, g]
    for f, nrmse, lost in ((2.0, g.nrmse, True), (3.0, 4 * ng.nrmse, False)):
        rows += [replace(ng, scale=f), replace(g, scale=f, nrmse=nrmse, lost_support=lost)]
    rows += [replace(ng, scale=4.0), replace(g, scale=4.0, converged=False, status="iteration limit reached")]
    study = summarise(rows, compare_at=1.0)
    m = study.material("limewood")
    assert m.collapse_factor == 2.0  # off a support at f = 2, far from the design at f = 3
    assert m.unconverged == (4.0,)
    assert scaling_contract.read(scaling_contract.write(tmp_path / "s.json", study)).to_dict() == study.to_dict()
    assert summarise(rows[:2] + rows[4:6], compare_at=1.0).material("limewood").collapse_factor == 3.0
