"""Condition (i)'s tolerance scaled to the mesh's noise (issue 12, item 2): a member is accepted
when |ell - ell_bar| <= max(2e-5 ell, noise), the noise being the RMS residual of the curvature
fits; the tolerance is recorded in design.json (``checks.length_tolerance``) and the design
reader allows planar positions that much beyond a member's end, and no more."""

import json

import numpy as np
import pytest
import trimesh
from conftest import example_surface

from egg import examples, layout, members, surface
from egg.cli import main
from egg.contracts import design as design_contract
from egg.errors import InfeasiblePatchError
from egg.tolerances import LengthTolerance, tol


def _noisy_scan(folder, sigma=2e-4, width=0.6, n=81, seed=0):
    """The pavilion scaled to ``width`` x 0.67 ``width`` m, a regular grid of n points along x,
    each vertex moved along its normal by Gaussian noise of ``sigma`` (m); its corners."""
    ex = examples.get("pavilion")
    k = width / 0.85
    u0, u1, v0, v1 = ex.domain
    v, f = examples.grid_mesh(lambda a, b: ex.shape(a, b) * k, ex.domain, (n, round(n * (v1 - v0) / (u1 - u0))))
    clean = surface.from_arrays(v, f)
    v = v + np.random.default_rng(seed).normal(0, sigma, len(v))[:, None] * clean.vertex_normals
    path = folder / "scan.obj"
    trimesh.Trimesh(v, f, process=False).export(path)
    corners = [ex.shape(np.array(c[0]), np.array(c[1])) * k for c in ex.corners]
    return path, [",".join(f"{x:.6f}" for x in c) for c in corners]


def _conditions_hold(doc: dict):
    """Conditions (i) and (ii) measured on the document alone: every member's polyline length
    against its planar length within the recorded tolerance, and on boundary members the
    connections at equal arc lengths on surface and plane."""
    rec = doc["checks"]["length_tolerance"]
    worst = 0.0
    for m in doc["members"]:
        pts = np.array(m["surface"])
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        plane = float(np.linalg.norm(np.subtract(*m["plane"])))
        assert length == pytest.approx(m["length"], abs=1e-8)
        accepted = max(rec["relative"] * length, rec["absolute"])
        assert abs(length - plane) <= accepted + 1e-9, (m["id"], abs(length - plane), accepted)
        worst = max(worst, abs(length - plane))
        if m["boundary"]:
            for c in doc["connections"]:
                if m["id"] in c["members"]:
                    k = c["members"].index(m["id"])
                    assert c["s"][k] == pytest.approx(c["s_plane"][k], abs=1e-9)
    return worst


def test_issue12_a_noisy_scan_lays_out_and_records_its_noise_scaled_tolerance(tmp_path, capsys):
    path, corners = _noisy_scan(tmp_path)
    out = tmp_path / "design.json"
    assert main(["layout", str(path), "--corners", *corners, "--members", "6", "6", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    rec, noise = doc["checks"]["length_tolerance"], doc["checks"]["mesh_noise"]
    assert f"lengths agree within max(2e-05 x length, {1000 * noise:.3g} mm)" in capsys.readouterr().err
    assert rec == {"relative": tol.length_rel_fallback, "absolute": noise}
    assert noise == pytest.approx(2e-4, rel=0.25)  # the fits see the noise that was added
    shortest = min(m["length"] for m in doc["members"])
    assert noise > tol.length_rel_fallback * shortest  # so the noise sets the tolerance here
    _conditions_hold(doc)
    assert design_contract.read(out).length_tolerance == LengthTolerance(tol.length_rel_fallback, noise)


def test_issue12_a_clean_mesh_keeps_the_old_tolerance():
    surf, corners = example_surface("pavilion", (86, 58))
    res = layout.layout(surf, corners, members=(6, 6))
    from egg.design import from_layout

    doc = from_layout(res).to_dict()
    rec = doc["checks"]["length_tolerance"]
    assert rec["relative"] == tol.length_rel_fallback and rec["absolute"] == doc["checks"]["mesh_noise"]
    # the fit residual of a clean mesh is its shape's misfit, far below 2e-5 of every member
    for m in doc["members"]:
        assert LengthTolerance(**rec).of(m["length"]) == tol.length_rel_fallback * m["length"]
    assert _conditions_hold(doc) <= 1e-6 * max(m["length"] for m in doc["members"])


def test_issue12_the_solver_accepts_a_mismatch_up_to_the_noise_and_no_more(monkeypatch):
    """Every shot's residual made 5e-5 m (1e-4 of a 0.5 m member; as a jump of ell(theta) at a
    noisy vertex leaves it): refused with the relative tolerance alone, kept with 1e-4 m noise."""
    surf, corners = example_surface("saddle", (61, 61))
    p = layout.plan(surf, corners)
    real = members._solve_at

    def jumpy(*args):
        found = real(*args)
        return None if found is None else (found[0], 5e-5)

    monkeypatch.setattr(members, "_solve_at", jumpy)
    u1 = 0.5 * p.check.patch.lengths[0]
    with pytest.raises(InfeasiblePatchError, match=r"differ by 5.00e-05 m whatever its start \(accepted: 1\.\d+e-05 m\)"):
        members.FamilySolver(surf, p.check.patch, p.curves[0], p.quad, 0).solve(u1)
    solver = members.FamilySolver(surf, p.check.patch, p.curves[0], p.quad, 0, LengthTolerance(2e-5, 1e-4))
    member = solver.solve(u1)
    assert member.u1 == u1  # its own start: the first one tried within the tolerance
    assert len(solver.finish()) == 3
