"""The project's synthetic photo renderer: textured planar patches seen by a distorted pinhole.

Used by the tests and benchmarks to make photos whose truth is known exactly: AprilTags (with
their white quiet zone) placed at 3D poses on a grid, or a ChArUco board for calibration, seen
by a camera with known intrinsics K and OpenCV distortion (k1 k2 p1 p2 k3), then blurred (the
optics, a Gaussian point-spread function) and noised (sensor noise, 8-bit quantisation).

Method: inverse mapping with area supersampling. Every output pixel of a patch's bounding box
is split into ``supersample^2`` sub-pixel samples; each sample is undistorted to a ray
(``cv2.undistortPointsIter``), the ray is cut with the patch's plane, the hit point is looked up
in the texture (bilinear), and the samples are box-averaged back to pixels. That integrates the
texture over each pixel's footprint, so edges land where geometry puts them (no half-pixel
bias) - which is what the corner-bias measurement in :mod:`detection` relies on. Patches are
painted far to near (painter's algorithm), and patches facing away from the camera are skipped.

Frames: a patch has centre ``c`` (3,), rotation ``R`` (3, 3) whose columns are its x (texture
right), y (texture up) and z (front normal) axes in the world, and physical ``size`` (w, h) in
metres of the whole texture. A camera pose is OpenCV's world->camera ``X_c = R X_w + t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.camera import CameraModel
from egg.contracts.tags import DEFAULT_FAMILY, TagFamily

from .camera_model import project, undistort_pixels
from .tags import tag_image


@dataclass
class Patch:
    """A textured planar rectangle. ``texture`` (h, w) float32 in [0, 1]; ``size`` (w, h) in m."""

    texture: np.ndarray
    size: tuple[float, float]
    centre: np.ndarray
    R: np.ndarray


def tag_texture(tag_id: int, quiet_bits: int = 2, bit_px: int = 12, family: TagFamily = DEFAULT_FAMILY) -> np.ndarray:
    """An AprilTag image (float32, 1 = white) with a white quiet zone of ``quiet_bits`` cells."""
    return tag_image(tag_id, quiet_bits, bit_px, family).astype(np.float32) / 255.0


def tag_patch(tag_id: int, tag_size: float, centre, R, quiet_bits: int = 2, family: TagFamily = DEFAULT_FAMILY) -> Patch:
    """A tag whose black square has side ``tag_size`` (m), centred at ``centre``."""
    full = tag_size * (family.bits + 2 * quiet_bits) / family.bits
    return Patch(tag_texture(tag_id, quiet_bits, family=family), (full, full), np.asarray(centre, float),
                 np.asarray(R, float))


def tag_corners_world(tag_size: float, centre, R) -> np.ndarray:
    """The black square's corners (4, 3) in OpenCV's order TL, TR, BR, BL as printed
    (texture up = +y), matching ``SOLVEPNP_IPPE_SQUARE``'s object points."""
    h = tag_size / 2
    local = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])
    return np.asarray(centre, float) + local @ np.asarray(R, float).T


def smooth_field(shape: tuple[int, int], lo: float, hi: float, rng: np.random.Generator, cells: int = 6) -> np.ndarray:
    """A smooth random field in [lo, hi] (lighting, background), float32."""
    import cv2

    h, w = shape
    small = rng.random((cells, max(2, int(cells * w / h)))).astype(np.float32)
    big = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    big = (big - big.min()) / max(float(np.ptp(big)), 1e-6)
    return (lo + (hi - lo) * big).astype(np.float32)


