"""Tag poses in 3D from photos: multi-view bundle adjustment, or a single-photo quick mode.

Unknowns: every camera pose (R_p, t_p), world->camera, and every tag pose (R_k, c_k) with the
tag's black square of known side ``tag_size`` - the metric scale of the whole reconstruction.
Residuals: the reprojection of the four tag corners (TL TR BR BL, tag frame
(-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, -s/2, 0), as OpenCV's SOLVEPNP_IPPE_SQUARE)
through the calibrated camera (pinhole + OpenCV distortion) minus the detected corners
(Triggs et al., "Bundle adjustment - a modern synthesis", 2000). Solved with scipy's
``least_squares`` (trust-region reflective, sparse Jacobian by grouped finite differences,
soft-L1 robust loss). The gauge (rigid motion of the whole scene) is fixed by holding the
first camera; the registration on the supports then places the result in the target frame.

Initialisation from the design: each camera by ``solvePnPRansac(SOLVEPNP_SQPNP)`` of the
detected tag centres against the design's tag centres; each tag by ``SOLVEPNP_IPPE_SQUARE``
(two solutions, the planar flip; Collins & Bartoli 2014), keeping the candidate with the least
reprojection error over all its views, or - from a single view - the one whose normal agrees
with the design normal when both fit.

Self-calibration: five more unknowns, a relative change ``a`` of the focal length (fx, fy ->
(1 + a) fx, (1 + a) fy), changes of k1 and k2 and a shift of the principal point (in image
widths), each with a Gaussian prior around the given camera (``tol.deploy_prior_focal``,
``deploy_prior_k1``, ``deploy_prior_k2``, ``deploy_prior_centre``, 1 sigma) added as residuals
sigma_corner * (value / sigma_prior). Views from several directions at several distances
constrain both (the tag side fixes the scale, the multi-view geometry the focal length, tags
all over the image k1 and k2); where they do not, the prior keeps the given value. The posterior
sigma (from the same normal matrix) says which case it is: a parameter counts as refined when
its posterior sigma is below half its prior. Not done in the single-photo mode.

Node position: the tag sits on the lamella with its centre ``tag_offset`` in front of the node
along the tag normal, so node = c_k - tag_offset * n_k.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse
from scipy.optimize import least_squares

from egg.contracts.camera import CameraModel
from egg.tolerances import tol

from .camera_model import project


def rodrigues(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) -> rotation matrices (n, 3, 3) (Rodrigues' formula)."""
    r = np.asarray(r, float).reshape(-1, 3)
    theta = np.linalg.norm(r, axis=1)
    small = theta < 1e-12
    k = r / np.where(small, 1.0, theta)[:, None]
    Kx = np.zeros((r.shape[0], 3, 3))
    Kx[:, 0, 1], Kx[:, 0, 2], Kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    Kx[:, 1, 0], Kx[:, 2, 0], Kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s = np.where(small, 0.0, np.sin(theta))[:, None, None]
    c = np.where(small, 0.0, 1 - np.cos(theta))[:, None, None]
    return np.eye(3)[None] + s * Kx + c * (Kx @ Kx)


def square_corners(tag_size: float) -> np.ndarray:
    """Object points (4, 3) of the black square, OpenCV's IPPE_SQUARE order."""
    h = tag_size / 2
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def square_centre(corners: np.ndarray) -> np.ndarray:
    """Image of the square's centre: intersection of the diagonals (exact under perspective)."""
    a, b, c, d = corners
    A = np.stack([c - a, -(d - b)], axis=1)
    if abs(np.linalg.det(A)) < 1e-9:
        return corners.mean(axis=0)
    s = np.linalg.solve(A, b - a)[0]
    return a + s * (c - a)


