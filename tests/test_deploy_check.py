"""End-to-end deployment check on rendered photos of a perturbed grid with known truth."""

import dataclasses

import cv2
import numpy as np
import pytest

from deploy_assist import synthetic as S
from deploy_assist.check import Photo, check
from deploy_assist.registration import register
from deploy_assist.report import to_report, write_report
from deploy_assist.targets import load_target, target_from_design
from egg.contracts import design as design_contract
from egg.contracts import report as report_contract
from egg.contracts import sim as sim_contract
from egg.contracts.design import cylinder_grid
from egg.errors import EggValueError
from egg.fit import fit
from egg.sim import run_simulate

TAG, OFFSET, TOL = 0.05, 0.004, 0.01


def _normal(design, c):
    return np.array(design.connection_by_id[c].normal)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    # an exact grid on a cylinder (5 x 5 nodes 0.2 m apart, 0.1 m sag), through the design contract
    design = cylinder_grid(tmp_path_factory.mktemp("design"), n_members=5, width=0.8, radius=1.5, thickness=0.003)
    # two neighbours along member 1 pushed up together (a wrong-way bump), one node sideways,
    # one node just inside the tolerance
    disp = {6: 0.025 * _normal(design, 6), 7: 0.03 * _normal(design, 7), 13: np.array([0.0, 0.02, 0.0]),
            16: -0.006 * _normal(design, 16)}
    Rr = cv2.Rodrigues(np.array([0.04, -0.03, 0.5]))[0]
    scene = S.deployed_scene(design, disp, tag_size=TAG, tag_offset=OFFSET, rigid=(Rr, np.array([0.3, -0.2, 0.1])))
    cam = S.phone_camera(1200, 900)
    poses = S.viewpoints(5, scene.nodes.mean(axis=0), 1.25)
    images = S.photos(scene, cam, poses)
    return design, disp, scene, cam, images


def _run(site, images=None, **kw):
    design, disp, scene, cam, imgs = site
    imgs = imgs if images is None else images
    photos = [Photo(f"p{i}.jpg", im) for i, im in enumerate(imgs)]
    return check(photos, target_from_design(design), cam, tag_size=TAG, tag_offset=OFFSET, tolerance=TOL, **kw)


def test_recovered_deviations_and_verdicts(site, tmp_path):
    design, disp, scene, cam, images = site
    res = _run(site)
    assert res.reconstruction.mode == "bundle"
    assert res.registration.method.startswith("supports-ransac")
    assert res.registration.scale == pytest.approx(1.0, abs=0.003)
    errs = []
    for c, r in res.nodes.items():
        truth = disp.get(c, np.zeros(3))
        assert r.measured is not None, r.reason
        errs.append(r.deviation - truth)
        expect = "off" if np.linalg.norm(truth) > TOL else "ok"
        assert r.verdict(TOL) == expect, (c, r.deviation, truth)
        assert 0 < r.uncertainty < 0.005
    rms = np.sqrt(np.mean(np.sum(np.square(errs), axis=1)))
    assert rms < 0.002
    # normal parts: signs and sizes of the pushed nodes
    for c, r in res.nodes.items():
        assert r.normal_deviation == pytest.approx(disp.get(c, np.zeros(3)) @ _normal(design, c), abs=0.003)
    assert res.nodes[7].normal_deviation > 0 > res.nodes[16].normal_deviation
    # the bump of neighbours 6 and 7 (consecutive on member 1) is flagged, and comes first
    assert res.bumps and res.bumps[0]["nodes"] == [6, 7] and res.bumps[0]["direction"] == "too high"
    texts = [a["text"] for a in res.actions]
    assert texts[0].startswith("region of nodes 6, 7 bulged up the wrong way: press down here first, at node 7")
    # the bump's nodes get no pushes of their own; the others: plumb and horizontal parts in the
    # site frame (x east, y north, z up), largest first, which applied bring the node back
    node_actions = [a for a in res.actions if a["kind"] == "node"]
    assert [a["connection"] for a in node_actions] == [13]
    assert node_actions[0]["text"].startswith("node 13: push 20 mm south")
    for a in res.actions:
        after = disp.get(a["connection"], np.zeros(3)) + np.array(a["push"])
        assert np.linalg.norm(after) < 0.003
    up = float(-disp[7] @ [0, 0, 1])
    assert f"push down {abs(up) * 1000:.0f} mm (plumb)" in texts[0]
    # the report follows the contract and reads back through it unchanged
    rep = write_report(res, tmp_path / "report")
    path = tmp_path / "report" / "report.json"
    doc = rep.to_dict()
    assert doc["schema"] == "egg.deploy/1" and path.is_file()
    again = report_contract.read(path)
    assert again.to_dict() == {**doc, "toolkit": again.toolkit} and again.summary == rep.summary
    assert not again.all_good and again.summary["off"] == 3
    assert (tmp_path / "report" / "index.html").is_file() and (tmp_path / "report" / "deviation_map.png").is_file()
    assert len(list((tmp_path / "report" / "photos").glob("*.jpg"))) == len(images)
    keys = {"connection", "tag", "measured", "target", "deviation", "distance", "normal_deviation", "uncertainty",
            "views", "verdict"}
    assert all(keys <= set(n) for n in doc["nodes"])
    assert {"method", "rotation", "translation", "scale", "rms", "used"} <= set(doc["registration"])


