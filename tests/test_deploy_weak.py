"""Issue 15 end to end on rendered photos: few supports in view and a camera calibration 5 %
off in focal length with k1 off by 0.15. The check must say at the top that its registration
is weak (and what to photograph), refine the camera from the photos, never call a node ok or
off against the truth, and give pushes that bring every off node within tolerance."""

import numpy as np
import pytest

from deploy_assist import synthetic as S
from deploy_assist.check import Photo, check
from deploy_assist.report import to_report, write_report
from deploy_assist.targets import target_from_design
from egg.contracts.camera import CameraModel
from egg.contracts.design import cylinder_grid

TAG, TOL = 0.05, 0.01


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    design = cylinder_grid(tmp_path_factory.mktemp("design"), n_members=6, width=1.0, radius=1.5, thickness=0.003)
    rng = np.random.default_rng(4)
    supports = [s.connection for s in design.supports]
    normal = {c.id: np.array(c.normal) for c in design.connections}
    disp = {c.id: (rng.normal(0, 0.0015, 3) if c.id not in supports else np.zeros(3)) for c in design.connections}
    inner = [c.id for c in design.connections if c.id not in supports]
    for c in inner[4:6]:
        disp[c] = -0.03 * normal[c]  # neighbours that buckled down
    disp[inner[-3]] = np.array([0.0, 0.022, 0.0])  # one node pushed sideways
    visible = supports[:2]
    scene = S.deployed_scene(design, disp, tag_size=TAG, tag_offset=0.0015)
    hidden = {k for k, c in enumerate(scene.ids) if c in supports and c not in visible}
    scene.patches = [p for k, p in enumerate(scene.patches) if k not in hidden]
    cam = S.phone_camera(1200, 900)
    images = S.photos(scene, cam, S.viewpoints(5, scene.nodes.mean(axis=0), 1.5, elevation_deg=55))
    wrong = CameraModel(cam.K * np.array([[1.05, 1, 1], [1, 1.05, 1], [1, 1, 1]]),
                        np.asarray(cam.dist) + [-0.15, 0, 0, 0, 0], cam.image_size)
    return design, disp, visible, supports, cam, wrong, images


def test_few_supports_and_a_wrong_calibration(site, tmp_path):
    design, disp, visible, supports, cam, wrong, images = site
    res = check([Photo(f"p{i}.jpg", im) for i, im in enumerate(images)], target_from_design(design), wrong,
                tag_size=TAG, tag_offset=0.0015, tolerance=TOL)
    # the camera is refined from the photos, towards the truth, and that is a warning
    cal = res.reconstruction.calibration
    assert cal["refined"] and cal["focal"] == pytest.approx(cam.K[0, 0], rel=0.01)
    assert cal["k1"] == pytest.approx(cam.dist[0], abs=0.03)
    assert res.reconstruction.rms_px < 0.6
    # the weak registration is the first thing said, with the supports to photograph
    assert not res.registration.sound and res.registration.method == "design-shape-robust"
    first = res.warnings[0]
    assert first.startswith("Weak registration") and str(supports[-1]) in first and "photograph supports" in first
    assert any("disagree with the calibration" in w for w in res.warnings)
    errs, called = [], 0
    for c, r in res.nodes.items():
        if r.measured is None:
            continue
        errs.append(np.linalg.norm(r.deviation - disp[c]))
        v = r.verdict(TOL)
        truth = np.linalg.norm(disp[c])
        assert not (v == "ok" and truth > TOL) and not (v == "off" and truth < TOL), (c, v, truth, r.uncertainty)
        called += v in ("ok", "off")
        if v == "off":  # the push in the site frame brings it within tolerance
            assert np.linalg.norm(disp[c] + r.push) < TOL / 2
    assert np.sqrt(np.mean(np.square(errs))) < 0.002
    assert called >= 0.6 * len(errs)  # honest, not uselessly shy
    rep = to_report(res)
    doc = rep.to_dict()
    assert doc["warnings"] == res.warnings and doc["registration"]["sound"] is False
    assert doc["registration"]["sigma_max"] > 0 and doc["calibration"]["refined"]
    assert not rep.all_good  # exit 1
    assert any(a["kind"] == "bump" and "lift here first" in a["text"] for a in doc["actions"])
    # the page says it first, above the crew's list
    write_report(res, tmp_path / "r", photos=False)
    page = (tmp_path / "r" / "index.html").read_text()
    assert page.index("Weak registration") < page.index("What to do")
