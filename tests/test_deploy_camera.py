"""The camera model against OpenCV's own projection, and camera.json handling."""

import json

import cv2
import numpy as np
import pytest

from deploy_assist.camera_model import project, undistort_pixels
from deploy_assist.reconstruction import rodrigues
from egg.contracts import camera as camera_contract
from egg.contracts.camera import CameraModel
from egg.errors import EggFileError, EggValueError


def test_projection_matches_cv2_projectPoints_and_inverts():
    rng = np.random.default_rng(0)
    K = np.array([[2900.0, 0, 2006.3], [0, 2900.0, 1494.4], [0, 0, 1]])
    dist = np.array([0.08, -0.15, 0.0005, -0.0003, 0.05])
    X = rng.uniform([-1.5, -1, 2], [1.5, 1, 4], (200, 3))
    ours = project(X, K, dist)
    ref, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, dist)
    assert np.abs(ours - ref.reshape(-1, 2)).max() < 1e-9
    back = undistort_pixels(ours, K, dist)
    assert np.abs(back - X[:, :2] / X[:, 2:]).max() < 1e-9


def test_rodrigues_matches_cv2():
    rng = np.random.default_rng(1)
    r = rng.normal(0, 1.0, (20, 3))
    r[0] = 0
    ours = rodrigues(r)
    for k in range(20):
        assert np.allclose(ours[k], cv2.Rodrigues(r[k])[0], atol=1e-12)


def test_camera_json_round_trip_scaling_and_errors(tmp_path):
    cam = CameraModel(np.array([[1000.0, 0, 799.5], [0, 1000.0, 599.5], [0, 0, 1]]), [0.1, 0, 0, 0, 0], (1600, 1200),
                      rms_px=0.3, views=12)
    half = cam.scaled_to((800, 600))
    assert half.K[0, 0] == 500 and half.K[0, 2] == pytest.approx(399.5)  # pixel centres stay centred
    assert half.rms_px == 0.3 and cam.K[0, 0] == 1000  # frozen: scaling makes a new camera
    with pytest.raises(EggValueError, match="aspect ratio"):
        cam.scaled_to((800, 800))
    camera_contract.write(tmp_path / "camera.json", cam)
    again = camera_contract.read(tmp_path / "camera.json")
    assert np.array_equal(again.K, cam.K) and np.array_equal(again.dist, cam.dist)
    assert (again.image_size, again.rms_px, again.views, again.nominal) == ((1600, 1200), 0.3, 12, False)
    with pytest.raises(EggFileError, match="egg deploy calibrate"):
        camera_contract.read(tmp_path / "missing.json")
    # every problem at once, in one line
    (tmp_path / "bad.json").write_text(json.dumps({"schema": "egg.camera/1", "K": [[0, 0, 0], [0, 0, 0], [0, 0, 1]],
                                                   "dist": [0, 0, 0, 0, 0, 0.1], "image_size": [10, "x"]}))
    with pytest.raises(EggValueError, match="3 problems: K must have positive focal.*dist has 6.*image_size") as exc:
        camera_contract.read(tmp_path / "bad.json")
    assert "\n" not in str(exc.value)
    # the nominal camera: 69 deg across 4000 px, centred, no distortion
    nominal = camera_contract.nominal((4000, 3000))
    assert nominal.nominal and nominal.K[0, 0] == pytest.approx(2000 / np.tan(np.radians(34.5)))
    assert nominal.K[0, 2] == pytest.approx(1999.5) and not np.any(nominal.dist)
