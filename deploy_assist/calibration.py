"""Camera calibration from photos of the ChArUco board -> camera.json.

OpenCV 5 API: ``CharucoDetector(board).detectBoard`` per photo, ``board.matchImagePoints`` for
object/image correspondences, then ``cv2.calibrateCamera`` (Zhang, PAMI 2000) with the
five-coefficient distortion model k1 k2 p1 p2 k3 (``calibrateCameraCharuco`` is gone in 5.x).

A calibration that is clearly bad is refused with the reason and the fix: fewer than
``min_views`` usable photos, an RMS reprojection error above ``max_rms_px``, a principal point
far from the image centre, or unequal focal lengths (non-square pixels are not a phone camera).

Coverage (issue 15): a lens model is only known where the board was seen - outside it the
distortion polynomial is extrapolated (a model fitted on the middle half of the image was up to
213 px off in the corners). The image is cut into 4 x 4 cells; the board's corners must have
reached each of the 4 corner cells (else refused, naming the corners to photograph); an empty
edge cell is a note. Pose spread: Zhang's method needs the board at different tilts (views
parallel to the board leave the focal length free); refused when the focal length's standard
deviation (``cv2.calibrateCameraExtended``) exceeds ``MAX_FOCAL_SIGMA`` or the angle between the
board normals of any two views stays below ``MIN_SPREAD_DEG``; a spread below
``GOOD_SPREAD_DEG`` is a note. Photos of the wrong board (a ``--board`` file that
is not the board photographed) show no or few board corners although markers are seen: that is
an error naming the board file's layout, not a silent fall-back.
"""

from __future__ import annotations

import numpy as np

from egg.contracts.camera import CameraModel
from egg.contracts.tags import BoardSpec
from egg.errors import EggValueError

from .board import make_board

#: the image is cut into CELLS x CELLS cells for the coverage check
CELLS = 4
#: the largest angle between two views' board normals must reach this (deg) / should reach this
MIN_SPREAD_DEG, GOOD_SPREAD_DEG = 10.0, 25.0
#: the focal length must be known to this (relative, 1 sigma, OpenCV's stdDeviationsIntrinsics)
MAX_FOCAL_SIGMA = 0.01
_CORNER_NAMES = {(0, 0): "top-left", (CELLS - 1, 0): "top-right", (0, CELLS - 1): "bottom-left",
                 (CELLS - 1, CELLS - 1): "bottom-right"}


def coverage(views, size) -> tuple[list[str], list[str]]:
    """(image corners never reached, edge cells never reached) by the board corners of ``views``
    (list of (object, image (n, 2) px)) on an image of ``size`` (w, h): names like "top-left"."""
    w, h = size
    hit = np.zeros((CELLS, CELLS), bool)
    for _, img in views:
        cx = np.clip((img[:, 0] / w * CELLS).astype(int), 0, CELLS - 1)
        cy = np.clip((img[:, 1] / h * CELLS).astype(int), 0, CELLS - 1)
        hit[cx, cy] = True
    corners = [name for (x, y), name in _CORNER_NAMES.items() if not hit[x, y]]
    edges = []
    for x in range(CELLS):
        for y in range(CELLS):
            if (x, y) in _CORNER_NAMES or hit[x, y] or 0 < x < CELLS - 1 and 0 < y < CELLS - 1:
                continue
            edges.append({0: "left", CELLS - 1: "right"}.get(x) if 0 < y < CELLS - 1 else
                         {0: "top", CELLS - 1: "bottom"}[y])
    return corners, sorted(set(edges))


def pose_spread_deg(rvecs) -> float:
    """The largest angle (deg) between the board normals of two views (OpenCV rotation vectors)."""
    import cv2

    normals = np.array([cv2.Rodrigues(np.asarray(r, float))[0][:, 2] for r in rvecs])
    cos = np.clip(normals @ normals.T, -1, 1)
    return float(np.degrees(np.arccos(cos.min())))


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
        failed = [(name, im) for name, im in images if any(n.startswith(f"{name}: ") and "board corners" in n
                                                            for n in notes)]
        wrong = _markers_without_board(failed, spec)
        if wrong and wrong >= len(views):
            raise EggValueError(f"{wrong} photos show board markers but not the {spec.squares_x} x {spec.squares_y} "
                                f"board of {spec.square * 1000:.1f} mm squares ({spec.dictionary}) that the board file "
                                "describes; pass the --board file written for the printed board")
        raise EggValueError(f"only {len(views)} photos show the board well enough (need {min_views}); take 10-20 "
                            "sharp photos of the whole board from different angles")
    corners, edges = coverage(views, size)
    if edges:
        notes.append(f"the board never reached the {', '.join(edges)} edge(s) of the image; photos with the board "
                     "there would make the lens model surer")
    obj = [v[0] for v in views]
    img = [v[1] for v in views]
    rms, K, dist, rvecs, tvecs, std, _, _ = cv2.calibrateCameraExtended(obj, img, size, None, None)
    focal_rel = float(std.ravel()[0] / K[0, 0]) if std is not None and np.all(np.isfinite(std)) else np.inf
    dist = np.asarray(dist, float).ravel()[:5]
    w, h = size
    problems = []
    if corners:
        problems.append(f"the board never reached the {', '.join(corners)} corner(s) of the image, where the lens "
                        "model would be guessed (add photos with the board filling those corners)")
    spread = pose_spread_deg(rvecs)
    if spread < MIN_SPREAD_DEG or focal_rel > MAX_FOCAL_SIGMA:
        problems.append(f"the board faces the camera about the same way in every photo (views differ by {spread:.0f} "
                        f"deg, focal length {f'only known to +-{focal_rel * 100:.0f} %' if focal_rel < 1 else 'not fixed'}); tilt it "
                        f"{GOOD_SPREAD_DEG:.0f}-45 deg left, right, up and down")
    elif spread < GOOD_SPREAD_DEG:
        notes.append(f"the views of the board differ by only {spread:.0f} deg; photos with the board tilted "
                     f"{GOOD_SPREAD_DEG:.0f}-45 deg would fix the focal length better")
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


def _markers_without_board(images, spec: BoardSpec) -> int:
    """How many photos show ArUco markers (of the board file's dictionary or the default
    board's) without giving enough corners of the board file's board."""
    import cv2

    dicts = {spec.dictionary, BoardSpec().dictionary}
    count = 0
    for _, image in images:
        if image is None:
            continue
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        for name in dicts:
            det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)))
            _, ids, _ = det.detectMarkers(gray)
            if ids is not None and len(ids) >= 4:
                count += 1
                break
    return count
