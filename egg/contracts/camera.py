"""camera.json (``egg.camera/1``): a camera's intrinsics, written by ``egg deploy calibrate``, read
by ``egg deploy check`` and ``egg deploy watch``, and copied into the deployment report's
``camera`` field (docs/deploy.md).

The document::

    {"schema": "egg.camera/1", "toolkit": "egg 0.x",
     "K": [[fx, s, cx], [0, fy, cy], [0, 0, 1]],      # pixels
     "dist": [k1, k2, p1, p2, k3],                     # OpenCV's Brown-Conrady model, unitless
     "image_size": [width, height],                    # pixels
     "rms_px": 0.31, "views": 14, "board": {...egg.board/1...}}   # optional

Pixel convention is OpenCV's: the centre of the top-left pixel is (0, 0).

Use::

    from egg.contracts import camera
    cam = camera.read("camera.json")         # CameraModel, every problem reported at once
    cam.K, cam.dist, cam.image_size           # (3, 3) px, (5,), (w, h) px
    camera.write("camera.json", cam)          # atomic
    camera.nominal((4000, 3000))              # a 69 deg phone camera without distortion

The projection itself (pinhole + distortion) is :mod:`deploy_assist.camera_model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import EggValueError
from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, load

SCHEMA = "egg.camera/1"
FIX = "make one with `egg deploy calibrate PHOTOS... --out camera.json`"
#: horizontal field of view assumed without a calibration: a typical phone main camera (rad)
NOMINAL_HFOV = math.radians(69.0)
#: a photo of another size is the same camera when its aspect ratio agrees to this fraction
ASPECT_TOL = 0.01


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of one camera. ``K`` (3, 3) float in pixels; ``dist`` (5,) = k1 k2 p1 p2 k3
    (unitless, OpenCV's model); ``image_size`` (width, height) in pixels; ``rms_px`` the
    calibration's reprojection RMS in pixels (None if unknown); ``views`` the photos it was made
    from; ``board`` the calibration board (an ``egg.board/1`` dict); ``nominal`` True for an
    assumed camera (no calibration). ``extra`` keeps other fields of camera.json."""

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple[int, int]
    rms_px: float | None = None
    views: int | None = None
    board: dict | None = None
    nominal: bool = False
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        d = np.zeros(5)
        given = np.asarray(self.dist, dtype=float).ravel()[:5]
        d[: given.size] = given
        object.__setattr__(self, "K", np.asarray(self.K, dtype=float).reshape(3, 3))
        object.__setattr__(self, "dist", d)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))

    def to_dict(self) -> dict:
        doc = {"schema": SCHEMA, "toolkit": TOOLKIT, "K": self.K.tolist(), "dist": self.dist.tolist(),
               "image_size": list(self.image_size)}
        for key in ("rms_px", "views", "board"):
            if getattr(self, key) is not None:
                doc[key] = getattr(self, key)
        if self.nominal:
            doc["nominal"] = True
        return {**doc, **self.extra}

    def scaled_to(self, image_size: tuple[int, int]) -> "CameraModel":
        """The same camera for photos resized to ``image_size`` (w, h) px of the same aspect ratio."""
        sx = image_size[0] / self.image_size[0]
        sy = image_size[1] / self.image_size[1]
        if abs(sx - sy) > ASPECT_TOL * max(sx, sy):
            raise EggValueError(
                f"photo size {image_size[0]}x{image_size[1]} has another aspect ratio than the "
                f"calibration ({self.image_size[0]}x{self.image_size[1]}); calibrate this camera in the same photo mode")
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        # OpenCV pixel centres: (u + 0.5) scales, so the principal point shifts accordingly
        K[0, 2] = (self.K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (self.K[1, 2] + 0.5) * sy - 0.5
        return replace(self, K=K, image_size=tuple(image_size))


def focal_px(width_px: int, hfov: float) -> float:
    """Focal length in pixels of a pinhole ``width_px`` pixels wide with the horizontal field of
    view ``hfov`` (rad): (W / 2) / tan(hfov / 2)."""
    return width_px / 2 / math.tan(hfov / 2)


def nominal(image_size: tuple[int, int], hfov: float = NOMINAL_HFOV) -> CameraModel:
    """A stand-in when there is no calibration: square pixels, centred principal point, the
    horizontal field of view ``hfov`` (rad), no distortion; marked ``nominal``."""
    w, h = image_size
    f = focal_px(w, hfov)
    return CameraModel(np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]]), np.zeros(5), (w, h),
                       nominal=True)


def from_dict(doc: dict, where: str = "camera.json") -> CameraModel:
    """Check a camera dict and make a :class:`CameraModel` (every problem at once)."""
    a = Audit(where, FIX)
    a.require(isinstance(doc, dict), "is not a JSON object")
    doc = doc if isinstance(doc, dict) else {}
    K = a.array(doc.get("K"), (3, 3), "K")
    if K.shape == (3, 3) and np.all(np.isfinite(K)):
        a.require(K[0, 0] > 0 and K[1, 1] > 0, "K must have positive focal lengths K[0][0] and K[1][1]")
        a.require(bool(np.allclose(K[2], [0, 0, 1]) and K[1, 0] == 0), "K's last row must be [0, 0, 1]")
    dist = a.array(doc.get("dist", [0.0] * 5), (-1,), "dist")
    a.require(dist.size <= 5, f"dist has {dist.size} coefficients; give k1 k2 p1 p2 k3")
    size = a.listing(doc.get("image_size"), "image_size")
    if a.require(len(size) == 2, "image_size must be [width, height] in pixels"):
        for k, v in enumerate(size):
            a.require(isinstance(v, int) and not isinstance(v, bool) and v > 0,
                      f"image_size[{k}] is {v!r}, not a positive whole number of pixels")
    rms = doc.get("rms_px")
    rms = None if rms is None else a.number(rms, "rms_px", nonnegative=True)
    views = doc.get("views")
    views = None if views is None else a.integer(views, "views")
    board = doc.get("board")
    board = None if board is None else a.mapping(board, "board")
    a.raise_if_any()
    known = {"schema", "toolkit", "version", "K", "dist", "image_size", "rms_px", "views", "board", "nominal"}
    return CameraModel(K, dist, (size[0], size[1]), rms, views, board, bool(doc.get("nominal", False)),
                       {k: v for k, v in doc.items() if k not in known})


def read(path: str | Path) -> CameraModel:
    """Read and check camera.json."""
    doc, _ = load(path, SCHEMA, FIX)
    return from_dict(doc, str(path))


def write(path: str | Path, camera: CameraModel) -> Path:
    """Write ``camera`` atomically."""
    return write_json(path, camera.to_dict())
