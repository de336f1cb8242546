"""The camera's projection: pinhole intrinsics K plus Brown-Conrady distortion.

The camera itself (K, dist, image size) and camera.json are the contract
:mod:`egg.contracts.camera` (``CameraModel``, ``read``, ``write``, ``nominal``). Pixel
convention is OpenCV's: the centre of the top-left pixel is (0, 0). Distortion follows OpenCV's
model (Brown 1966; OpenCV calib3d docs): with r^2 = x^2 + y^2 on the normalised plane,
x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), and symmetrically for y.
"""

from __future__ import annotations

import numpy as np


def distort_normalised(xy: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Apply OpenCV's distortion to normalised image points ``xy`` (n, 2)."""
    k1, k2, p1, p2, k3 = dist
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=1)


def project(points_cam: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Project camera-frame points (n, 3) in metres to pixels (n, 2) (vectorised, no OpenCV)."""
    z = points_cam[:, 2:3]
    xy = points_cam[:, :2] / z
    xyd = distort_normalised(xy, dist)
    return np.stack([K[0, 0] * xyd[:, 0] + K[0, 1] * xyd[:, 1] + K[0, 2], K[1, 1] * xyd[:, 1] + K[1, 2]], axis=1)


def undistort_pixels(pixels: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Pixels (n, 2) -> normalised undistorted coordinates (n, 2), via OpenCV's iterative
    inverse (``undistortPoints`` with criteria: 20 iterations, 1e-10 tolerance; the default runs
    only 5 iterations, which leaves visible error towards the image corners)."""
    import cv2

    pts = np.ascontiguousarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    if not np.any(dist):
        out = (pts.reshape(-1, 2) - K[:2, 2]) / np.array([K[0, 0], K[1, 1]])
        out[:, 0] -= K[0, 1] / K[0, 0] * out[:, 1]
        return out
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-10)
    return cv2.undistortPoints(pts, K, dist, None, None, None, criteria).reshape(-1, 2)
