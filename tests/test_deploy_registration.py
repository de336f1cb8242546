"""Registration uncertainty (issue 15): the propagated covariance against Monte Carlo, the gauge
of the reconstruction cancelling exactly, the design-shape fit below 4 supports, and verdicts
that never contradict the truth."""

import cv2
import numpy as np
import pytest

from deploy_assist.comparison import classify
from deploy_assist.registration import pose_covariance, pose_jacobian, register, register_on_shape, relative_cov
from egg.tolerances import tol


def _grid(n=8, step=0.25):
    u, v = np.meshgrid(np.arange(n) * step, np.arange(n) * step)
    z = 0.3 * np.sin(u) * np.cos(v)
    return np.stack([u.ravel(), v.ravel(), z.ravel()], axis=1)


def test_support_registration_covariance_matches_monte_carlo():
    rng = np.random.default_rng(3)
    pts = _grid()
    ids = list(range(len(pts)))
    supports = [0, 7, 56, 63, 27]
    target = dict(zip(ids, pts))
    probe = np.array([pts[36], pts[63] + [0.5, 0.5, 0.0]])  # inside, and beyond a corner
    sigma = 0.002  # per axis, of the supports only
    R = cv2.Rodrigues(np.array([0.3, -0.2, 1.0]))[0]
    moved = []
    for _ in range(400):
        meas = {i: R.T @ p for i, p in target.items()}
        for s in supports:
            meas[s] = meas[s] + R.T @ rng.normal(0, sigma, 3)
        reg = register(meas, target, supports, inlier_tol=0.05, tolerance=0.05)
        moved.append(reg.apply(np.array([R.T @ p for p in probe])) - probe)
    moved = np.array(moved)
    # the covariance stated at the true sigma (each run estimates sigma from its 5 supports)
    cov, centre = pose_covariance(np.array([target[s] for s in supports]), np.full(5, 1 / sigma**2), False)
    stated = np.trace(pose_jacobian(probe, centre, False) @ cov @ pose_jacobian(probe, centre, False).transpose(0, 2, 1),
                      axis1=1, axis2=2)
    empirical = np.mean(np.sum(moved**2, axis=2), axis=0)
    assert empirical == pytest.approx(stated, rel=0.2)
    assert stated[1] > 2 * stated[0]  # the lever arm of the rotation


def test_relative_covariance_removes_a_common_motion_exactly():
    rng = np.random.default_rng(1)
    pts = _grid(5)
    n = len(pts)
    # a covariance made only of a random rigid motion of the whole set (the gauge) ...
    G = pose_jacobian(pts, pts.mean(axis=0), False).reshape(3 * n, 6)
    A = rng.normal(size=(6, 6))
    gauge = G @ (A @ A.T) @ G.T
    rel = relative_cov(gauge, pts, np.arange(n), np.ones(n), False)
    assert np.abs(rel).max() < 1e-9 * np.abs(gauge).max()
    # ... plus independent noise: what is left equals a Monte Carlo of fit-and-subtract
    noise = 1e-6 * np.eye(3 * n)
    fit_on = np.array([0, 4, 20, 24, 12])
    rel = relative_cov(gauge + noise, pts, fit_on, np.ones(5), False)
    left, chol = [], np.linalg.cholesky(A @ A.T)
    for _ in range(2000):
        e = (G @ (chol @ rng.normal(size=6)) + rng.normal(0, 1e-3, 3 * n)).reshape(n, 3)
        JF = pose_jacobian(pts[fit_on], pts[fit_on].mean(axis=0), False).reshape(-1, 6)
        p = np.linalg.lstsq(JF, e[fit_on].ravel(), rcond=None)[0]
        left.append(e - (pose_jacobian(pts, pts[fit_on].mean(axis=0), False) @ p))
    left = np.array(left)
    empirical = np.mean(np.sum(left**2, axis=2), axis=0)
    assert empirical == pytest.approx(np.trace(rel, axis1=1, axis2=2), rel=0.15)


def test_design_shape_registration_below_four_supports_and_a_bad_support():
    rng = np.random.default_rng(7)
    pts = _grid()
    ids = list(range(len(pts)))
    target = dict(zip(ids, pts))
    truth = {i: rng.normal(0, 0.003, 3) for i in ids}
    truth[0] = np.zeros(3)
    truth[63] = np.array([0.03, 0.0, 0.0])  # a support that slipped 30 mm
    for i in (20, 21, 28):
        truth[i] = np.array([0.0, 0.0, -0.03])  # a region that buckled down
    R = cv2.Rodrigues(np.array([0.1, 0.5, -0.3]))[0]
    meas = {i: R.T @ (target[i] + truth[i]) + [1.0, 2.0, 3.0] for i in ids}
    reg = register(meas, target, [0, 63], tolerance=0.01, inlier_tol=0.01)
    assert reg.method == "design-shape-robust" and not reg.sound
    assert reg.outliers == [63]  # left out: it disagrees with the shape
    dev = {i: reg.apply(meas[i][None])[0] - target[i] for i in ids}
    err = np.array([dev[i] - truth[i] for i in ids if i != 63])
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.002
    sig = reg.point_sigma(pts)
    assert np.all(sig > 0.5e-3) and np.all(sig < 0.01)
    # with no support at all the shape alone still places the grid, less well known
    alone = register_on_shape(meas, target, [])
    assert alone.point_sigma(pts).mean() > sig.mean()


@pytest.mark.parametrize("distance,sigma,verdict", [
    (0.0071, 0.0113, "uncertain"),  # the example: 7.1 +- 11.3 mm is not "ok"
    (0.0103, 0.0009, "borderline"),  # 10.3 +- 0.9 mm against 10 mm is not "off"
    (0.0125, 0.0009, "off"), (0.0075, 0.0009, "ok"), (None, None, "unmeasured"),
    (0.0005, float("nan"), "uncertain"), (0.05, float("inf"), "uncertain")])  # no sigma known: never ok or off
def test_verdict_classes(distance, sigma, verdict):
    assert classify(distance, sigma, 0.01) == verdict


def test_verdicts_never_contradict_the_truth_at_the_stated_uncertainty():
    """Across many nodes with errors drawn at their stated sigma, "ok" and "off" are wrong at
    most as often as a 2-sigma rule allows (and 3D sqrt(trace) makes it rarer still)."""
    rng = np.random.default_rng(0)
    T = 0.01
    wrong = called = 0
    for _ in range(4000):
        true = rng.uniform(0, 0.02) * rng.normal(size=3) / np.sqrt(3)
        s = rng.uniform(0.0002, 0.004)
        meas = true + rng.normal(0, s / np.sqrt(3), 3)
        v = classify(float(np.linalg.norm(meas)), s, T)
        if v in ("ok", "off"):
            called += 1
            wrong += (v == "ok") != (np.linalg.norm(true) <= T)
    assert called > 2000 and wrong / called < 0.005
    assert tol.deploy_verdict_sigmas >= 2
