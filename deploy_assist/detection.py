"""AprilTag detection with accurate corners (the family from :data:`egg.contracts.tags.FAMILIES`,
tag36h11 by default).

Two backends, same output (corners in OpenCV's order TL, TR, BR, BL as printed, pixel centre
convention of OpenCV: the top-left pixel's centre is (0, 0)):

- ``opencv``: ``cv2.aruco.ArucoDetector`` with the family's dictionary (the OpenCV 4.7+/5.x API;
  the free function ``cv2.aruco.detectMarkers`` is gone in 5.x), tuned for small tags on
  12-megapixel photos (``minMarkerPerimeterRate`` 0.01 instead of 0.03, which drops tags under
  ~30 px on a 4000 px wide photo). OpenCV's contour-based corners sit 0.25-1 px *inside* the true
  corners (measured with :mod:`render`, see tests/test_deploy_detection.py), which makes tags look
  small and biases depth and scale. We remove that bias by refitting each corner from the four
  outer edges of the black square: along each side, intensity profiles across the edge locate
  the edge at the mid level between the black border and the white quiet zone (unbiased for a
  symmetric blur), a total-least-squares line is fitted per side, and adjacent lines are
  intersected (the edge-fitting idea of AprilTag 2, Wang & Olson, IROS 2016, Sec. IV-C).
- ``pupil``: pupil-apriltags (the AprilTag 3 C library); its corners are converted to OpenCV's
  order and pixel convention (``opencv = pupil[[1, 0, 3, 2]] - 0.5 px``, checked in the tests).

OpenCV constants are used by name only (their integer values changed between 4.x and 5.x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.tags import DEFAULT_FAMILY, TagFamily
from egg.errors import EggValueError


@dataclass
class Detection:
    """One tag seen in one photo. ``corners`` (4, 2) float pixels, TL TR BR BL as printed."""

    tag: int
    corners: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        return self.corners.mean(axis=0)

    @property
    def side_px(self) -> float:
        c = self.corners
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


def _to_gray(image: np.ndarray) -> np.ndarray:
    import cv2

    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return image


def refine_corners_by_edges(gray: np.ndarray, corners: np.ndarray, passes: int = 3,
                            bits: int = DEFAULT_FAMILY.bits) -> np.ndarray:
    """Refit tag corners from the black square's outer edges (removes the contour bias).

    ``corners`` (n, 4, 2) initial corners; ``bits`` cells across the black square; returns
    refined (n, 4, 2). Per side, 12 profiles at
    15..85 % of the side, each 0.5 bit cell into the black border and 0.5 cell out into the quiet
    zone, sampled every 0.1 cell (bilinear). A corner whose refit moves more than 0.75 cell, or
    whose edge fit is poor, keeps its initial position.
    """
    import cv2

    img = gray.astype(np.float32)
    c = np.array(corners, dtype=np.float64).reshape(-1, 4, 2)
    if c.size == 0:
        return c
    n = c.shape[0]
    along = np.linspace(0.15, 0.85, 12)
    steps = np.linspace(-0.5, 0.5, 21)  # in bit cells, negative = inside the black square
    for _ in range(passes):
        a = c
        b = np.roll(c, -1, axis=1)  # side i runs from corner i to corner i+1
        side = b - a
        length = np.linalg.norm(side, axis=2, keepdims=True)
        tangent = side / np.maximum(length, 1e-9)
        normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
        centre = c.mean(axis=1, keepdims=True)
        mid = (a + b) / 2
        flip = np.sum((mid - centre) * normal, axis=2, keepdims=True) < 0
        normal = np.where(flip, -normal, normal)  # outward
        cell = length / bits  # (n, 4, 1) pixels per bit cell
        base = a[:, :, None, :] + along[None, None, :, None] * side[:, :, None, :]  # (n,4,12,2)
        offs = steps[None, None, None, :, None] * cell[:, :, None, None, :] * normal[:, :, None, None, :]
        pts = base[:, :, :, None, :] + offs  # (n, 4, 12, 21, 2)
        flat = pts.reshape(-1, 2).astype(np.float32)
        m = flat.shape[0]
        cols = 4096  # remap wants maps narrower than SHRT_MAX: fold the samples into rows
        padded = np.zeros((-(-m // cols) * cols, 2), np.float32)
        padded[:m] = flat
        vals = cv2.remap(img, padded[:, 0].reshape(-1, cols), padded[:, 1].reshape(-1, cols), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE).ravel()[:m].reshape(pts.shape[:-1])
        dark = vals[..., :4].mean(axis=-1, keepdims=True)
        light = vals[..., -4:].mean(axis=-1, keepdims=True)
        level = (dark + light) / 2
        above = vals >= level
        # first crossing from dark to light going outward
        idx = np.argmax(above, axis=-1)
        idx = np.clip(idx, 1, len(steps) - 1)
        v0 = np.take_along_axis(vals, (idx - 1)[..., None], -1)[..., 0]
        v1 = np.take_along_axis(vals, idx[..., None], -1)[..., 0]
        frac = np.clip((level[..., 0] - v0) / np.where(v1 - v0 == 0, 1, v1 - v0), 0, 1)
        pos = steps[idx - 1] + frac * (steps[1] - steps[0])  # cells
        contrast_ok = (light[..., 0] - dark[..., 0]) > 10
        edge = base + (pos * cell)[..., None] * normal[:, :, None, :]  # (n,4,12,2)
        new = c.copy()
        lines = []
        good = np.ones((n, 4), bool)
        for s in range(4):
            p = edge[:, s]  # (n, 12, 2)
            ok = contrast_ok[:, s]
            w = ok.astype(float)
            cnt = w.sum(axis=1, keepdims=True)
            m = (p * w[..., None]).sum(axis=1) / np.maximum(cnt, 1)
            d = (p - m[:, None]) * w[..., None]
            cov = np.einsum("nki,nkj->nij", d, d)
            evals, evecs = np.linalg.eigh(cov)
            direction = evecs[:, :, 1]
            # the smaller eigenvalue of a straight edge is 0 up to rounding, which can make it
            # slightly negative: clamp it, or its square root is NaN (and a RuntimeWarning)
            resid = np.sqrt(np.maximum(evals[:, 0], 0.0) / np.maximum(cnt[:, 0], 1))
            good[:, s] = (cnt[:, 0] >= 6) & (resid < 0.15 * cell[:, s, 0] + 0.2)
            lines.append((m, direction))
        for i in range(4):
            (m1, d1), (m2, d2) = lines[(i - 1) % 4], lines[i]
            # solve m1 + s d1 = m2 + t d2
            A = np.stack([d1, -d2], axis=2)
            det = np.linalg.det(A)
            ok = (np.abs(det) > 1e-6) & good[:, (i - 1) % 4] & good[:, i]
            rhs = (m2 - m1)[..., None]
            st = np.linalg.solve(np.where(ok[:, None, None], A, np.eye(2)[None]), rhs)[..., 0]
            p = m1 + st[:, :1] * d1
            moved = np.linalg.norm(p - c[:, i], axis=1)
            ok &= moved < 0.75 * cell[:, i, 0]
            new[ok, i] = p[ok]
        c = new
    return c


_PUPIL: dict[tuple[str, int], object] = {}
#: the corner backends a TagDetector offers ("auto": pupil when installed, else opencv)
BACKENDS = ("opencv", "pupil", "auto")


def _pupil_detector(family: TagFamily, threads: int):
    """One pupil-apriltags Detector per process, family and thread count: re-creating it has crashed."""
    key = (family.pupil, threads)
    if key not in _PUPIL:
        import pupil_apriltags

        _PUPIL[key] = pupil_apriltags.Detector(families=family.pupil, nthreads=threads, quad_decimate=2.0,
                                               refine_edges=1, decode_sharpening=0.25)
    return _PUPIL[key]


class TagDetector:
    """Finds AprilTags of ``family``. ``backend`` is "opencv" (default), "pupil" or "auto" (pupil
    if installed). Create once and reuse: pupil-apriltags has crashed when re-created per image.
    """

    def __init__(self, backend: str = "opencv", *, refine_edges: bool = True, threads: int = 2,
                 family: TagFamily = DEFAULT_FAMILY):
        import importlib.util

        has_pupil = importlib.util.find_spec("pupil_apriltags") is not None
        if backend == "auto":
            backend = "pupil" if has_pupil else "opencv"
        if backend not in BACKENDS[:2]:
            raise EggValueError(f"unknown detector backend {backend!r}; use opencv, pupil or auto")
        self.backend = backend
        self.family = family
        self.refine_edges = refine_edges
        if backend == "pupil":
            if not has_pupil:
                raise EggValueError(
                    "the pupil detector backend needs pupil-apriltags, which is not installed; install the toolkit's "
                    "`tags` extra (`pip install pupil-apriltags`) or use --detector opencv"
                )
            self._pupil = _pupil_detector(family, threads)
        else:
            import cv2

            dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, family.opencv))
            params = cv2.aruco.DetectorParameters()
            params.minMarkerPerimeterRate = 0.01
            params.adaptiveThreshWinSizeMin = 5
            params.adaptiveThreshWinSizeMax = 25
            params.adaptiveThreshWinSizeStep = 10
            params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
            params.cornerRefinementWinSize = 3
            params.cornerRefinementMinAccuracy = 0.01
            self._opencv = cv2.aruco.ArucoDetector(dictionary, params)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """All tags in ``image`` (grey or BGR uint8), as :class:`Detection` (duplicates kept)."""
        gray = np.ascontiguousarray(_to_gray(image))
        if self.backend == "pupil":
            out = []
            for d in self._pupil.detect(gray):
                corners = np.asarray(d.corners, float)[[1, 0, 3, 2]] - 0.5
                out.append(Detection(int(d.tag_id), corners))
            return out
        corners, ids, _ = self._opencv.detectMarkers(gray)
        if ids is None or len(ids) == 0:
            return []
        c = np.array([np.asarray(x, float).reshape(4, 2) for x in corners])
        if self.refine_edges:
            # a degenerate quad (a side of zero length, or no contrast across any profile of a side)
            # gives NaN intermediates that the fit's masks then reject: they must not print warnings
            with np.errstate(invalid="ignore", divide="ignore"):
                c = refine_corners_by_edges(gray, c, bits=self.family.bits)
        return [Detection(int(i), c[k]) for k, i in enumerate(np.asarray(ids).ravel())]