@dataclass
class TagEstimate:
    """A reconstructed tag. ``centre``/``node`` (3,) m, ``R`` (3, 3) columns = tag axes (z = normal),
    ``cov`` (3, 3) m^2 covariance of the node, ``views`` photos used, ``rms_px`` reprojection RMS,
    ``photos`` the names of the photos it was measured in."""

    tag: int
    centre: np.ndarray
    R: np.ndarray
    node: np.ndarray
    cov: np.ndarray
    views: int
    rms_px: float
    photos: tuple[str, ...] = ()

    @property
    def normal(self) -> np.ndarray:
        return self.R[:, 2]

    @property
    def sigma(self) -> float:
        """1-sigma 3D position uncertainty of the node (m): sqrt(trace(cov))."""
        return float(np.sqrt(max(np.trace(self.cov), 0.0)))


@dataclass
class Reconstruction:
    mode: str  # "bundle" or "single-photo"
    tags: dict[int, TagEstimate]
    cameras: list[tuple[np.ndarray, np.ndarray] | None]
    rejected: list[dict] = field(default_factory=list)  # {"tag", "photo", "reason"}
    photo_notes: list[dict] = field(default_factory=list)  # {"photo", "reason"}
    rms_px: float = float("nan")
    seconds: float = 0.0
    #: the intrinsics refined by the bundle adjustment (see the module docstring), or None:
    #: {"focal_given", "focal", "focal_sigma" (px), "k1_given", "k1", "k1_sigma", "k2_given", "k2",
    #: "k2_sigma", "centre_given", "centre", "centre_sigma" ([x, y] px), "refined"}
    calibration: dict | None = None
    #: the joint covariance (3 n, 3 n) m^2 of the tag centres listed in ``cov_tags``, in the
    #: reconstruction's frame (first camera held fixed: it includes that gauge's rigid motion)
    position_cov: np.ndarray | None = None
    cov_tags: tuple[int, ...] = ()


def _pose_from_centres(obs: dict[int, np.ndarray], design_centres: dict[int, np.ndarray], camera: CameraModel):
    import cv2

    ids = [t for t in obs if t in design_centres]
    if len(ids) < 4:
        return None, f"only {len(ids)} known tags; at least 4 are needed to place the camera"
    obj = np.array([design_centres[t] for t in ids], np.float64)
    img = np.array([square_centre(obs[t]) for t in ids], np.float64)
    thresh = max(8.0, 0.02 * max(camera.image_size))
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(obj, img, camera.K, camera.dist, iterationsCount=200,
                                                 reprojectionError=thresh, confidence=0.999,
                                                 flags=cv2.SOLVEPNP_SQPNP)
    if not ok or inliers is None or len(inliers) < 4:
        return None, "the tags seen do not fit the design from any camera position"
    inl = inliers.ravel()
    rvec, tvec = cv2.solvePnPRefineLM(obj[inl], img[inl], camera.K, camera.dist, rvec, tvec)
    return (cv2.Rodrigues(rvec)[0], tvec.ravel()), None


def _tag_candidates(corners: np.ndarray, tag_size: float, camera: CameraModel, cam_pose):
    """IPPE_SQUARE solutions of one view, as world poses (R_tag, centre) with their errors."""
    import cv2

    n, rvecs, tvecs, errs = cv2.solvePnPGeneric(square_corners(tag_size), corners.astype(np.float64),
                                               camera.K, camera.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    Rc, tc = cam_pose
    out = []
    for k in range(n):
        Rt = cv2.Rodrigues(rvecs[k])[0]
        out.append((Rc.T @ Rt, Rc.T @ (tvecs[k].ravel() - tc), float(np.ravel(errs)[k])))
    return out


def _side(corners: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)))


