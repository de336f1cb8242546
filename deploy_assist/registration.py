"""Registration of the measured nodes to the target, and how well it is known.

Registering on all nodes would absorb the very deformation we want to measure, so with enough
supports we register on the supports only (they are fixed to the ground and should be where
the design puts them). One support may be bad (a wedge slipped, a tag misread): every subset of
three supports proposes a pose (:func:`egg.fit.fit`: Kabsch / Umeyama, PAMI 1991), the pose with
the most supports within ``inlier_tol`` (ties: least RMS) wins, and it is refitted on its
inliers. The fit is rigid plus, with four or more measured supports, one global scale factor
(Umeyama's similarity): a scale on the supports is no deformation of the grid but the residual
metric-scale error of the photo reconstruction (corner bias, print scale). A factor more than
2 % from 1 is flagged (a wrong ``--tag-size`` or a scaled print).

Covariance. The pose is perturbed in the target frame, x -> x + dtheta x (x - c) + dt
(+ ds (x - c) with a scale), c the weighted centroid of the fitted points, so a point x moves by
J(x) p with J(x) = [-[x - c]_x, I, (x - c)]. With per-point weights w_i = 1 / sigma_i^2 the
Gauss-Newton normal matrix is H = sum w_i J_i^T J_i and cov(p) = H^-1 (e.g. Hartley &
Zisserman, 2nd ed., Sec. 5.2); a node at x is then placed to within J(x) H^-1 J(x)^T.
The support scatter sigma is the larger of the residual estimate (sum |r|^2 / (3 n - dof)), the
supports' own measurement variance and ``tol.deploy_support_sigma``.

A registration is *sound* when it rests on at least 4 supports and places every node to within
``tol.deploy_registration_sound`` x tolerance (1 sigma): four supports along one line leave the
rotation about that line open, and the covariance shows it. Otherwise the grid is registered on
its **design shape**: a robust fit (iteratively reweighted least squares with Tukey's biweight,
c = 4.685 robust sigmas; Holland & Welsch 1977) of all measured nodes, the measured supports
held with their support sigma. The deviations of a grid are smooth, so the shape's N nodes are
weighted as ``tol.deploy_shape_regions`` independent points (weights scaled by regions / N): the
covariance then says honestly that the registration is only known to a few mm, and the verdicts
turn uncertain or borderline instead of confidently wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from egg.contracts.report import RegistrationRecord
from egg.fit import fit
from egg.tolerances import tol

#: Tukey's biweight constant (95 % efficiency at the normal distribution), in robust sigmas
TUKEY_C = 4.685
#: median of the length of an isotropic 3D Gaussian vector, in sigmas per axis
MEDIAN_NORM_3D = 1.5382


@dataclass
class Registration:
    """``measured -> target``: x_t = scale * R @ x_m + t. ``used``: connection ids fitted on;
    ``cov`` (6 or 7, 6 or 7) covariance (m^2, rad^2) of the pose perturbation about ``centre``
    (3,) m in the target frame (see the module docstring); ``sound``: see the module docstring;
    ``supports`` the supports that were measured."""

    method: str
    R: np.ndarray
    t: np.ndarray
    scale: float
    rms: float
    used: list[int]
    outliers: list[int] = field(default_factory=list)
    note: str = ""
    cov: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sound: bool = False
    supports: list[int] = field(default_factory=list)
    weights: dict[int, float] = field(default_factory=dict)  # per-axis weights (1/m^2) of the final fit

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(points) @ self.R.T + self.t

    def rotate(self, vectors: np.ndarray) -> np.ndarray:
        return np.asarray(vectors) @ self.R.T

    def point_cov(self, points: np.ndarray) -> np.ndarray:
        """(n, 3, 3) m^2: how well the registration places target-frame ``points`` (n, 3)."""
        J = pose_jacobian(np.asarray(points, float).reshape(-1, 3), self.centre, self.cov.shape[0] == 7)
        return J @ self.cov @ J.transpose(0, 2, 1)

    def point_sigma(self, points: np.ndarray) -> np.ndarray:
        """(n,) m: sqrt(trace) of :meth:`point_cov`."""
        return np.sqrt(np.maximum(np.trace(self.point_cov(points), axis1=1, axis2=2), 0.0))

    def record(self, sigma_max: float | None = None) -> RegistrationRecord:
        """The report's registration entry (``rms`` None when there is none)."""
        return RegistrationRecord(self.method, self.R, self.t, float(self.scale),
                                  float(self.rms) if np.isfinite(self.rms) else None, tuple(self.used),
                                  tuple(self.outliers), self.note, sound=self.sound, sigma_max=sigma_max,
                                  supports=tuple(self.supports))


