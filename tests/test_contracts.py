"""The contracts layer (issue 10): one reader per document, every problem reported at once, and
the builder's designs satisfying the method's conditions, checked independently."""

import json
import math

import numpy as np
import pytest

from egg.contracts import design as D
from egg.contracts import vectorjob as V
from egg.errors import EggFileError, EggValueError


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cyl")
    design = D.cylinder_grid(folder, n_members=5, notch_slack=0.004)
    D.write(folder / "design.json", design)
    return folder / "design.json"


def test_cylinder_grid_meets_conditions_i_and_ii(cylinder):
    d = D.read(cylinder)
    for m in d.members:
        # condition (i): the geodesic polyline on the cylinder is as long as the straight lamella
        polyline = float(np.sum(np.linalg.norm(np.diff(m.surface, axis=0), axis=1)))
        assert polyline == pytest.approx(m.length, rel=1e-3)
        assert float(np.linalg.norm(m.plane[1] - m.plane[0])) == pytest.approx(m.length, rel=1e-12)
        # every point of the polyline lies on the cylinder x^2 + (z + R)^2 = R^2
        r = np.hypot(m.surface[:, 0], m.surface[:, 2] + 0.35)
        assert np.allclose(r, 0.35, atol=1e-12)
    for c in d.connections:
        if c.boundary:  # condition (ii)
            assert np.allclose(c.s, c.s_plane, atol=1e-12)
    # notches cover exactly the inner connections' mismatch on family 1
    inner = [c for c in d.connections if not c.boundary]
    assert len(d.notches) == len(inner)
    for n in d.notches:
        c = d.connection_by_id[n.connection]
        k = c.index_of(n.member)
        assert (n.start, n.end) == pytest.approx((c.s_plane[k], c.s[k]))


def test_round_trip_is_field_for_field(cylinder):
    raw = json.loads(cylinder.read_text())
    again = D.read(cylinder).to_dict()
    assert again == raw


def test_mm_view_is_the_same_design_in_millimetres(cylinder):
    d = D.read(cylinder)
    mm = d.mm()
    assert mm.sha256 == d.source.sha256 and len(mm.members) == len(d.members)
    for m in d.members:
        assert mm.members[m.id].length_mm == pytest.approx(1000 * m.length)
    c = d.connections[7]
    assert mm.connections[c.id].s_plane_mm == pytest.approx(tuple(1000 * c.s_plane))
    assert mm.planar_angle(c.id) == pytest.approx(math.pi / 2)


def test_every_problem_is_reported_at_once(cylinder):
    raw = json.loads(cylinder.read_text())
    raw["members"][1]["surface"][3][0] = float("nan")      # NaN in a polyline
    raw["connections"][4]["members"] = [1, 999]            # a missing member
    raw["connections"][6]["s_plane"][0] = 0.5              # beyond the member's end (0.4 m)
    raw["supports"][0]["normal"] = [0, 0, 0]
    with pytest.raises(EggValueError) as err:
        D.from_dict(raw, "d.json")
    text = str(err.value)
    assert "\n" not in text and text.startswith("d.json: 6 problems")  # 4 + two members listing connection 4
    for part in ("members[1].surface holds 1 value", "names member 999",
                 "outside member", "supports[0].normal is zero", "regenerate it with `egg layout`"):
        assert part in text
    raw["members"][0]["id"] = "0"                          # a string id: references are not followed
    with pytest.raises(EggValueError, match=r"members\[0\].id is '0', not an integer id"):
        D.from_dict(raw, "d.json")


def test_positions_within_a_micrometre_of_the_end_are_on_the_member(cylinder):
    raw = json.loads(cylinder.read_text())
    raw["connections"][4]["s"][0] = 0.4 + 0.8e-6          # 0.8 um beyond a 0.4 m member: rounding
    D.from_dict(raw)
    raw["connections"][4]["s"][0] = 0.4 + 5e-6            # 5 um on the surface: a real error
    with pytest.raises(EggValueError, match="outside member"):
        D.from_dict(raw)


def test_planar_positions_may_overshoot_by_the_accepted_length_mismatch(cylinder):
    """The planar member equals the geodesic's length only to condition (i)'s accepted
    tolerance (2e-5 relative: 8 um on a 0.4 m member), so its end connection may lie that much
    beyond ``length``, and no more."""
    from egg.tolerances import tol

    raw = json.loads(cylinder.read_text())
    room = tol.fab_position + tol.length_rel_fallback * 0.4
    raw["connections"][4]["s_plane"][0] = 0.4 + 0.9 * room
    D.from_dict(raw)
    raw["connections"][4]["s_plane"][0] = 0.4 + 1.5 * room
    with pytest.raises(EggValueError, match="outside member"):
        D.from_dict(raw)