def _score(cands, poses, observed, camera, tag_size) -> np.ndarray:
    """Mean (over views) RMS corner error of each candidate tag pose. ``observed`` (V, 4, 2)."""
    if not cands:
        return np.zeros(0)
    L = square_corners(tag_size)
    X = np.array([c + L @ Rt.T for Rt, c, _ in cands])  # (C, 4, 3) world
    Rc = np.array([p[0] for p in poses])  # (V, 3, 3)
    tc = np.array([p[1] for p in poses])  # (V, 3)
    Xc = np.einsum("vij,ckj->vcki", Rc, X) + tc[:, None, None, :]
    uv = project(Xc.reshape(-1, 3), camera.K, camera.dist).reshape(len(poses), len(cands), 4, 2)
    err = np.sqrt(np.mean(np.sum((uv - observed[:, None]) ** 2, axis=3), axis=2))  # (V, C)
    return err.mean(axis=0)


def tag_covariances(J, nc: int, n_tags: int) -> np.ndarray:
    """(n_tags, 6, 6) blocks of (J^T J)^-1 for the tag parameters, via the Schur complement of
    the ``nc`` camera parameters; NaN where a block is singular."""
    return schur_covariances(J, nc, n_tags)[0]


def schur_covariances(J, nc: int, n_tags: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tag blocks (n_tags, 6, 6), camera block (nc, nc), tag positions (3 n_tags, 3 n_tags)) of
    (J^T J)^-1, where the first ``nc`` columns of ``J`` are the shared (camera, intrinsics)
    parameters and the tags follow, 6 each (rotation, position): the Schur complement
    S = A - B D^-1 B^T of the block-diagonal tag part D gives the camera block S^-1, the tag
    blocks D^-1 + D^-1 B^T S^-1 B D^-1 and the cross terms between tags D_k^-1 B_k^T S^-1 B_l D_l^-1
    (Triggs et al. 2000, Sec. 6)."""
    JtJ = (J.T @ J).toarray()
    D = np.array([JtJ[nc + 6 * k: nc + 6 * k + 6, nc + 6 * k: nc + 6 * k + 6] for k in range(n_tags)])
    try:
        Dinv = np.linalg.inv(D)
    except np.linalg.LinAlgError:
        Dinv = np.linalg.pinv(D)
    if nc == 0:
        pos = np.zeros((3 * n_tags, 3 * n_tags))
        for k in range(n_tags):
            pos[3 * k: 3 * k + 3, 3 * k: 3 * k + 3] = Dinv[k, 3:, 3:]
        return Dinv, np.zeros((0, 0)), pos
    A = JtJ[:nc, :nc]
    Bk = JtJ[:nc, nc:].reshape(nc, n_tags, 6).transpose(1, 0, 2)  # (T, nc, 6)
    BD = Bk @ Dinv  # (T, nc, 6)
    S = A - np.einsum("kni,kmi->nm", BD, Bk)
    Sinv = np.linalg.pinv(S)
    M = BD[:, :, 3:].transpose(1, 0, 2).reshape(nc, 3 * n_tags)
    pos = M.T @ Sinv @ M
    for k in range(n_tags):
        pos[3 * k: 3 * k + 3, 3 * k: 3 * k + 3] += Dinv[k, 3:, 3:]
    return Dinv + np.einsum("kni,nm,kmj->kij", BD, Sinv, BD), Sinv, pos


def _rotvec(R: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(R, np.float64))[0].ravel()


def reconstruct(photos_obs: list[dict[int, np.ndarray]], camera: CameraModel, design_centres: dict[int, np.ndarray],
                design_normals: dict[int, np.ndarray], tag_size: float, tag_offset: float = 0.0, *,
                min_views: int = 1, corner_sigma_px: float = 0.15, photo_names: list[str] | None = None,
                progress=None) -> Reconstruction:
    """Reconstruct tag poses and nodes.

    ``photos_obs``: per photo, tag id -> detected corners (4, 2) px (duplicates and unknown ids
    already removed). ``design_centres``/``design_normals``: tag id -> design tag centre (3,) m /
    unit normal, used only to initialise and to resolve the planar flip. With one photo the quick
    mode runs (per-tag poses, lower accuracy: depth error grows with distance squared).
    ``corner_sigma_px`` is the assumed corner noise (1 sigma) for the uncertainty.
    """
    import time

    t_start = time.perf_counter()
    names = photo_names or [f"photo {i}" for i in range(len(photos_obs))]
    single = len(photos_obs) == 1
    mode = "single-photo" if single else "bundle"
    if single:
        min_views = 1
    rejected, notes = [], []
    cams: list = []
    why_not: dict[int, str] = {}
    for i, obs in enumerate(photos_obs):
        pose, why = _pose_from_centres(obs, design_centres, camera)
        cams.append(pose)
        if pose is None:
            why_not[i] = why
            notes.append({"photo": names[i], "reason": why})
    if not single and sum(c is not None for c in cams) == 1:
        single, mode, min_views = True, "single-photo", 1  # only one photo could be placed
    # observations of tags in placed photos
    seen: dict[int, list[int]] = {}
    for i, obs in enumerate(photos_obs):
        if cams[i] is None:
            for t in obs:
                rejected.append({"tag": int(t), "photo": names[i], "reason": f"photo not usable: {why_not[i]}"})
            continue
        for t in obs:
            seen.setdefault(t, []).append(i)
    tag_init: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for t, views in sorted(seen.items()):
        if len(views) < min_views:
            rejected.append({"tag": int(t), "photo": names[views[0]],
                             "reason": f"seen in only {len(views)} usable photo; needs {min_views} - take another photo that shows it"})
            continue
        # IPPE candidates from the (up to) three views where the tag looks largest, each scored
        # by its mean reprojection error over all views of the tag (vectorised)
        by_size = sorted(views, key=lambda i: -_side(photos_obs[i][t]))[:3]
        cands = []
        for i in by_size:
            cands += _tag_candidates(photos_obs[i][t], tag_size, camera, cams[i])
        scores = _score(cands, [cams[i] for i in views], np.array([photos_obs[i][t] for i in views]),
                        camera, tag_size)
        best = int(np.argmin(scores))
        if len(views) == 1 and t in design_normals:  # (single-photo mode, or a tag seen once)
            # planar flip: among solutions that fit about as well, trust the design normal
            fits = [k for k in range(len(cands)) if scores[k] <= 2 * scores[best] + 0.5]
            best = max(fits, key=lambda k: float(cands[k][0][:, 2] @ design_normals[t]))
        tag_init[t] = (cands[best][0], cands[best][1])
    if not tag_init:
        return Reconstruction(mode, {}, cams, rejected, notes, seconds=time.perf_counter() - t_start)

    tag_ids = sorted(tag_init)
    tcol = {t: k for k, t in enumerate(tag_ids)}
    used_cams = sorted({i for t in tag_ids for i in seen[t]})
    fixed = used_cams[0]
    free = [i for i in used_cams if i != fixed]
    ccol = {i: k for k, i in enumerate(free)}
    obs_cam, obs_tag, obs_uv = [], [], []
    for t in tag_ids:
        for i in seen[t]:
            obs_cam.append(i)
            obs_tag.append(t)
            obs_uv.append(photos_obs[i][t])
    obs_cam = np.array(obs_cam)
    obs_tag = np.array(obs_tag)
    obs_uv = np.array(obs_uv, float)
    keep = np.ones(len(obs_cam), bool)
    L = square_corners(tag_size)
    cam_params = np.array([np.concatenate([_rotvec(cams[i][0]), cams[i][1]]) for i in range(len(cams)) if cams[i] is not None] or [np.zeros(6)])
    cam_index = {i: k for k, i in enumerate([i for i in range(len(cams)) if cams[i] is not None])}
    x_tags = np.array([np.concatenate([_rotvec(tag_init[t][0]), tag_init[t][1]]) for t in tag_ids])
    x_cams = np.array([cam_params[cam_index[i]] for i in free]).reshape(-1, 6)
    fixed_pose = cam_params[cam_index[fixed]]

    ng = 0 if single else 5  # self-calibration: focal change a, k1, k2, principal point (module docstring)
    prior = np.array([tol.deploy_prior_focal, tol.deploy_prior_k1, tol.deploy_prior_k2,
                      tol.deploy_prior_centre, tol.deploy_prior_centre])

    def unpack(x):
        nc = ng + len(free) * 6
        return x[ng:nc].reshape(-1, 6), x[nc:].reshape(-1, 6)

    def intrinsics(x):
        if not ng:
            return camera.K, camera.dist
        K, dist = camera.K.copy(), np.array(camera.dist, float)
        K[0, 0] *= 1 + x[0]
        K[0, 1] *= 1 + x[0]
        K[1, 1] *= 1 + x[0]
        dist[0] += x[1]
        dist[1] += x[2]
        K[0, 2] += x[3] * camera.image_size[0]
        K[1, 2] += x[4] * camera.image_size[0]
        return K, dist

    def residuals(x, sel):
        xc, xt = unpack(x)
        K, dist = intrinsics(x)
        allc = np.vstack([fixed_pose[None], xc])
        ci = np.array([0 if i == fixed else 1 + ccol[i] for i in obs_cam[sel]])
        ti = np.array([tcol[t] for t in obs_tag[sel]])
        Rt = rodrigues(xt[:, :3])[ti]
        Xw = xt[ti, 3:][:, None, :] + np.einsum("nij,cj->nci", Rt, L)
        Rc = rodrigues(allc[:, :3])[ci]
        Xc = np.einsum("nij,ncj->nci", Rc, Xw) + allc[ci, 3:][:, None, :]
        uv = project(Xc.reshape(-1, 3), K, dist).reshape(-1, 4, 2)
        r = (uv - obs_uv[sel]).ravel()
        return np.concatenate([r, corner_sigma_px * x[:ng] / prior[:ng]]) if ng else r

    def sparsity(sel):
        n_obs = int(sel.sum())
        nc = ng + len(free) * 6
        S = scipy.sparse.lil_matrix((8 * n_obs + ng, nc + 6 * len(tag_ids)), dtype=np.int8)
        for r, (i, t) in enumerate(zip(obs_cam[sel], obs_tag[sel])):
            rows = slice(8 * r, 8 * r + 8)
            if i != fixed:
                S[rows, ng + 6 * ccol[i]: ng + 6 * ccol[i] + 6] = 1
            S[rows, nc + 6 * tcol[t]: nc + 6 * tcol[t] + 6] = 1
        S[: 8 * n_obs, :ng] = 1
        for g in range(ng):
            S[8 * n_obs + g, g] = 1
        return S.tocsr()

    def corner_residuals(x, sel):
        return residuals(x, sel)[: 8 * int(sel.sum())]

    x = np.concatenate([np.zeros(ng), x_cams.ravel(), x_tags.ravel()])
    # a start far off (a wrong calibration: corners tens of px off) is first brought in with the
    # robust loss's scale at the typical residual - with 1 px the soft-L1 loss acts like L1 there
    # and the trust region crawls - then refined at 1 px
    start = np.median(np.abs(corner_residuals(x, keep)))
    if start > 2.0:
        x = least_squares(residuals, x, jac_sparsity=sparsity(keep), method="trf", loss="soft_l1",
                          f_scale=float(3 * start), x_scale="jac", max_nfev=30, ftol=1e-4, args=(keep,)).x
    result = None
    for round_ in range(3):
        sel = keep.copy()
        result = least_squares(residuals, x, jac_sparsity=sparsity(sel), method="trf", loss="soft_l1",
                               f_scale=1.0, x_scale="jac", max_nfev=60, ftol=1e-6, args=(sel,))
        x = result.x
        if progress is not None:
            progress("bundle adjustment", round_ + 1, 3)
        r_all = corner_residuals(x, np.ones(len(keep), bool)).reshape(-1, 8)
        per_obs = np.sqrt(np.mean(r_all.reshape(-1, 4, 2) ** 2 * 2, axis=(1, 2)))
        med = float(np.median(per_obs[keep])) if keep.any() else 0.0
        new_keep = per_obs < max(3.0, 6.0 * med)
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
        if single:
            break
    if progress is not None:
        progress("bundle adjustment", 3, 3)
    r_all = corner_residuals(x, np.ones(len(keep), bool)).reshape(-1, 4, 2)
    per_obs = np.sqrt(np.mean(np.sum(r_all**2, axis=2), axis=1))
    for k in np.flatnonzero(~keep):
        rejected.append({"tag": int(obs_tag[k]), "photo": names[obs_cam[k]],
                         "reason": f"corners do not fit the other views ({per_obs[k]:.1f} px off); ignored in this photo"})

    # covariance of the tag centres from the Gauss-Newton normal matrix J^T J (corner noise
    # corner_sigma_px, or the RMS actually reached per coordinate when that is larger: a camera
    # model that fits badly must not look precise), by the Schur complement over the camera
    # block: tags only couple through cameras, so their block of J^T J is block-diagonal
    # (Triggs et al. 2000, Sec. 6)
    J = result.jac if scipy.sparse.issparse(result.jac) else scipy.sparse.csr_matrix(result.jac)
    nc = ng + len(free) * 6
    rms_all = float(np.sqrt(np.mean(np.sum(r_all[keep] ** 2, axis=2)))) if keep.any() else float("nan")
    sigma_px = max(corner_sigma_px, rms_all / np.sqrt(2)) if np.isfinite(rms_all) else corner_sigma_px
    blocks, cam_cov, pos_cov = schur_covariances(J, nc, len(tag_ids))
    tag_cov = blocks * sigma_px**2
    calibration = None
    if ng:
        K, dist = intrinsics(x)
        sig = np.sqrt(np.maximum(np.diag(cam_cov)[:ng], 0.0)) * sigma_px
        calibration = {"focal_given": float(camera.K[0, 0]), "focal": float(K[0, 0]),
                       "focal_sigma": float(sig[0] * camera.K[0, 0]), "k1_given": float(camera.dist[0]),
                       "k1": float(dist[0]), "k1_sigma": float(sig[1]), "k2_given": float(camera.dist[1]),
                       "k2": float(dist[1]), "k2_sigma": float(sig[2]),
                       "centre_given": [float(camera.K[0, 2]), float(camera.K[1, 2])],
                       "centre": [float(K[0, 2]), float(K[1, 2])],
                       "centre_sigma": [float(sig[3] * camera.image_size[0]), float(sig[4] * camera.image_size[0])],
                       "refined": bool(np.any(sig < 0.5 * prior))}
    xc, xt = unpack(x)
    Rts = rodrigues(xt[:, :3])
    tags: dict[int, TagEstimate] = {}
    for t in tag_ids:
        k = tcol[t]
        mine = (obs_tag == t) & keep
        if mine.sum() < min_views:
            rejected.append({"tag": int(t), "photo": "", "reason": f"only {int(mine.sum())} consistent views left; needs {min_views}"})
            continue
        c = xt[k, 3:]
        R = Rts[k]
        node = c - tag_offset * R[:, 2]
        block = tag_cov[k, 3:, 3:]
        rms = float(np.sqrt(np.mean(np.sum(r_all[mine] ** 2, axis=2))))
        tags[int(t)] = TagEstimate(int(t), c, R, node, block, int(mine.sum()), rms,
                                   tuple(names[i] for i in obs_cam[mine]))
    out_cams: list = [None] * len(cams)
    for i in used_cams:
        p = fixed_pose if i == fixed else xc[ccol[i]]
        out_cams[i] = (rodrigues(p[:3])[0], p[3:].copy())
    return Reconstruction(mode, tags, out_cams, rejected, notes, rms_all, time.perf_counter() - t_start, calibration,
                          pos_cov * sigma_px**2, tuple(int(t) for t in tag_ids))
