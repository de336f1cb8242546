"""The design.json path: model, sim.json, deviation, stress, the paper's scaling trends, CLI."""

import json

import numpy as np
import pytest

from egg.cli import main
from egg.sim.deviation import deviation_stats, surface_distances
from egg.sim.model import from_design
from egg.sim.simulate import sim_document, simulate
from egg.sim.synthetic import cylinder_design


@pytest.fixture(scope="module")
def design():
    return cylinder_design(n_members=5, points=31, notch_slack=0.005)


def _nrmse(design, **kw):
    out = simulate(design, points=25, **kw)
    assert out.converged, out.stages
    return sim_document(out)["deviation"]["nrmse"]


def test_model_counts_and_anchors(design):
    gm = from_design(design, points=25)
    system = gm.structure.build()
    assert len(system.rod_vertices) == len(design["members"])
    assert len(system.connections["ends"]) == len(design["connections"])
    assert int((system.ends["u_dof"] >= 0).sum()) == len(design["notches"])
    # every support and corner anchors both lamellas at the screw
    assert len(system.anchors["end"]) == 2 * len(gm.settings["anchored_connections"])
    for c in (0, 4, 20, 24):
        assert c in gm.settings["anchored_connections"]


def test_sim_json_fields(design):
    out = simulate(design, gravity=True, points=25)
    doc = sim_document(out)
    json.dumps(doc)  # plain JSON
    assert doc["schema"] == "egg.sim/1" and doc["converged"] is True
    assert {n["connection"] for n in doc["nodes"]} == {c["id"] for c in design["connections"]}
    assert set(doc["centerlines"]) == {str(m["id"]) for m in design["members"]}
    for n in doc["nodes"]:
        assert abs(np.linalg.norm(n["normal"]) - 1) < 1e-3
        assert n["gap"] < 1e-4
    # screws hold the two lamellas one thickness apart, on the design's side of the surface
    c = design["connections"][12]
    node = next(n for n in doc["nodes"] if n["connection"] == 12)
    assert np.dot(node["normal"], c["normal"]) > 0.99
    assert doc["settings"]["gravity"][2] < 0
    # centrelines sit h/2 off the surface; the mid-surface between the families sits on it
    h = design["lamella"]["thickness"]
    assert doc["deviation"]["mean"] > 0.4 * h
    assert doc["deviation_midsurface"]["mean"] < doc["deviation"]["mean"]
    assert all(s["strength"] == 40e6 for s in doc["stress"])


def test_bending_stress_matches_E_kappa_h_over_2_on_the_cylinder(design):
    # lamellas at 45 degrees on a cylinder of radius R have normal curvature 1/(2R)
    out = simulate(design, points=25)
    doc = sim_document(out)
    sec = out.model.section
    R = 0.35
    expected = sec.E / (2 * R) * sec.thickness / 2
    inner = [s["sigma_max"] for s in doc["stress"]]
    assert np.median(inner) == pytest.approx(expected, rel=0.25)


def test_without_gravity_scaling_leaves_nrmse_unchanged(design):
    a, b = _nrmse(design, scale=1.0), _nrmse(design, scale=4.0)
    assert b == pytest.approx(a, rel=1e-5)


def test_with_gravity_nrmse_grows_with_scale(design):
    values = [_nrmse(design, scale=f, gravity=True) for f in (1.0, 3.0, 6.0)]
    assert values[0] < values[1] < values[2]
    assert values[0] >= _nrmse(design, scale=1.0) * (1 - 1e-9)


def test_at_f5_poplar_plywood_beats_birch_plywood(design):
    poplar = _nrmse(design, scale=5.0, gravity=True, material="poplar-plywood")
    birch = _nrmse(design, scale=5.0, gravity=True, material="birch-plywood")
    assert poplar < birch


def test_deviation_of_points_offset_from_a_plane():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    pts = np.array([[0.2, 0.3, 0.01], [0.7, 0.6, -0.03], [0.5, 0.5, 0.0]])
    d = surface_distances(pts, v, f)
    assert np.allclose(d, [0.01, 0.03, 0.0])
    st = deviation_stats(d, scale=2.0)
    assert st["nrmse"] == pytest.approx(np.sqrt(np.mean(d**2)) / 2)
    assert st["max"] == pytest.approx(0.03)


def test_cli_simulate_writes_sim_json_and_pictures(design, tmp_path, capsys):
    path = tmp_path / "design.json"
    path.write_text(json.dumps(design))
    out = tmp_path / "run" / "sim.json"
    rc = main(["simulate", str(path), "--gravity", "--scale", "2", "--points", "20", "--out", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["converged"] and doc["settings"]["scale"] == 2.0
    assert doc["design"]["sha256"] and len(doc["design"]["sha256"]) == 64
    assert (tmp_path / "run" / "deviation.png").stat().st_size > 10_000
    assert (tmp_path / "run" / "stress.png").stat().st_size > 10_000
    assert "converged" in capsys.readouterr().out


def test_cli_bad_input_exits_2_and_writes_nothing(design, tmp_path, capsys):
    out = tmp_path / "sim.json"
    assert main(["simulate", str(tmp_path / "missing.json"), "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "d.json"
    bad.write_text(json.dumps({"schema": "egg.design/1", "members": []}))
    assert main(["simulate", str(bad), "--out", str(out)]) == 2
    good = tmp_path / "design.json"
    good.write_text(json.dumps(design))
    assert main(["simulate", str(good), "--material", "unobtainium", "--out", str(out)]) == 2
    assert "unknown material" in capsys.readouterr().err
    assert not out.exists()


def test_deploying_from_the_flat_grid_reaches_the_surface_started_equilibrium():
    d = cylinder_design(n_members=4, points=21, radius=0.6)
    flat = simulate(d, init="flat", points=16)
    surf = simulate(d, init="surface", points=16)
    assert flat.converged and flat.continuation_complete
    assert [s["stage"] for s in flat.stages][:2] == ["flat grid, supports at their start",
                                                     "deploying: supports 12% of the way"]
    assert flat.result.energy == pytest.approx(surf.result.energy, rel=1e-8)
    assert np.allclose(flat.result.positions(), surf.result.positions(), atol=1e-5)