def test_single_photo_quick_mode_states_lower_accuracy(site):
    design, disp, scene, cam, images = site
    res = _run(site, images[:1])
    assert res.reconstruction.mode == "single-photo"
    assert any(w.startswith("Single photo") for w in res.warnings)
    measured = [r for r in res.nodes.values() if r.measured is not None]
    assert len(measured) == len(res.photos[0].used) >= 8
    err = [np.linalg.norm(r.deviation - disp.get(r.connection, np.zeros(3))) for r in measured]
    assert np.median(err) < 0.01  # cm-level, not mm-level
    # no planar flips: every measured tag normal agrees with the truth
    for t, e in res.reconstruction.tags.items():
        assert res.registration.rotate(e.normal) @ _normal(design, t) > np.cos(np.radians(10))
    assert all(np.isfinite(r.uncertainty) for r in measured)


def test_registration_survives_one_bad_support():
    rng = np.random.default_rng(0)
    target = {i: rng.uniform(-1, 1, 3) for i in range(30)}
    R = cv2.Rodrigues(np.array([0.2, -0.1, 0.7]))[0]
    t = np.array([1.0, 2.0, -0.5])
    measured = {i: R.T @ (p - t) for i, p in target.items()}  # target = R m + t
    measured[3] = measured[3] + np.array([0.05, 0, 0])  # a slipped support
    reg = register(measured, target, supports=[0, 1, 2, 3, 4, 5], inlier_tol=0.01)
    assert reg.outliers == [3]
    assert np.allclose(reg.R, R, atol=1e-9) and np.allclose(reg.t, t, atol=1e-9)
    # a reconstruction 0.5 % too small (corner bias) is rescaled on the supports, and flagged
    # only beyond 2 %; with three supports the fit stays rigid
    small = {i: 0.995 * p for i, p in measured.items()}
    reg = register(small, target, supports=[0, 1, 2, 3, 4, 5], inlier_tol=0.01, with_scale=True)
    assert reg.scale == pytest.approx(1 / 0.995, rel=1e-9) and reg.outliers == [3] and reg.note.count("%") == 0
    assert np.allclose(reg.apply(np.array([small[7]])), target[7], atol=1e-9)
    wrong = {i: 0.95 * p for i, p in measured.items()}
    assert "too small" in register(wrong, target, supports=[0, 1, 2, 4, 5], with_scale=True, inlier_tol=0.01).note
    assert register(small, target, supports=[0, 1, 2], with_scale=True).scale == 1.0
    # closed form: the toolkit's fit of an exact rotation returns it
    src = np.array(list(measured.values()))[:6]
    f = fit(src, src @ R.T + t)
    assert np.allclose(f.rotation, R) and f.scale == 1.0