def test_issue12_planar_overshoot_follows_the_recorded_length_tolerance(cylinder):
    """A layout on a noisy mesh records condition (i)'s tolerance as max(relative L, absolute)
    with the mesh's noise as absolute; the reader allows that much beyond a member's end, no more."""
    from egg.tolerances import LengthTolerance, tol

    raw = json.loads(cylinder.read_text())
    raw.setdefault("checks", {})["length_tolerance"] = {"relative": 2e-5, "absolute": 1e-4}
    room = tol.fab_position + 1e-4  # 1e-4 m is more than 2e-5 of the 0.4 m member
    raw["connections"][4]["s_plane"][0] = 0.4 + 0.9 * room
    assert D.from_dict(raw).length_tolerance == LengthTolerance(2e-5, 1e-4)
    raw["connections"][4]["s_plane"][0] = 0.4 + 1.5 * room
    with pytest.raises(EggValueError, match="outside member"):
        D.from_dict(raw)
    raw["connections"][4]["s_plane"][0] = 0.4
    raw["checks"]["length_tolerance"] = {"relative": -1, "absolute": "0.1"}
    with pytest.raises(EggValueError, match=r"relative is -1, must not be negative.*absolute is '0.1', not a number"):
        D.from_dict(raw)


@pytest.mark.parametrize("content, message", [
    ("[1, 2]", "a JSON list"), ('{"schema": "egg.sim/1"}', "not an egg.design/1"),
    ('{"schema": "egg.design/2"}', "this toolkit reads 'egg.design/1'"), ("{", "not valid JSON"),
])
def test_wrong_documents_get_one_line(tmp_path, content, message):
    path = tmp_path / "x.json"
    path.write_text(content)
    with pytest.raises((EggValueError, EggFileError), match=message):
        D.read(path)
    with pytest.raises(EggFileError, match="no such file"):
        D.read(tmp_path / "missing.json")


def test_vector_job_round_trip_and_audit(tmp_path):
    square = np.array([[10, 10], [50, 10], [50, 30], [10, 30], [10, 10]], float)
    job = V.VectorJob("seg", (1000.0, 500.0), "poplar-plywood-3mm",
                      (V.Layer("CUT", "cut", (square,)),), align_marks_mm=((5.0, 5.0),))
    V.write(tmp_path / "j.json", job)
    back = V.read(tmp_path / "j.json")
    assert back.bounds_mm == (10.0, 10.0, 50.0, 30.0) and V.is_closed(back.layers[0].paths[0])
    assert back.align_marks_mm == ((5.0, 5.0),)
    raw = job.to_dict()
    raw["bed"] = [0, 500]
    raw["layers"][0]["paths"][0][1] = [float("nan"), 1]
    with pytest.raises(EggValueError, match="2 problems"):
        V.from_dict(raw)


def test_each_stage_writes_what_the_next_reads(tmp_path):
    """design -> simulate -> sim.json -> deploy target; design -> fab -> job.json -> vector jobs ->
    machine G-code: every document read back through the contract of the stage after it."""
    import fab
    import machines
    from deploy_assist.targets import load_target
    from egg.contracts import fabjob
    from egg.contracts import sim as sim_contract
    from egg.sim import run_simulate

    design = D.cylinder_grid(tmp_path, n_members=4, width=0.3, notch_slack=0.003)
    D.write(tmp_path / "design.json", design)
    run_simulate(tmp_path / "design.json", points=12, out=tmp_path / "sim.json", pictures=tmp_path / "sim-pictures")
    sim = sim_contract.read(tmp_path / "sim.json")
    assert sorted(sim.node_ids.tolist()) == sorted(c.id for c in design.connections)
    target = load_target(tmp_path / "design.json", tmp_path / "sim.json")
    simulated = dict(zip(sim.node_ids.tolist(), sim.node_points))
    assert np.allclose(target.points, [simulated[c] for c in target.ids.tolist()])  # the target is the simulation

    fab.run_fab(tmp_path / "design.json", tmp_path / "fab", stock="poplar-plywood-3mm")
    job = fabjob.read(tmp_path / "fab" / "job.json")
    assert job.design.sha256 == D.read(tmp_path / "design.json").source.sha256
    for seg in job.segments:
        vj = V.read(seg.vector)  # inside the job's folder, checked by the contract
        x0, y0, x1, y1 = vj.bounds_mm
        assert 0 <= x0 and 0 <= y0 and x1 <= vj.bed_mm[0] and y1 <= vj.bed_mm[1]
    gcode = machines.run_gcode(tmp_path / "fab" / "job.json", tmp_path / "machine")
    assert len(gcode["files"]) == len(job.segments)
