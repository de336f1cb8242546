"""Errors that name the fix that works (issue 12, item 3): a noisy scan that fails asks for
``--smooth`` and lays out with it; a peak whose members cannot be solved asks for ``--split
auto`` and lays out as modules; ``egg check`` calls the peak infeasible exactly where ``egg
layout`` fails with the same members."""

import numpy as np
import pytest

from egg import cladding, examples, layout, modules, pipeline, surface
from egg.errors import InfeasiblePatchError
from egg.tolerances import tol


def _noisy_pavilion(sigma=1e-3, seed=0):
    """The pavilion on a 12 mm grid with ``sigma`` (m) of noise along the normals: a scan."""
    v, f = examples.mesh("pavilion", (96, 68))
    rng = np.random.default_rng(seed)
    return v + rng.normal(0, sigma, len(v))[:, None] * surface.from_arrays(v, f).vertex_normals, f


def test_issue12_a_noisy_scan_fails_names_smooth_and_lays_out_with_it(tmp_path):
    import trimesh

    from egg.cli import main

    v, f = _noisy_pavilion()
    corners = list(examples.get("pavilion").corners)
    report = pipeline.run_check(surface.from_arrays(v, f), corners)
    assert not report.feasible
    assert f"--smooth {tol.smooth_iterations}" in report.problem and "noise" in report.problem
    # the noise is 1 mm: the fits measure it (RMS residual) within a fifth
    assert report.extra["mesh_noise"] == pytest.approx(1e-3, rel=0.2)
    scan = tmp_path / "scan.ply"
    trimesh.Trimesh(v, f, process=False).export(scan)
    args = ["layout", str(scan), "--corners", *(",".join(f"{x:.6f}" for x in c) for c in corners),
            "--members", "5", "5", "--out", str(tmp_path / "design.json")]
    assert main(args) != 0
    assert main(args + ["--smooth", str(tol.smooth_iterations)]) == 0
    assert (tmp_path / "design.json").exists()


def _peak(height=0.35, n=51, sigma=0.1):  # at n = 41 the 5 + 5 members pass the peak
    """z = height exp(-r^2 / (2 sigma^2)) on [-0.5, 0.5]^2, n x n vertices: a steep peak."""
    u, w = np.meshgrid(np.linspace(-0.5, 0.5, n), np.linspace(-0.5, 0.5, n))
    v = np.stack([u.ravel(), w.ravel(), height * np.exp(-(u**2 + w**2).ravel() / (2 * sigma**2))], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return surface.from_arrays(v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]))


PEAK_CORNERS = [(-0.45, -0.45, 0.0), (0.45, -0.45, 0.0), (0.45, 0.45, 0.0), (-0.45, 0.45, 0.0)]


def test_issue12_a_steep_peak_check_predicts_layout_and_split_auto_works():
    surf = _peak()
    check = layout.check_patch(surf, PEAK_CORNERS)
    assert check.problem() is None and check.intervals  # the alpha scan alone calls it feasible
    report = pipeline.run_check(surf, PEAK_CORNERS, members=(5, 5))
    assert not report.feasible and "--split auto" in report.problem
    with pytest.raises(InfeasiblePatchError, match="--split auto"):
        layout.layout(surf, PEAK_CORNERS, members=(5, 5), check=check)
    result = modules.layout_modules(surf, PEAK_CORNERS, "auto", members=(5, 5))
    assert len(result.modules) >= 2


def test_issue12_the_fix_is_named_only_where_its_cause_is_seen():
    v, f = examples.mesh("dome", (41, 41))
    check = layout.check_patch(surface.from_arrays(v, f), list(examples.get("dome").corners))
    assert check.fix() is None and not check.noise_is_the_cause()


def test_issue12_check_predicts_layout_at_the_layouts_own_member_counts():
    """The verdict rests on a trial layout with ``egg layout``'s default counts, and the counts
    matter: on the 0.35 m peak 12 + 12 members lay out while 5 + 5, whose middle member of each
    family runs over the top where shortest geodesics fold, have no exact member at any alpha
    tried. The check and the layout agree at both counts."""
    surf = _peak()
    check = layout.check_patch(surf, PEAK_CORNERS)
    for members, lays_out in ((None, True), ((5, 5), False)):
        kwargs = {} if members is None else {"members": members}
        report = pipeline.run_check(surf, PEAK_CORNERS, **kwargs)
        try:
            result = layout.layout(surf, PEAK_CORNERS, check=check, **kwargs)
            assert len(result.members) == sum(members or tol.default_members)
            laid_out = True
        except InfeasiblePatchError:
            laid_out = False
        assert report.feasible == laid_out == lays_out, (members, report.problem)


def test_issue12_alpha_auto_tries_other_alphas_where_its_choice_has_no_layout():
    """On a 0.2 m peak the middle member of 5 has no exact geodesic at the alpha auto scores
    best; the next candidates are tried, the layout is made at another one and says so, and
    every member meets condition (i) (measured on the polylines)."""
    surf = _peak(0.2)
    check = layout.check_patch(surf, PEAK_CORNERS)
    first = cladding.choose_alpha(check.scan)
    with pytest.raises(InfeasiblePatchError, match="matching lengths"):
        layout.layout(surf, PEAK_CORNERS, alpha=first, members=(5, 5), check=check)
    result = layout.layout(surf, PEAK_CORNERS, members=(5, 5), check=check)
    assert abs(result.alpha - first) > np.radians(2) and check.scan.interval_of(result.alpha) is not None
    assert result.warnings[0].startswith(f"alpha auto took {np.degrees(result.alpha):.2f} deg")
    for m in result.members:
        surface_length = np.linalg.norm(np.diff(m.surface, axis=0), axis=1).sum()
        plane_length = np.linalg.norm(np.diff(m.plane, axis=0), axis=1).sum()
        assert abs(surface_length - plane_length) <= result.length_tolerance.of(plane_length) * 1.001


def test_issue12_folds_without_an_uncovered_region_do_not_ask_for_split_auto():
    """On a coarse mesh of a steep bump the fans fold, yet every part of the patch is crossed by
    shortest geodesics: --split auto would have nothing to split over (it says so), so the
    error asks to move the corners instead, and a patch beside the bump lays out."""
    def bump(x, y):
        return 0.15 * np.exp(-((x - 0.42) ** 2 / 0.06 + (y - 0.28) ** 2 / 0.08))

    def mesh(nx, ny):
        u, w = np.meshgrid(np.linspace(0, 0.85, nx), np.linspace(0, 0.57, ny))
        v = np.stack([u.ravel(), w.ravel(), bump(u.ravel(), w.ravel())], axis=1)
        idx = np.arange(nx * ny).reshape(ny, nx)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
        return surface.from_arrays(v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]))

    def corners(x1):
        return [(x, y, bump(x, y)) for x, y in ((0, 0), (x1, 0), (x1, 0.57), (0, 0.57))]

    coarse = mesh(20, 14)
    check = layout.check_patch(coarse, corners(0.85))
    assert check.folds and check.coverage is not None and not check.coverage.regions
    assert "move the corners" in check.problem() and "--split auto" not in check.problem()
    with pytest.raises(InfeasiblePatchError, match="no uncovered region"):
        modules.layout_modules(coarse, corners(0.85), "auto", members=(5, 5))
    result = layout.layout(mesh(86, 58), corners(0.34))
    assert len(result.members) == sum(tol.default_members)
