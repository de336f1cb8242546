"""Synthetic site photos with known truth (for tests, benchmarks and rehearsals).

The design comes from the contract (a real layout read with :func:`egg.contracts.design.read`,
or the exact cylinder grid :func:`egg.contracts.design.cylinder_grid`); this module only puts
tags on its connections, moves them (the "deployed" state), and renders photos of them with a
known camera (:mod:`render`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.camera import CameraModel
from egg.contracts.design import Design

from .render import Patch, look_at, render, tag_patch


def tag_rotation(normal, along) -> np.ndarray:
    """Tag axes (columns x, y, z): z = ``normal``, x = ``along`` projected into the tag plane."""
    z = np.asarray(normal, float) / np.linalg.norm(normal)
    x = np.asarray(along, float) - np.dot(along, z) * z
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


@dataclass
class Scene:
    """The truth of a synthetic site: deployed node positions and the tags stuck on them."""

    ids: np.ndarray  # (n,) connection ids = tag ids
    nodes: np.ndarray  # (n, 3) true deployed nodes, metres
    normals: np.ndarray  # (n, 3) true tag normals
    patches: list[Patch]
    tag_size: float
    tag_offset: float


def deployed_scene(design: Design, displacement: dict[int, np.ndarray] | None = None, *, tag_size: float = 0.04,
                   tag_offset: float | None = None, rigid: tuple[np.ndarray, np.ndarray] | None = None,
                   tilt_sigma: float = 0.0, rng: np.random.Generator | None = None) -> Scene:
    """Tags on the design's connections, moved by ``displacement`` (id -> (3,) m), then the whole
    site moved by the rigid motion ``rigid = (R, t)`` (the measuring frame is arbitrary).
    ``tag_offset`` defaults to half the lamella thickness, as `egg deploy check` assumes."""
    if tag_offset is None:
        tag_offset = float(design.lamella.thickness) / 2
    rng = rng if rng is not None else np.random.default_rng(0)
    displacement = displacement or {}
    R0, t0 = rigid if rigid is not None else (np.eye(3), np.zeros(3))
    ids, nodes, normals, patches = [], [], [], []
    for c in design.connections:
        p = np.asarray(c.point, float) + np.asarray(displacement.get(c.id, np.zeros(3)))
        n = np.asarray(c.normal if c.normal is not None else (0.0, 0.0, 1.0), float)
        if tilt_sigma > 0:
            n = n + rng.normal(0, tilt_sigma, 3)
            n /= np.linalg.norm(n)
        R = tag_rotation(n, [1.0, 0.0, 0.0])
        p, R = R0 @ p + t0, R0 @ R
        ids.append(c.id)
        nodes.append(p)
        normals.append(R[:, 2])
        patches.append(tag_patch(c.id, tag_size, p + tag_offset * R[:, 2], R))
    return Scene(np.array(ids), np.array(nodes), np.array(normals), patches, tag_size, tag_offset)


def phone_camera(width: int = 4000, height: int = 3000, hfov_deg: float = 69.0,
                 dist=(0.08, -0.15, 0.0005, -0.0003, 0.05)) -> CameraModel:
    """A 12-megapixel phone-like camera (default 4000 x 3000, 69 deg horizontal field of view)."""
    f = width / 2 / np.tan(np.radians(hfov_deg) / 2)
    K = np.array([[f, 0, (width - 1) / 2 + 7.3], [0, f, (height - 1) / 2 - 5.1], [0, 0, 1]])
    return CameraModel(K, np.array(dist), (width, height))


def viewpoints(n: int, centre, distance: float, elevation_deg: float = 50.0, jitter: float = 0.1,
               rng: np.random.Generator | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` camera poses (R, t) on a ring around ``centre``, looking at it from above."""
    rng = rng if rng is not None else np.random.default_rng(1)
    centre = np.asarray(centre, float)
    poses = []
    for k in range(n):
        az = 2 * np.pi * k / n + rng.normal(0, 0.1)
        el = np.radians(elevation_deg) + rng.normal(0, 0.08)
        d = distance * (1 + rng.normal(0, jitter))
        eye = centre + d * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        target = centre + rng.normal(0, 0.05 * distance, 3)
        poses.append(look_at(eye, target, up=(0, 0, 1)))
    return poses


def photos(scene: Scene, camera: CameraModel, poses, *, blur_sigma: float = 0.8, noise_sigma: float = 0.01,
           rng: np.random.Generator | None = None) -> list[np.ndarray]:
    """Render one grey photo per pose."""
    rng = rng if rng is not None else np.random.default_rng(2)
    return [render(scene.patches, camera, R, t, blur_sigma=blur_sigma, noise_sigma=noise_sigma, rng=rng)
            for R, t in poses]


def corner_bias(detector, side_px: float = 40.0, blur_sigma: float = 0.8, noise_sigma: float = 0.01,
                n_tags: int = 24, seed: int = 1) -> tuple[float, float, int]:
    """Measure a detector's corner error on rendered tags of ``side_px`` pixels, tilted up to
    ~15 deg: returns (mean inward bias px, corner RMS error px, tags found). Inward = towards the
    tag centre (the contour bias of OpenCV's corners is inward)."""
    from .camera_model import project
    from .render import tag_corners_world

    rng = np.random.default_rng(seed)
    K = np.array([[1000.0, 0, 399.5], [0, 1000.0, 299.5], [0, 0, 1]])
    cam = CameraModel(K, np.zeros(5), (800, 600))
    size = side_px / 1000.0  # at 1 m with f = 1000 px
    patches, truth = [], {}
    for i in range(n_tags):
        c = np.array([(i % 6 - 2.5) * 0.1, (i // 6 - 1.5) * 0.1, 0.0])
        nrm = np.array([0, 0, 1.0]) + rng.normal(0, 0.25, 3)
        R = tag_rotation(nrm / np.linalg.norm(nrm), [np.cos(i), np.sin(i), 0])
        patches.append(tag_patch(i, size, c, R))
        truth[i] = tag_corners_world(size, c, R)
    Rc, tc = look_at([0, 0, 1.0], [0, 0, 0], up=[0, 1, 0])
    img = render(patches, cam, Rc, tc, blur_sigma=blur_sigma, noise_sigma=noise_sigma, rng=rng)
    inward, err = [], []
    for d in detector.detect(img):
        if d.tag not in truth:
            continue
        t = project(truth[d.tag] @ Rc.T + tc, K, cam.dist)
        e = d.corners - t
        out = (t - t.mean(axis=0)) / np.linalg.norm(t - t.mean(axis=0), axis=1, keepdims=True)
        inward.append(-(e * out).sum(axis=1))
        err.append(e)
    if not err:
        return float("nan"), float("nan"), 0
    return float(np.mean(inward)), float(np.sqrt(np.mean(np.sum(np.square(err), axis=-1)))), len(err)