def pose_jacobian(points: np.ndarray, centre: np.ndarray, with_scale: bool) -> np.ndarray:
    """(n, 3, 6|7): d(point) / d(dtheta, dt[, ds]) for target-frame ``points`` (n, 3)."""
    a = points - centre
    J = np.zeros((len(points), 3, 7 if with_scale else 6))
    J[:, 0, 1], J[:, 0, 2] = a[:, 2], -a[:, 1]  # -[a]_x
    J[:, 1, 0], J[:, 1, 2] = -a[:, 2], a[:, 0]
    J[:, 2, 0], J[:, 2, 1] = a[:, 1], -a[:, 0]
    J[:, :, 3:6] = np.eye(3)
    if with_scale:
        J[:, :, 6] = a
    return J


def pose_covariance(points: np.ndarray, weights: np.ndarray, with_scale: bool) -> tuple[np.ndarray, np.ndarray]:
    """(cov, centre) of a least-squares pose on target-frame ``points`` (n, 3) with per-point,
    per-axis weights ``weights`` (n,) in 1/m^2; a pose the points do not fix (collinear points)
    gets a huge variance along the free direction (pseudo-inverse of a regularised H)."""
    w = np.asarray(weights, float)
    centre = w @ points / w.sum()
    J = pose_jacobian(points, centre, with_scale)
    H = np.einsum("n,nki,nkj->ij", w, J, J)
    H += np.eye(H.shape[0]) * 1e-9 * np.trace(H)  # a free direction becomes a huge, finite variance
    return np.linalg.inv(H), centre


def _pose(src: np.ndarray, dst: np.ndarray, with_scale: bool, weights=None) -> tuple[np.ndarray, np.ndarray, float]:
    """(R, t, s) with dst ~ s R src + t: the toolkit's one similarity fit (Kabsch / Umeyama)."""
    f = fit(src, dst, weights=weights, with_scale=with_scale)
    return f.rotation, f.translation, f.scale


def _rms(R, t, s, src, dst):
    return float(np.sqrt(np.mean(np.sum((s * src @ R.T + t - dst) ** 2, axis=1))))


def _ransac_supports(src, dst, with_scale, inlier_tol):
    """Inlier mask of the best pose proposed by a triple of supports, or None."""
    best = None
    for trio in combinations(range(len(src)), 3):
        idx = list(trio)
        if np.linalg.matrix_rank(src[idx] - src[idx].mean(axis=0), tol=tol.deploy_collinear) < 2:
            continue  # collinear supports fix no rotation about their line
        R, t, s = _pose(src[idx], dst[idx], with_scale)
        err = np.linalg.norm(s * src @ R.T + t - dst, axis=1)
        inl = err < inlier_tol
        key = (int(inl.sum()), -float(np.sqrt(np.mean(err[inl] ** 2))) if inl.any() else -np.inf)
        if best is None or key > best[0]:
            best = (key, inl)
    return None if best is None else best[1]


