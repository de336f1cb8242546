"""Camera calibration from photos of the ChArUco board -> camera.json.

OpenCV 5 API: ``CharucoDetector(board).detectBoard`` per photo, ``board.matchImagePoints`` for
object/image correspondences, then ``cv2.calibrateCamera`` (Zhang, PAMI 2000) with the
five-coefficient distortion model k1 k2 p1 p2 k3 (``calibrateCameraCharuco`` is gone in 5.x).

A calibration that is clearly bad is refused with the reason and the fix: fewer than
``min_views`` usable photos, an RMS reprojection error above ``max_rms_px``, a principal point
far from the image centre, or unequal focal lengths (non-square pixels are not a phone camera).
"""

from __future__ import annotations

import numpy as np

from egg.contracts.camera import CameraModel
from egg.contracts.tags import BoardSpec
from egg.errors import EggValueError

from .board import make_board


def board_points(images, spec: BoardSpec, min_corners: int = 8):
    """Per usable photo the (object (n, 3), image (n, 2)) correspondences; plus notes for the rest."""
    import cv2

    board = make_board(spec)
    detector = cv2.aruco.CharucoDetector(board)
    views, notes = [], []
    sizes = [im.shape[1::-1] for _, im in images if im is not None]
    size = max(set(sizes), key=sizes.count) if sizes else None  # the most common photo size
    for name, image in images:
        if image is None:
            notes.append(f"{name}: cannot read the image")
            continue
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        h, w = gray.shape
        if (w, h) != size:
            notes.append(f"{name}: size {w}x{h} differs from {size[0]}x{size[1]}; skipped")
            continue
        corners, ids, _, _ = detector.detectBoard(gray)
        if ids is None or len(ids) < min_corners:
            notes.append(f"{name}: only {0 if ids is None else len(ids)} board corners found; skipped")
            continue
        obj, img = board.matchImagePoints(corners, ids)
        if obj is None or len(obj) < min_corners:
            notes.append(f"{name}: board corners could not be matched; skipped")
            continue
        views.append((obj.reshape(-1, 3).astype(np.float32), img.reshape(-1, 2).astype(np.float32)))
    return views, notes, size


def calibrate(images, spec: BoardSpec = BoardSpec(), *, min_views: int = 5, max_rms_px: float = 1.0) -> tuple[CameraModel, list[str]]:
    """Calibrate from ``images`` = [(name, BGR/grey uint8 or None)]. Returns (camera, notes)."""
    import cv2

    views, notes, size = board_points(images, spec)
    if len(views) < min_views:
        raise EggValueError(f"only {len(views)} photos show the board well enough (need {min_views}); take 10-20 "
                            "sharp photos of the whole board from different angles")
    obj = [v[0] for v in views]
    img = [v[1] for v in views]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, size, None, None)
    dist = np.asarray(dist, float).ravel()[:5]
    w, h = size
    problems = []
    if not np.isfinite(rms) or rms > max_rms_px:
        problems.append(f"reprojection error {rms:.2f} px is above {max_rms_px:.2f} px (blurred photos, a bent board "
                        "or a wrong --square)")
    if abs(K[0, 2] - (w - 1) / 2) > 0.15 * w or abs(K[1, 2] - (h - 1) / 2) > 0.15 * h:
        problems.append(f"principal point ({K[0, 2]:.0f}, {K[1, 2]:.0f}) is far from the image centre "
                        "(too few angled views)")
    if abs(K[0, 0] / K[1, 1] - 1) > 0.05:
        problems.append(f"focal lengths fx={K[0, 0]:.0f} and fy={K[1, 1]:.0f} differ by more than 5 %")
    if problems:
        raise EggValueError("refusing this calibration: " + "; ".join(problems) +
                            "; retake the photos (sharp, whole board, varied tilts, board flat)")
    cam = CameraModel(K, dist, size, float(rms), views=len(views), board=spec.to_dict())
    return cam, notes