def _paint(image: np.ndarray, patch: Patch, camera: CameraModel, Rc: np.ndarray, tc: np.ndarray, s: int) -> bool:
    import cv2

    W, H = patch.size
    th, tw = patch.texture.shape
    normal_c = Rc @ patch.R[:, 2]
    p0 = Rc @ patch.centre + tc
    if p0[2] <= 1e-3 or float(normal_c @ p0) >= 0:
        return False  # behind the camera or facing away
    corners = patch.centre + np.array([[-W / 2, -H / 2, 0], [W / 2, -H / 2, 0], [W / 2, H / 2, 0], [-W / 2, H / 2, 0]]) @ patch.R.T
    # sample the rim too: distortion bends straight edges outward
    t = np.linspace(0, 1, 9)[:, None]
    rim = np.concatenate([corners[i] + t * (corners[(i + 1) % 4] - corners[i]) for i in range(4)])
    cam = rim @ Rc.T + tc
    if np.any(cam[:, 2] <= 1e-3):
        return False
    px = project(cam, camera.K, camera.dist)
    h_img, w_img = image.shape
    x0 = int(np.floor(px[:, 0].min())) - 2
    x1 = int(np.ceil(px[:, 0].max())) + 3
    y0 = int(np.floor(px[:, 1].min())) - 2
    y1 = int(np.ceil(px[:, 1].max())) + 3
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, w_img), min(y1, h_img)
    if x1 <= x0 or y1 <= y0:
        return False
    nx, ny = x1 - x0, y1 - y0
    sub = (np.arange(s) + 0.5) / s - 0.5
    xs = (np.arange(x0, x1)[:, None] + sub[None, :]).ravel()
    ys = (np.arange(y0, y1)[:, None] + sub[None, :]).ravel()
    gx, gy = np.meshgrid(xs, ys)
    rays = undistort_pixels(np.stack([gx.ravel(), gy.ravel()], axis=1), camera.K, camera.dist)
    d = np.concatenate([rays, np.ones((rays.shape[0], 1))], axis=1)
    denom = d @ normal_c
    lam = np.where(np.abs(denom) > 1e-12, (normal_c @ p0) / np.where(denom == 0, 1, denom), -1.0)
    hit = lam[:, None] * d - p0
    axes_c = Rc @ patch.R
    lx = hit @ axes_c[:, 0]
    ly = hit @ axes_c[:, 1]
    u = (lx + W / 2) / W * tw - 0.5
    v = (H / 2 - ly) / H * th - 0.5
    inside = (lam > 0) & (u >= -0.5) & (u <= tw - 0.5) & (v >= -0.5) & (v <= th - 0.5)
    mapx = u.reshape(ny * s, nx * s).astype(np.float32)
    mapy = v.reshape(ny * s, nx * s).astype(np.float32)
    tex = cv2.remap(patch.texture, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    alpha = inside.reshape(ny * s, nx * s).astype(np.float32)
    a = alpha.reshape(ny, s, nx, s).mean(axis=(1, 3))
    c = (alpha * tex).reshape(ny, s, nx, s).mean(axis=(1, 3))
    region = image[y0:y1, x0:x1]
    image[y0:y1, x0:x1] = region * (1 - a) + c
    return True


def render(
    patches: list[Patch],
    camera: CameraModel,
    rvec_or_R,
    t,
    *,
    blur_sigma: float = 0.6,
    noise_sigma: float = 0.01,
    supersample: int = 4,
    background: tuple[float, float] = (0.3, 0.6),
    lighting: tuple[float, float] = (0.75, 1.05),
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Render one grey photo (uint8, shape (h, w)) of ``patches`` from camera pose (R|rvec, t).

    ``blur_sigma`` is the Gaussian PSF in pixels, ``noise_sigma`` the sensor noise as a fraction
    of full scale.
    """
    import cv2

    rng = rng if rng is not None else np.random.default_rng(0)
    Rc = np.asarray(rvec_or_R, float)
    if Rc.shape != (3, 3):
        Rc = cv2.Rodrigues(Rc.reshape(3))[0]
    tc = np.asarray(t, float).reshape(3)
    w, h = camera.image_size
    image = smooth_field((h, w), *background, rng)
    depth = [float((Rc @ p.centre + tc)[2]) for p in patches]
    for i in np.argsort(depth)[::-1]:
        _paint(image, patches[i], camera, Rc, tc, supersample)
    image *= smooth_field((h, w), *lighting, rng, cells=3)
    if blur_sigma > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_sigma)
    if noise_sigma > 0:
        image += rng.normal(0.0, noise_sigma, image.shape).astype(np.float32)
    return np.clip(image * 255.0 + 0.5, 0, 255).astype(np.uint8)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """World->camera (R, t) for a camera at ``eye`` looking at ``target`` (OpenCV axes:
    x right, y down, z forward)."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ eye
