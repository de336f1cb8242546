"""The design.json path: model, sim.json, deviation, stress, the paper's scaling trends, CLI."""

import json

import numpy as np
import pytest

from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts import sim as sim_contract
from egg.contracts.design import cylinder_grid
from egg.sim import run_simulate
from egg.sim.deviation import deviation_stats, surface_distances
from egg.sim.document import sim_document
from egg.sim.model import from_design
from egg.sim.simulate import simulate


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    return cylinder_grid(tmp_path_factory.mktemp("cylinder"), n_members=5, points=31, notch_slack=0.005)


@pytest.fixture(scope="module")
def design_file(design, tmp_path_factory):
    return design_contract.write(tmp_path_factory.mktemp("design") / "design.json", design)


def _nrmse(design, **kw):
    out = simulate(design, points=25, **kw)
    assert out.converged, out.stages
    return sim_document(out).deviation.nrmse


def test_model_counts_and_anchors(design):
    gm = from_design(design, points=25)
    system = gm.structure.build()
    assert len(system.rod_vertices) == len(design.members)
    assert len(system.connections["ends"]) == len(design.connections)
    assert int((system.ends["u_dof"] >= 0).sum()) == len(design.notches) == 9
    # every support and corner anchors both lamellas at the screw
    assert len(system.anchors["end"]) == 2 * len(gm.anchored)
    for c in (0, 4, 20, 24):
        assert c in gm.anchored
    # the notch slots span from..to padded by the design's notch tolerance (1e-4 m)
    lo, hi = system.ends["lo"], system.ends["hi"]
    sliding = system.ends["u_dof"] >= 0
    edge = gm.structure.rods[0].rest_lengths[0]  # every member has the same length and edges
    assert np.allclose((hi - lo)[sliding] * edge, 0.005 + 2 * design.notch_tolerance, rtol=1e-6)


def test_sim_json_fields_and_read_back(design_file, tmp_path):
    path = tmp_path / "sim.json"
    sim = run_simulate(design_file, gravity=True, points=25, out=path)
    doc = json.loads(path.read_text())  # plain JSON, the contract's fields
    assert doc["schema"] == "egg.sim/1" and doc["converged"] is True
    for key in ("design", "iterations", "energy", "settings", "nodes", "centerlines", "deviation", "stress"):
        assert key in doc
    assert doc["design"]["path"] == str(design_file) and len(doc["design"]["sha256"]) == 64
    back = sim_contract.read(path)
    assert back.to_dict() == sim.to_dict()
    design = design_contract.read(design_file)
    assert set(back.node_ids) == {c.id for c in design.connections}
    assert set(back.centerlines) == {m.id for m in design.members}
    assert np.allclose(np.linalg.norm(back.node_normals, axis=1), 1)
    assert all(n.gap < 1e-4 for n in back.nodes)
    # screws hold the two lamellas one thickness apart, on the design's side of the surface
    c = design.connection_by_id[12]
    assert np.dot(back.node_by_connection[12].normal, c.normal) > 0.99
    assert back.settings.gravity[2] < 0
    # centrelines sit h/2 off the surface; the mid-surface between the families sits on it
    h = design.lamella.thickness
    assert back.deviation.mean > 0.4 * h
    assert back.deviation_midsurface.mean < back.deviation.mean
    assert all(s.strength == 40e6 for s in back.stress)


def test_bending_stress_matches_E_kappa_h_over_2_on_the_cylinder(design):
    # lamellas at 45 degrees on a cylinder of radius R have normal curvature 1/(2R)
    # (screws and supports add local bending: the peaks lie above, the typical vertex on it)
    from egg.sim.stress import vertex_stress

    out = simulate(design, points=25)
    sim = sim_document(out)
    sec = out.model.section
    R = 0.35
    expected = sec.E / (2 * R) * sec.thickness / 2
    sigma = vertex_stress(out.system, out.result.z, out.result.frames)
    inner = {m.id for m in design.members if not m.boundary}
    for r, mid in enumerate(out.model.member_ids):
        v0, k = out.system.rod_vertices[r]
        if mid in inner:
            assert np.median(sigma[v0 + 1:v0 + k - 1]) == pytest.approx(expected, rel=0.06)
    assert all(s.sigma_max >= 0.95 * expected for s in sim.stress)


def test_without_gravity_scaling_leaves_nrmse_unchanged(design):
    a, b = _nrmse(design, scale=1.0), _nrmse(design, scale=4.0)
    assert b == pytest.approx(a, rel=1e-9)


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


