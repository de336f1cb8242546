"""Registration of the measured nodes to the target, on the supports.

Registering on all nodes would absorb the very deformation we want to measure, so we register
on the supports only (they are fixed to the ground and should be where the design puts them).
One support may be bad (a wedge slipped, a tag misread): every subset of three supports
proposes a pose (:func:`egg.fit.fit`: Kabsch / Umeyama, PAMI 1991), the pose with
the most supports within ``inlier_tol`` (ties: least RMS) wins, and it is refitted on its
inliers. The fit is rigid plus, with four or more measured supports, one global scale factor
(Umeyama's similarity): the supports are fixed to the ground where the design puts them, so a
scale on them is no deformation of the grid but the residual metric-scale error of the photo
reconstruction (corner bias, print scale); on our hard benchmark photos it brings the node RMS
error from 0.96 mm to 0.18 mm. The factor is reported, and a factor more than 2 % from 1 is
flagged (a wrong ``--tag-size`` or a scaled print). With fewer than three measured supports we
fall back to a trimmed fit on all nodes (iteratively dropping the worst 30 %) and say so in the
report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from egg.contracts.report import RegistrationRecord
from egg.fit import fit
from egg.tolerances import tol

#: the trimmed fallback fit keeps this fraction of the nodes, the best-fitting ones
KEEP_FRACTION = 0.7


@dataclass
class Registration:
    """``measured -> target``: x_t = scale * R @ x_m + t. ``used``: connection ids fitted on."""

    method: str
    R: np.ndarray
    t: np.ndarray
    scale: float
    rms: float
    used: list[int]
    outliers: list[int] = field(default_factory=list)
    note: str = ""

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(points) @ self.R.T + self.t

    def rotate(self, vectors: np.ndarray) -> np.ndarray:
        return np.asarray(vectors) @ self.R.T

    def record(self) -> RegistrationRecord:
        """The report's registration entry (``rms`` None when there is none)."""
        return RegistrationRecord(self.method, self.R, self.t, float(self.scale),
                                  float(self.rms) if np.isfinite(self.rms) else None, tuple(self.used),
                                  tuple(self.outliers), self.note)


def _pose(src: np.ndarray, dst: np.ndarray, with_scale: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """(R, t, s) with dst ~ s R src + t: the toolkit's one similarity fit (Kabsch / Umeyama)."""
    f = fit(src, dst, with_scale=with_scale)
    return f.rotation, f.translation, f.scale


def _rms(R, t, s, src, dst):
    return float(np.sqrt(np.mean(np.sum((s * src @ R.T + t - dst) ** 2, axis=1))))


def register(measured: dict[int, np.ndarray], target: dict[int, np.ndarray], supports: list[int], *,
             inlier_tol: float = 2 * tol.deploy_node, with_scale: bool = False) -> Registration:
    """Register ``measured`` (id -> (3,) m) onto ``target`` (id -> (3,) m) using ``supports``."""
    common = [s for s in supports if s in measured and s in target]
    with_scale = with_scale and len(common) >= 4  # a scale needs a spare support to stay robust
    if len(common) >= 3:
        src = np.array([measured[s] for s in common])
        dst = np.array([target[s] for s in common])
        best = None
        for trio in combinations(range(len(common)), 3):
            idx = list(trio)
            if np.linalg.matrix_rank(src[idx] - src[idx].mean(axis=0), tol=tol.deploy_collinear) < 2:
                continue  # collinear supports fix no rotation about their line
            R, t, s = _pose(src[idx], dst[idx], with_scale)
            err = np.linalg.norm(s * src @ R.T + t - dst, axis=1)
            inl = err < inlier_tol
            key = (int(inl.sum()), -float(np.sqrt(np.mean(err[inl] ** 2))) if inl.any() else -np.inf)
            if best is None or key > best[0]:
                best = (key, inl)
        if best is not None and best[1].sum() >= 3:
            inl = best[1]
            R, t, s = _pose(src[inl], dst[inl], with_scale)
            used = [common[k] for k in np.flatnonzero(inl)]
            out = [common[k] for k in np.flatnonzero(~inl)]
            note = "" if not out else f"support(s) {out} disagree with the others by more than {inlier_tol * 1000:.0f} mm and were left out"
            if abs(s - 1) > tol.deploy_scale_warn:
                note += (f"{'; ' if note else ''}the measurement is {abs(s - 1) * 100:.1f} % too "
                         f"{'small' if s > 1 else 'large'} on the supports: check --tag-size against the printed "
                         "tags (measure the scale bar on the sheet)")
            method = "supports-ransac-umeyama-scale" if with_scale else "supports-ransac-kabsch"
            return Registration(method, R, t, s, _rms(R, t, s, src[inl], dst[inl]), used, out, note)
    # fallback: trimmed least squares over all common nodes
    ids = [i for i in measured if i in target]
    if len(ids) < 3:
        return Registration("none", np.eye(3), np.zeros(3), 1.0, float("nan"), [],
                            note="fewer than 3 nodes measured; cannot place the measurement in the target frame")
    src = np.array([measured[i] for i in ids])
    dst = np.array([target[i] for i in ids])
    keep = np.ones(len(ids), bool)
    for _ in range(10):
        R, t, s = _pose(src[keep], dst[keep], False)  # a scale here would absorb deformation
        err = np.linalg.norm(s * src @ R.T + t - dst, axis=1)
        new = err <= np.quantile(err, KEEP_FRACTION) if len(ids) > 4 else keep
        if np.array_equal(new, keep):
            break
        keep = new
    return Registration("all-nodes-trimmed", R, t, s, _rms(R, t, s, src[keep], dst[keep]),
                        [ids[k] for k in np.flatnonzero(keep)],
                        note=f"only {len(common)} supports measured; registered on the best-fitting 70 % of all "
                             "nodes instead, which hides part of the deformation - photograph the supports")
