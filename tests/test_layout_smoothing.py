"""`--smooth` (issue 12, item 2): Taubin smoothing removes scanning noise without shrinking the
surface or moving its boundary."""

import numpy as np
import pytest

from egg import boundary, curvature, examples, smoothing, surface


def _noisy_dome(sigma=5e-4, seed=0):
    v, f = examples.mesh("dome", (61, 61))
    clean = surface.from_arrays(v, f)
    rng = np.random.default_rng(seed)
    return v + rng.normal(0, sigma, len(v))[:, None] * clean.vertex_normals, f


def test_issue12_taubin_removes_noise_keeps_the_sphere_and_the_boundary():
    v, f = _noisy_dome()
    out = smoothing.taubin(v, f, 10)
    centre = np.array([0.0, 0.0, -0.6])  # the dome is the unit sphere around this centre
    before = np.abs(np.linalg.norm(v - centre, axis=1) - 1.0)
    after = np.abs(np.linalg.norm(out - centre, axis=1) - 1.0)
    rim = np.unique(boundary.boundary_edges(f))
    inner = np.setdiff1d(np.arange(len(v)), rim)
    assert np.sqrt(np.mean(after[inner] ** 2)) < 0.5 * np.sqrt(np.mean(before[inner] ** 2))
    # no shrinkage: the mean radius stays within a tenth of the noise
    assert np.mean(np.linalg.norm(out[inner] - centre, axis=1)) == pytest.approx(1.0, abs=5e-5)
    assert np.array_equal(out[rim], v[rim])


def test_issue12_smoothing_lowers_the_measured_noise_and_is_recorded():
    v, f = _noisy_dome()
    rough = surface.from_arrays(v, f)
    smooth = surface.from_arrays(v, f, smooth=10)
    inner = np.linalg.norm(v[:, :2], axis=1) < 0.5
    radius = 0.08
    n0 = curvature.fitted(rough, curvature.sample(inner, 300), radius).noise
    n1 = curvature.fitted(smooth, curvature.sample(inner, 300), radius).noise
    assert n0 == pytest.approx(5e-4, rel=0.2) and n1 < 0.5 * n0
    assert "Taubin" in smoothing.describe(10)


def test_issue12_egg_layout_smooth_is_named_and_written(tmp_path, capsys):
    import json

    import trimesh

    from egg.cli import main

    v, f = _noisy_dome(sigma=2e-4)
    mesh = tmp_path / "scan.obj"
    trimesh.Trimesh(v, f, process=False).export(mesh)
    corners = [",".join(f"{x:.6f}" for x in c) for c in examples.get("dome").corners]
    out = tmp_path / "design.json"
    code = main(["layout", str(mesh), "--corners", *corners, "--members", "4", "4", "--smooth", "3", "--out", str(out)])
    assert code == 0
    assert "Taubin smoothing, 3 iterations" in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["surface"]["smooth"] == 3
    assert doc["checks"]["mesh_noise"] >= 0 and doc["checks"]["curvature_fit_radius"] > 0
