"""Corner accuracy of the tag detectors, measured on rendered photos whose truth is exact."""

import numpy as np
import pytest

from deploy_assist.camera_model import project
from deploy_assist.detection import TagDetector, refine_corners_by_edges
from deploy_assist.render import look_at, render, tag_corners_world, tag_patch
from deploy_assist.synthetic import tag_rotation
from egg.contracts.camera import CameraModel


@pytest.fixture(scope="module")
def shot():
    rng = np.random.default_rng(5)
    K = np.array([[1000.0, 0, 399.5], [0, 1000.0, 299.5], [0, 0, 1]])
    cam = CameraModel(K, [0.05, -0.02, 0, 0, 0], (800, 600))
    patches, truth = [], {}
    for i in range(12):
        c = np.array([(i % 4 - 1.5) * 0.15, (i // 4 - 1) * 0.15, 0.0])
        n = np.array([0, 0, 1.0]) + rng.normal(0, 0.2, 3)
        R = tag_rotation(n / np.linalg.norm(n), [np.cos(i), np.sin(i), 0])
        patches.append(tag_patch(i, 0.04, c, R))
        truth[i] = tag_corners_world(0.04, c, R)
    Rc, tc = look_at([0.1, -0.2, 1.2], [0, 0, 0], up=[0, 1, 0])
    img = render(patches, cam, Rc, tc, blur_sigma=0.8, noise_sigma=0.01, rng=rng)
    px = {i: project(truth[i] @ Rc.T + tc, K, cam.dist) for i in truth}
    return img, px


def _errors(dets, px):
    err, inward = [], []
    for d in dets:
        t = px[d.tag]
        e = d.corners - t
        out = (t - t.mean(axis=0)) / np.linalg.norm(t - t.mean(axis=0), axis=1, keepdims=True)
        err.append(e)
        inward.append(-(e * out).sum(axis=1))
    return np.array(err), np.array(inward)


def test_opencv_contour_corners_sit_inside_and_the_edge_refit_removes_the_bias(shot):
    img, px = shot
    raw = TagDetector("opencv", refine_edges=False).detect(img)
    fine = TagDetector("opencv").detect(img)
    assert len(raw) == len(fine) == 12
    e_raw, in_raw = _errors(raw, px)
    e_fine, in_fine = _errors(fine, px)
    # the documented inward bias of contour corners (0.25-0.6 px)
    assert in_raw.mean() > 0.2
    assert abs(in_fine.mean()) < 0.05
    assert np.sqrt((e_fine**2).sum(-1).mean()) < 0.2 < np.sqrt((e_raw**2).sum(-1).mean())


def test_pupil_backend_corners_match_opencv_convention(shot):
    pytest.importorskip("pupil_apriltags")
    img, px = shot
    dets = TagDetector("pupil").detect(img)
    assert len(dets) >= 10
    err, inward = _errors(dets, px)
    assert abs(inward.mean()) < 0.1
    assert np.sqrt((err**2).sum(-1).mean()) < 0.25


def test_refit_keeps_exact_corners_of_an_axis_aligned_square():
    # a black 40 px square with a white rim on grey, corners at known half-pixel positions
    img = np.full((120, 120), 128, np.uint8)
    img[20:100, 20:100] = 255
    img[30:90, 30:90] = 0
    true = np.array([[29.5, 29.5], [89.5, 29.5], [89.5, 89.5], [29.5, 89.5]])
    start = true + np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * 0.8  # 0.8 px inside, like contours
    out = refine_corners_by_edges(img, start[None])[0]
    assert np.abs(out - true).max() < 0.05


def test_unknown_backend_is_a_clear_error():
    from egg.errors import EggValueError

    with pytest.raises(EggValueError, match="backend"):
        TagDetector("magic")