def test_cli_simulate_writes_sim_json_and_pictures(design_file, tmp_path, capsys):
    out = tmp_path / "run" / "sim.json"
    rc = main(["simulate", str(design_file), "--gravity", "--scale", "2", "--points", "20", "--out", str(out)])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["converged"] and doc["settings"]["scale"] == 2.0
    assert doc["design"]["sha256"] and len(doc["design"]["sha256"]) == 64
    assert doc["pictures"] == {"deviation": "sim-pictures/deviation.png", "stress": "sim-pictures/stress.png"}
    assert (tmp_path / "run" / "sim-pictures" / "deviation.png").stat().st_size > 10_000
    assert (tmp_path / "run" / "sim-pictures" / "stress.png").stat().st_size > 10_000
    assert "converged" in capsys.readouterr().out


def test_cli_bad_input_exits_2_and_writes_nothing(design_file, tmp_path, capsys):
    out = tmp_path / "sim.json"
    assert main(["simulate", str(tmp_path / "missing.json"), "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "d.json"
    bad.write_text(json.dumps({"schema": "egg.design/1", "members": []}))
    assert main(["simulate", str(bad), "--out", str(out)]) == 2
    assert main(["simulate", str(design_file), "--material", "unobtainium", "--out", str(out)]) == 2
    assert "unknown material" in capsys.readouterr().err
    assert not out.exists()


def test_the_surface_is_reloaded_from_the_file_the_design_records(design, design_file):
    gm = from_design(design_contract.read(design_file), points=25)
    assert len(gm.surface_vertices) == design.surface.vertices
    assert len(gm.surface_faces) == design.surface.faces
    # every vertex of the recorded mesh lies on the cylinder of radius 0.35 (axis y, crown z = 0)
    x, z = gm.surface_vertices[:, 0], gm.surface_vertices[:, 2] + 0.35
    assert np.allclose(np.hypot(x, z), 0.35, atol=1e-9)


def test_deploying_from_the_flat_grid_reaches_the_surface_started_equilibrium(tmp_path):
    d = cylinder_grid(tmp_path, n_members=4, points=21, radius=0.6)
    flat = simulate(d, init="flat", points=16)
    surf = simulate(d, init="surface", points=16)
    assert flat.converged and flat.continuation_complete
    # the paper's path: two corners pulled apart, then the supports fixed, then the exact solve
    assert [s.stage for s in flat.stages] == ["deploying: two corners pulled: 100% of the way",
                                              "fixing the supports: 100% of the way", "anchored, no gravity"]
    assert flat.result.energy == pytest.approx(surf.result.energy, rel=1e-8)
    assert np.allclose(flat.result.positions(), surf.result.positions(), atol=1e-5)


def test_default_start_deploys_from_flat_above_the_papers_friction_and_records_the_path(tmp_path):
    from egg.sim.document import sim_document
    from egg.sim.simulate import start_of

    d = cylinder_grid(tmp_path, n_members=4, points=21, radius=0.6, notch_slack=0.01)
    assert start_of("auto", 0.1, d) == "surface" and start_of("auto", 0.2, d) == "flat"
    assert start_of("surface", 1.0, d) == "surface"
    free = {init: simulate(d, init=init, points=16, friction=0.0) for init in ("surface", "flat")}
    stuck = simulate(d, points=16, friction="stuck")  # the default start: auto
    assert stuck.init == "flat" and stuck.converged
    sim = sim_document(stuck)
    assert sim.settings.init == "flat"
    assert [s.stage for s in sim.stages][0] == "deploying: two corners pulled: 100% of the way"
    assert sim.stages[-1].stage == "anchored, no gravity" and sim.stages[-1].converged
    # without friction the path does not matter: the deployed state is the surface-started one
    a, b = free["surface"], free["flat"]
    assert a.converged and b.converged and a.init == "surface" and b.init == "flat"
    assert np.max(np.linalg.norm(a.result.positions() - b.result.positions(), axis=1)) < 1e-4


def test_a_warm_start_from_an_earlier_state_reaches_the_same_equilibrium_in_fewer_iterations(tmp_path):
    from egg.errors import EggValueError

    d = cylinder_grid(tmp_path, n_members=4, points=21, radius=0.6)
    cold = simulate(d, points=16, gravity=True)
    assert cold.converged
    # the same design a little changed (a stiffer material): warm-started from the first state
    fresh = simulate(d, points=16, gravity=True, material="birch-plywood")
    warm = simulate(d, points=16, gravity=True, material="birch-plywood", initial=cold.result)
    assert warm.converged and warm.init == "warm" and warm.stages[0].stage == "gravity, from the warm start"
    assert warm.iterations < fresh.iterations
    assert np.max(np.abs(warm.result.positions() - fresh.result.positions())) < 1e-6
    other = cylinder_grid(tmp_path / "other", n_members=3, points=21)
    with pytest.raises(EggValueError, match="warm start has"):
        simulate(other, points=16, initial=cold.result)
