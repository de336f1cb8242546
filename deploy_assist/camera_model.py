"""The camera model: pinhole intrinsics K plus Brown-Conrady distortion, and camera.json.

camera.json (the same form as the ``camera`` field of egg.deploy/1)::

    {"schema": "egg.camera/1", "K": 3x3, "dist": [k1, k2, p1, p2, k3], "image_size": [w, h],
     "rms_px": float, ...}

Pixel convention is OpenCV's: the centre of the top-left pixel is (0, 0). Distortion follows
OpenCV's model (Brown 1966; OpenCV calib3d docs): with r^2 = x^2 + y^2 on the normalised plane,
x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), and symmetrically for y.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egg import __version__
from egg.errors import EggFileError, EggValueError
from egg.files import read_json, write_json


@dataclass
class CameraModel:
    """Intrinsics of one camera. ``K`` (3, 3) in pixels, ``dist`` (5,) = k1 k2 p1 p2 k3,
    ``image_size`` = (width, height) in pixels."""

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple[int, int]
    rms_px: float | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.K = np.asarray(self.K, dtype=float).reshape(3, 3)
        d = np.zeros(5)
        given = np.asarray(self.dist, dtype=float).ravel()[:5]
        d[: given.size] = given
        self.dist = d
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))

    def to_json(self) -> dict:
        doc = {
            "schema": "egg.camera/1",
            "version": __version__,
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "image_size": list(self.image_size),
        }
        if self.rms_px is not None:
            doc["rms_px"] = float(self.rms_px)
        doc.update(self.extra)
        return doc

    def scaled_to(self, image_size: tuple[int, int]) -> "CameraModel":
        """The same camera for an image resized to ``image_size`` (same aspect ratio)."""
        sx = image_size[0] / self.image_size[0]
        sy = image_size[1] / self.image_size[1]
        if abs(sx - sy) > 0.01 * max(sx, sy):
            raise EggValueError(
                f"photo size {image_size[0]}x{image_size[1]} has another aspect ratio than the "
                f"calibration ({self.image_size[0]}x{self.image_size[1]}); calibrate this camera "
                "in the same photo mode"
            )
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        # OpenCV pixel centres: (u + 0.5) scales, so shift the principal point accordingly
        K[0, 2] = (self.K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (self.K[1, 2] + 0.5) * sy - 0.5
        return CameraModel(K, self.dist.copy(), image_size, self.rms_px)


def camera_from_json(doc: dict, source: str = "camera.json") -> CameraModel:
    """Build a :class:`CameraModel` from a camera.json document, checking its fields."""
    try:
        K = np.asarray(doc["K"], dtype=float)
        dist = np.asarray(doc.get("dist", [0, 0, 0, 0, 0]), dtype=float)
        size = doc["image_size"]
    except (KeyError, TypeError, ValueError) as exc:
        raise EggFileError(
            f"{source}: not a camera calibration (missing or bad field {exc}); "
            "make one with `egg deploy calibrate`"
        ) from None
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise EggFileError(f"{source}: K must be a 3x3 matrix with positive focal lengths; recalibrate")
    if len(size) != 2:
        raise EggFileError(f"{source}: image_size must be [width, height]; recalibrate")
    return CameraModel(K, dist, tuple(size), doc.get("rms_px"))


def read_camera(path: str | Path) -> CameraModel:
    """Read camera.json."""
    path = Path(path)
    if not path.is_file():
        raise EggFileError(
            f"{path}: no camera calibration found; run `egg deploy board` and "
            "`egg deploy calibrate PHOTOS... --out camera.json` first"
        )
    return camera_from_json(read_json(path), str(path))


def write_camera(path: str | Path, camera: CameraModel) -> Path:
    return write_json(path, camera.to_json())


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


def nominal_camera(image_size: tuple[int, int], hfov_deg: float = 69.0) -> CameraModel:
    """A stand-in when there is no calibration: square pixels, centred principal point, the
    given horizontal field of view (69 deg: a typical phone main camera), no distortion."""
    w, h = image_size
    f = w / 2 / np.tan(np.radians(hfov_deg) / 2)
    return CameraModel(np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]), np.zeros(5), (w, h),
                       extra={"nominal": True})
