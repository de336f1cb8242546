"""The camera model against OpenCV's own projection, and camera.json handling."""

import json

import cv2
import numpy as np
import pytest

from deploy_assist.camera_model import CameraModel, project, read_camera, undistort_pixels
from deploy_assist.reconstruction import rodrigues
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
    cam = CameraModel(np.array([[1000.0, 0, 799.5], [0, 1000.0, 599.5], [0, 0, 1]]), [0.1, 0, 0, 0, 0], (1600, 1200))
    half = cam.scaled_to((800, 600))
    assert half.K[0, 0] == 500 and half.K[0, 2] == pytest.approx(399.5)  # pixel centres stay centred
    with pytest.raises(EggValueError, match="aspect ratio"):
        cam.scaled_to((800, 800))
    with pytest.raises(EggFileError, match="egg deploy calibrate"):
        read_camera(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text(json.dumps({"K": [[0, 0, 0], [0, 0, 0], [0, 0, 1]], "image_size": [10, 10]}))
    with pytest.raises(EggFileError, match="positive focal"):
        read_camera(tmp_path / "bad.json")