def test_schur_covariance_equals_the_dense_inverse():
    import scipy.sparse

    from deploy_assist.reconstruction import tag_covariances

    rng = np.random.default_rng(2)
    nc, T = 12, 5
    rows = []
    for cam in range(2):  # each observation row block touches one camera and one tag
        for k in range(T):
            blk = np.zeros((8, nc + 6 * T))
            blk[:, 6 * cam: 6 * cam + 6] = rng.normal(size=(8, 6))
            blk[:, nc + 6 * k: nc + 6 * k + 6] = rng.normal(size=(8, 6))
            rows.append(blk)
    J = np.vstack(rows)
    dense = np.linalg.inv(J.T @ J)
    blocks = tag_covariances(scipy.sparse.csr_matrix(J), nc, T)
    for k in range(T):
        assert np.allclose(blocks[k], dense[nc + 6 * k: nc + 6 * k + 6, nc + 6 * k: nc + 6 * k + 6])


def test_target_from_sim_json_replaces_the_design_points(site, tmp_path):
    design, disp, scene, cam, images = site
    design_contract.write(tmp_path / "design.json", design)
    sim = run_simulate(tmp_path / "design.json", points=20)  # the real writer, about 0.4 s
    # the same document, as if the simulation had predicted exactly the deployed shape: every
    # node is then on target
    exact = tuple(dataclasses.replace(n, point=np.array(design.connection_by_id[n.connection].point)
                                      + disp.get(n.connection, np.zeros(3)),
                                      normal=design.connection_by_id[n.connection].normal) for n in sim.nodes)
    sim_contract.write(tmp_path / "sim.json", dataclasses.replace(sim, nodes=exact))
    target = load_target(tmp_path / "design.json", tmp_path / "sim.json")
    assert target.target_ref.path == str(tmp_path / "sim.json") and target.design_ref.sha256
    assert target.thickness == sim.settings.thickness
    photos = [Photo(f"p{i}.jpg", im) for i, im in enumerate(images)]
    res = check(photos, target, cam, tag_size=TAG, tag_offset=OFFSET, tolerance=TOL)
    assert all(r.verdict(TOL) == "ok" for r in res.nodes.values())
    assert max(r.distance for r in res.nodes.values()) < 0.002
    assert res.actions == [] and res.bumps == [] and to_report(res).all_good
    # a sim.json that is not one, or lacks nodes of the design, is refused in one line
    with pytest.raises(EggValueError, match="not an egg.sim/1 document"):
        load_target(tmp_path / "design.json", tmp_path / "design.json")
    sim_contract.write(tmp_path / "sim2.json", dataclasses.replace(sim, nodes=sim.nodes[:-1]))
    with pytest.raises(EggValueError, match="sim.json has no nodes for connections \\[24\\]"):
        load_target(tmp_path / "design.json", tmp_path / "sim2.json")


def test_issue15_sound_registration_with_a_wrong_calibration_refines_it(site):
    """A calibration 5 % off in focal length and 0.15 off in k1: the bundle adjustment refines
    both from the photos, says so at the top, and the nodes stay within 2 mm."""
    design, disp, scene, cam, images = site
    wrong = dataclasses.replace(cam, K=cam.K * np.array([[0.95, 1, 1], [1, 0.95, 1], [1, 1, 1]]),
                                dist=np.asarray(cam.dist) + [-0.15, 0, 0, 0, 0])
    photos = [Photo(f"p{i}.jpg", im) for i, im in enumerate(images)]
    res = check(photos, target_from_design(design), wrong, tag_size=TAG, tag_offset=OFFSET, tolerance=TOL)
    assert res.registration.sound
    assert res.reconstruction.calibration["focal"] == pytest.approx(cam.K[0, 0], rel=0.01)
    assert any("disagree with the calibration" in w for w in res.warnings)
    errs = [r.deviation - disp.get(c, np.zeros(3)) for c, r in res.nodes.items()]
    assert np.sqrt(np.mean(np.sum(np.square(errs), axis=1))) < 0.002
    for c, r in res.nodes.items():
        truth = np.linalg.norm(disp.get(c, np.zeros(3)))
        assert r.verdict(TOL) in (("off", "borderline") if truth > TOL else ("ok", "borderline"))