def register(measured: dict[int, np.ndarray], target: dict[int, np.ndarray], supports: list[int], *,
             inlier_tol: float = 2 * tol.deploy_node, with_scale: bool = False,
             variances: dict[int, float] | None = None, tolerance: float = tol.deploy_node) -> Registration:
    """Register ``measured`` (id -> (3,) m) onto ``target`` (id -> (3,) m) using ``supports``;
    ``variances`` id -> per-axis measurement variance of a node (m^2, default 0); ``tolerance``
    (m) the node tolerance that decides whether the registration is sound."""
    variances = variances or {}
    common = [s for s in supports if s in measured and s in target]
    ids = [i for i in measured if i in target]
    if len(ids) < 3:
        return Registration("none", np.eye(3), np.zeros(3), 1.0, float("nan"), [], supports=common,
                            note="fewer than 3 nodes measured; cannot place the measurement in the target frame")
    all_pts = np.array([target[i] for i in ids])
    held, out, var = common, [], 0.0
    if len(common) >= 3:
        src = np.array([measured[s] for s in common])
        dst = np.array([target[s] for s in common])
        scaled = with_scale and len(common) >= 4  # a scale needs a spare support to stay robust
        inl = _ransac_supports(src, dst, scaled, inlier_tol)
        if inl is not None and inl.sum() >= 3:
            held = [common[k] for k in np.flatnonzero(inl)]
            out = [common[k] for k in np.flatnonzero(~inl)]
        if inl is not None and inl.sum() >= 4:
            R, t, s = _pose(src[inl], dst[inl], scaled)
            res = s * src[inl] @ R.T + t - dst[inl]
            dof = 3 * int(inl.sum()) - (7 if scaled else 6)
            var = max(float(np.sum(res**2)) / max(dof, 1), tol.deploy_support_sigma**2,
                      max(variances.get(c, 0.0) for c in held))
            cov, centre = pose_covariance(dst[inl], np.full(int(inl.sum()), 1 / var), scaled)
            reg = Registration("supports-ransac-umeyama-scale" if scaled else "supports-ransac-kabsch", R, t, s,
                               _rms(R, t, s, src[inl], dst[inl]), held, out, cov=cov, centre=centre,
                               supports=common, weights={c: 1 / var for c in held})
            reg.sound = float(reg.point_sigma(all_pts).max()) <= tol.deploy_registration_sound * tolerance
            notes = []
            if out:
                notes.append(f"support(s) {out} disagree with the others by more than {inlier_tol * 1000:.0f} mm and "
                             "were left out")
            if abs(s - 1) > tol.deploy_scale_warn:
                notes.append(f"the measurement is {abs(s - 1) * 100:.1f} % too {'small' if s > 1 else 'large'} on the "
                             "supports: check --tag-size against the printed tags (measure the scale bar on the sheet)")
            reg.note = "; ".join(notes)
            if reg.sound:
                return reg
    return register_on_shape(measured, target, held, variances, outliers=out, support_var=var, inlier_tol=inlier_tol)


