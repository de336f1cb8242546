"""The best rigid or similarity transform between two point sets (Kabsch 1976; Umeyama 1991,
"Least-squares estimation of transformation parameters between two point patterns").

Used to compare a deployed grid with its target: the simulator aligns its flat start with the
design, the deployment check registers photo measurements on the supports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Similarity:
    """``x -> scale * rotation @ x + translation``. ``rotation`` (3, 3) proper; ``translation``
    (3,) in the target's units; ``rms`` the residual after the fit."""

    rotation: np.ndarray
    translation: np.ndarray
    scale: float
    rms: float

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map ``points`` (n, 3)."""
        return self.scale * np.asarray(points, float) @ self.rotation.T + self.translation


def fit(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None,
        with_scale: bool = False) -> Similarity:
    """Least-squares ``target ~ scale * R @ source + t`` over corresponding rows (n, 3), n >= 3.

    ``weights`` (n,) >= 0 weigh the rows; ``with_scale`` also fits one global scale (Umeyama),
    else scale = 1 (Kabsch). Reflections are excluded (det R = +1).
    """
    src, dst = np.asarray(source, float), np.asarray(target, float)
    w = np.ones(len(src)) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    mu_s, mu_d = w @ src, w @ dst
    a, b = src - mu_s, dst - mu_d
    u, sig, vt = np.linalg.svd((b * w[:, None]).T @ a)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    rot = u @ d @ vt
    var = float(w @ np.sum(a * a, axis=1))
    scale = float(np.trace(np.diag(sig) @ d) / var) if with_scale and var > 0 else 1.0
    trans = mu_d - scale * rot @ mu_s
    resid = dst - (scale * src @ rot.T + trans)
    rms = float(np.sqrt(w @ np.sum(resid * resid, axis=1)))
    return Similarity(rot, trans, scale, rms)