def register_on_shape(measured: dict[int, np.ndarray], target: dict[int, np.ndarray], supports: list[int],
                      variances: dict[int, float] | None = None, *, outliers: list[int] | None = None,
                      support_var: float = 0.0, inlier_tol: float = 2 * tol.deploy_node,
                      iterations: int = 30) -> Registration:
    """Rigid registration on the design shape (all measured nodes, robust), the measured
    ``supports`` held with the support sigma (or ``support_var``, m^2 per axis, the scatter a fit
    on the supports found, when larger); see the module docstring. The shape alone is fitted
    first; a support further than ``inlier_tol`` from it is left out. Lengths in m."""
    variances = variances or {}
    ids = [i for i in measured if i in target]
    src = np.array([measured[i] for i in ids])
    dst = np.array([target[i] for i in ids])
    support_ids = set(supports)
    is_support = np.array([i in support_ids for i in ids])
    meas_var = np.array([variances.get(i, 0.0) for i in ids])
    sup_var = np.maximum(max(tol.deploy_support_sigma**2, support_var), meas_var)
    regions = min(1.0, tol.deploy_shape_regions / max(int((~is_support).sum()), 1))
    outliers = list(outliers or [])
    R, t, s = _pose(src, dst, False)
    held = np.zeros(len(ids), bool)
    for stage in range(2):  # the shape alone, then the shape with the supports that agree with it
        w = np.ones(len(ids))
        for _ in range(iterations):
            r = np.linalg.norm(src @ R.T + t - dst, axis=1)
            free = r[~held]
            sigma = max(float(np.median(free)) / MEDIAN_NORM_3D, tol.deploy_support_sigma)
            u = r / (TUKEY_C * sigma)
            tukey = np.where(u < 1, (1 - u**2) ** 2, 0.0)
            new = np.where(held, 1 / sup_var, tukey * regions / (sigma**2 + meas_var))
            if new.sum() <= 0:
                break
            R, t, s = _pose(src, dst, False, weights=new)
            if np.allclose(new, w, rtol=1e-6, atol=0):
                break
            w = new
        if stage == 0:
            r = np.linalg.norm(src @ R.T + t - dst, axis=1)
            held = is_support & (r < inlier_tol)
            outliers += [ids[k] for k in np.flatnonzero(is_support & ~held)]
    cov, centre = pose_covariance(dst, w, False)
    keep = w > 0
    used = [ids[k] for k in np.flatnonzero(keep)]
    n_sup = int(held.sum())
    note = (f"only {n_sup} well-placed support(s) measured; the grid was registered on its design shape "
            f"(robust fit of {len(used)} nodes, scatter {sigma * 1000:.1f} mm), which hides part of the "
            "deformation")
    return Registration("design-shape-robust", R, t, 1.0, _rms(R, t, 1.0, src[keep], dst[keep]), used,
                        sorted(set(outliers)), note, cov=cov, centre=centre, sound=False, supports=list(supports),
                        weights={ids[k]: float(w[k]) for k in np.flatnonzero(keep)})


def relative_cov(cov: np.ndarray, points: np.ndarray, fit_index: np.ndarray, fit_weights: np.ndarray,
                 with_scale: bool) -> np.ndarray:
    """(n, 3, 3) m^2: the covariance of each point's error relative to a pose fitted (weighted
    least squares) on the points ``fit_index`` - what is left of the measurement error once a
    registration on those points has removed the common motion.

    ``cov`` (3n, 3n) joint covariance of ``points`` (n, 3) m; ``fit_weights`` (f,) per-axis
    weights. Linearised: the fitted pose is p = L e_F with L = H^-1 sum_i w_i J_i^T (J of
    :func:`pose_jacobian`), so point k is left with e_k - J_k L e_F, whose covariance is
    C_kk - J_k L C_Fk - (J_k L C_Fk)^T + J_k L C_FF L^T J_k^T. A motion common to all points
    (the gauge of the reconstruction) cancels exactly."""
    points = np.asarray(points, float)
    fit_index = np.asarray(fit_index, int)
    w = np.asarray(fit_weights, float)
    n, f = len(points), len(fit_index)
    centre = w @ points[fit_index] / w.sum()
    J = pose_jacobian(points, centre, with_scale)  # (n, 3, p)
    JF = J[fit_index]
    H = np.einsum("f,fki,fkj->ij", w, JF, JF)
    L = np.linalg.solve(H + np.eye(H.shape[0]) * 1e-12 * np.trace(H),
                        (w[:, None, None] * JF).transpose(2, 0, 1).reshape(-1, 3 * f))  # (p, 3f)
    rows = (3 * fit_index[:, None] + np.arange(3)).ravel()
    X = (L @ cov[rows, :]).reshape(-1, n, 3).transpose(1, 0, 2)  # (n, p, 3): L C_F,k
    Y = L @ cov[np.ix_(rows, rows)] @ L.T
    JX = J @ X  # (n, 3, 3)
    Ckk = np.stack([cov[3 * k: 3 * k + 3, 3 * k: 3 * k + 3] for k in range(n)])
    return Ckk - JX - JX.transpose(0, 2, 1) + J @ Y @ J.transpose(0, 2, 1)
