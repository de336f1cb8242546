"""egg optimize (issue 16): the tuned design is still an exact elastic geodesic grid of the same
surface, measured independently of the layout engine; a re-simulation of the written design
reproduces the deviation it reports; the search does not end worse than it started.

A coarse saddle (41 x 41 vertices, 6 + 6 members) and a budget of seconds keep this fast."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from egg import examples
from egg.cladding import CladdingCurve
from egg.contracts import design as design_contract
from egg.design_space import (
    Candidate,
    boundary_loop,
    corner_ids,
    is_monotone,
    member_starts,
    resize_supports,
    support_moves,
    warp,
    warp_steps,
)
from egg.errors import EggValueError
from egg.evaluation import Evaluation, Runner, design_of, evaluate
from egg.members import positions
from egg.optimize import Search, better, job_of, refine_stage, run_optimize, stock_choices
from egg.pipeline import run_layout
from egg.sim import run_simulate
from egg.sim.deviation import surface_distances

#: the budget leaves room for some candidates after the untuned one on a loaded machine (11 s seen)
SEARCH = dict(budget=20.0, workers=1, points=20, search_points=12)


@pytest.fixture(scope="module")
def saddle(tmp_path_factory):
    folder = tmp_path_factory.mktemp("optimize")
    v, f = examples.mesh("saddle", (41, 41))
    mesh = folder / "saddle.obj"
    trimesh.Trimesh(v, f, process=False).export(mesh)
    design = folder / "design.json"
    run_layout(str(mesh), [list(c) for c in examples.get("saddle").corners], members=(6, 6), out=design)
    return folder, design


@pytest.fixture(scope="module")
def tuned(saddle):
    folder, design = saddle
    out = folder / "tuned.json"
    run_optimize(design, out=out, pictures=folder / "pics", **SEARCH)
    return out


def on_polyline(points: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length ``s`` (m) of a polyline, by linear interpolation."""
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return np.array([np.interp(s, cum, points[:, k]) for k in range(3)])


def assert_exact_grid(d) -> None:
    """Conditions (i) and (ii), members on the design surface, connections on both members in
    both states: measured on the document alone, without the layout engine."""
    v, f = examples.mesh("saddle", (41, 41))
    assert d.alpha_range[0] <= d.alpha <= d.alpha_range[1]
    for m in d.members:
        poly = np.asarray(m.surface)
        surface_length = float(np.linalg.norm(np.diff(poly, axis=0), axis=1).sum())
        plane_length = float(np.linalg.norm(m.plane[1] - m.plane[0]))
        assert surface_length == pytest.approx(m.length, rel=1e-6)      # the recorded length
        assert plane_length == pytest.approx(surface_length, rel=1e-6)  # condition (i)
        assert surface_distances(poly[:: max(1, len(poly) // 20)], v, f).max() < 1e-6  # on the surface
    by_id = d.member_by_id
    for c in d.connections:
        for k, mid in enumerate(c.members):
            m = by_id[mid]
            assert np.linalg.norm(on_polyline(np.asarray(m.surface), c.s[k]) - c.point) < 1e-5
            t = c.s_plane[k] / m.length
            assert np.linalg.norm((1 - t) * m.plane[0] + t * m.plane[1] - c.point_plane) < 1e-6
            if m.boundary:
                assert abs(c.s[k] - c.s_plane[k]) < 1e-9                   # condition (ii)
    for s in d.supports:
        assert np.allclose(s.point, d.connection_by_id[s.connection].point)


def test_tuned_design_is_an_exact_grid_of_the_same_surface_issue16(saddle, tuned):
    _, design = saddle
    base, d = design_contract.read(design), design_contract.read(tuned)
    assert d.surface.sha256 == base.surface.sha256 and np.allclose(d.corners, base.corners)
    assert [m.family for m in d.members] == [m.family for m in base.members]
    assert_exact_grid(d)
    assert set(corner_ids(d)) <= {s.connection for s in d.supports}
    assert len(d.supports) == len(base.supports)                         # the default count is kept


def test_a_tuned_spacing_and_alpha_give_an_exact_grid_issue16(saddle):
    base = design_contract.read(saddle[1])
    job = job_of(base, False, "paper", 12, 300)
    lo, hi = base.alpha_range
    cand = Candidate(alpha=float(lo + 0.3 * (hi - lo)), warp=((0.12, -0.04), (-0.08, 0.05)))
    d = design_contract.from_dict(design_of(job, cand).to_dict())
    assert d.spacing == "tuned" and d.alpha == pytest.approx(cand.alpha)
    inner = sorted(m.u[0] for m in d.members if m.family == 0 and not m.boundary)
    uniform = sorted(m.u[0] for m in base.members if m.family == 0 and not m.boundary)
    assert max(abs(a - b) for a, b in zip(inner, uniform)) > 0.01        # the members did move
    assert_exact_grid(d)


def test_resimulation_reproduces_the_reported_deviation_issue16(tuned):
    record = design_contract.read(tuned).extra["optimize"]
    st = record["settings"]
    sim = run_simulate(tuned, gravity=st["gravity"], friction=st["friction"], points=st["points"],
                       max_iter=st["max_iter"])
    assert sim.converged and record["tuned"]["converged"]
    for key in ("nrmse", "mean", "max"):
        assert sim.deviation.to_dict()[key] == pytest.approx(record["tuned"]["deviation"][key], rel=1e-9)


def test_untuned_figure_is_the_input_simulated_and_the_search_keeps_the_best(saddle, tuned):
    _, design = saddle
    record = design_contract.read(tuned).extra["optimize"]
    st = record["settings"]
    sim = run_simulate(design, gravity=st["gravity"], friction=st["friction"], points=st["points"])
    assert sim.deviation.nrmse == pytest.approx(record["untuned"]["deviation"]["nrmse"], rel=1e-9)
    assert record["rounds"] == sorted(record["rounds"], reverse=True)   # a round never ends worse
    chosen = [p for p in record["fronts"]["supports"] if p["chosen"]]
    assert len(chosen) == 1 and chosen[0]["supports"] == len(record["tuned"]["supports"])
    assert {"front_supports", "front_alpha"} <= set(record["pictures"])


def test_spacing_function_uniform_is_the_layouts_uniform_spacing():
    u1 = np.linspace(0.0, 0.8, 41)
    u2 = 0.9 * (u1 / 0.8) ** 1.3                     # a monotone cladding curve from corner to corner
    clad = CladdingCurve(0, u1, u2, np.zeros(39), np.zeros(39))
    assert np.allclose(member_starts(u1, u2, 9, (0.0, 0.0)), positions(clad, 9, "uniform"), atol=1e-12)
    t = np.linspace(0, 1, 11)
    assert warp([0.0, 1.0], (0.2, -0.1)) == pytest.approx([0.0, 1.0])
    assert is_monotone((0.2, 0.05)) and np.all(np.diff(warp(t, (0.2, 0.05))) > 0)
    assert not is_monotone((0.0, 0.3))              # 1 - 0.6 pi < 0 at t = 1/2: members would cross
    # w'(t) = 1 + 3 pi c cos(3 pi t) for the third term alone: its least value 1 - 3 pi |c| >= 1/4
    limit = 0.75 / (3 * np.pi)
    assert is_monotone((0.0, 0.0, 0.99 * limit)) and not is_monotone((0.0, 0.0, -1.01 * limit))
    assert warp([0.25, 0.5], (0.0, 0.0, 0.05)) == pytest.approx([0.25 + 0.05 * np.sin(0.75 * np.pi), 0.45])
    steps = warp_steps(((0.0, 0.0, 0.0), (0.2, 0.0, 0.0)), 0.05)
    # steps of 0.05 / k; w'(1) = 1 - 0.2 pi + 2 pi c_2 - 3 pi c_3 = 0.37 for family 1 drops below 1/4 with
    # c_1 + 0.05, c_2 - 0.025 and c_3 + 0.05 / 3: those three are left out
    assert len(steps) == 2 * 6 - 3
    assert ((0.0, 0.0, 0.0), (0.2, 0.025, 0.0)) in steps and ((0.0, 0.0, 0.0), (0.2, -0.025, 0.0)) not in steps
    assert all(is_monotone(f) for w in steps for f in w)


def test_support_moves_stay_on_the_boundary_and_keep_the_corners(saddle):
    d = design_contract.read(saddle[1])
    loop, corners = boundary_loop(d), corner_ids(d)
    boundary = {c.id for c in d.connections if c.boundary}
    assert sorted(loop) == sorted(boundary) and len(loop) == 4 * 5
    step = [np.linalg.norm(d.connection_by_id[a].point - d.connection_by_id[b].point)
            for a, b in zip(loop, loop[1:] + loop[:1])]
    assert max(step) < 2.5 * np.median(step)                             # neighbours around the patch
    ids = tuple(s.connection for s in d.supports)
    for move in support_moves(loop, ids, corners):
        assert len(move) == len(ids) and set(corners) <= set(move) and set(move) <= boundary
    for n in (4, 6, 10):
        got = resize_supports(loop, ids, corners, n)
        assert len(got) == n and set(corners) <= set(got)


def test_dask_client_gives_the_serial_evaluations(saddle):
    distributed = pytest.importorskip("distributed")
    d = design_contract.read(saddle[1])
    job = job_of(d, False, "paper", 12, 300)
    cands = [Candidate(alpha=float(d.alpha)), Candidate(alpha=float(np.mean(d.alpha_range)))]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        with Runner(job, client=client) as runner:
            remote = runner.map(cands, "test")
    for r, c in zip(remote, cands):
        assert r.nrmse == pytest.approx(evaluate(job, c).nrmse, rel=1e-12)


@pytest.mark.parametrize("options, message", [
    (dict(goal="mean"), "goal"), (dict(supports=3), "at least 4"), (dict(budget=0), "budget"),
    (dict(keep=("members",)), "--keep"), (dict(supports=8, max_supports=10), "either"),
])
def test_bad_options_are_refused_before_any_work(saddle, options, message):
    with pytest.raises(EggValueError, match=message):
        run_optimize(saddle[1], **options)


@pytest.mark.parametrize("flags", [["--budget", "0"], ["--budget", "10 parsecs"], ["--supports", "max"],
                                   ["--supports", "3"], ["--goal", "mean"]])
def test_cli_bad_input_is_one_line_and_exit_2(saddle, tmp_path, flags):
    run = subprocess.run([sys.executable, "-m", "egg.cli", "optimize", str(saddle[1]), "--out",
                          str(tmp_path / "t.json"), *flags], capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "t.json").exists()


def test_budget_units():
    from egg.optimize_cli import parse_duration

    assert [parse_duration(t) for t in ("10min", "90s", "1.5h", "45")] == [600.0, 90.0, 5400.0, 45.0]
    assert math.isclose(parse_duration(".5min"), 30.0)


def test_cli_writes_the_tuned_design(saddle, tmp_path):
    out = tmp_path / "tuned.json"
    run = subprocess.run([sys.executable, "-m", "egg.cli", "optimize", str(saddle[1]), "--out", str(out),
                          "--budget", "20s", "--workers", "1", "--points", "20",
                          "--keep", "spacing", "alpha", "supports"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert doc["schema"] == design_contract.SCHEMA
    assert doc["optimize"]["tuned"]["spacing_warp"] == [[0, 0, 0], [0, 0, 0]]
    assert (tmp_path / "tuned-optimize" / "front_supports.png").is_file()


def test_tuned_design_inside_its_pictures_folder_is_replaced_on_a_re_run(saddle, tmp_path):
    folder = tmp_path / "optimize"                     # as `egg demo` runs it
    for _ in range(2):
        run_optimize(saddle[1], out=folder / "tuned.json", pictures=folder, keep=("alpha", "spacing", "supports"),
                     **dict(SEARCH, budget=6.0))
    manifest = json.loads((folder / ".egg-manifest.json").read_text())
    assert "tuned.json" in manifest["files"] and "front_supports.png" in manifest["files"]


def test_warm_start_reproduces_a_cold_simulation(saddle):
    """A candidate that only moves a support is warm-started from the equilibrium of the one
    before it on the same layout; its deviation is that of a simulation from the design surface
    (the elastic equilibrium of the moved supports), computed without any warm start."""
    _, path = saddle
    design = design_contract.read(path)
    job = job_of(design, False, "paper", 12, 300)
    ids = tuple(s.connection for s in design.supports)
    moved = support_moves(boundary_loop(design), ids, corner_ids(design))[0]
    first = evaluate(job, Candidate(alpha=float(design.alpha), supports=ids), warm=True)
    warm = evaluate(job, Candidate(alpha=float(design.alpha), supports=moved), warm=True)
    cold = evaluate(job, Candidate(alpha=float(design.alpha), supports=moved), warm=False)
    assert first.converged and warm.converged and cold.converged
    assert warm.warm and not cold.warm
    assert warm.supports == cold.supports == moved
    assert warm.nrmse == pytest.approx(cold.nrmse, rel=1e-3)
    assert warm.max == pytest.approx(cold.max, rel=1e-3)


class Sim:
    """The part of a sim.json the final comparison reads."""

    def __init__(self, nrmse, converged=True, breaking=(), largest=None):
        self.converged, self.breaking = converged, tuple(breaking)
        self.deviation = type("D", (), {"nrmse": nrmse, "max": 3 * nrmse if largest is None else largest})()


def test_a_tuned_design_counts_only_when_its_final_simulation_is_better_issue16():
    assert better(Sim(1.0), Sim(2.0), "nrmse")
    assert not better(Sim(2.0), Sim(2.0), "nrmse")                      # equal is not better
    assert not better(Sim(1.0, converged=False), Sim(2.0), "nrmse")
    assert not better(Sim(1.0, breaking=[3]), Sim(2.0), "nrmse")         # a member that breaks
    assert better(Sim(1.0, breaking=[3]), Sim(2.0, breaking=[3]), "nrmse")
    assert not better(Sim(1.0, largest=9.0), Sim(2.0, largest=6.0), "max")


def test_no_better_design_found_writes_the_input_and_exits_1_issue16(saddle, tmp_path):
    """With every choice kept, the search can only re-lay out the input: its final simulation is
    not lower, so the command writes the input design (not a tuned one), says so, exits 1."""
    _, design = saddle
    out = tmp_path / "tuned.json"
    run = subprocess.run([sys.executable, "-m", "egg.cli", "optimize", str(design), "--out", str(out),
                          "--budget", "3s", "--workers", "1", "--points", "20", "--no-pictures",
                          "--keep", "alpha", "spacing", "supports", "thickness"], capture_output=True, text=True)
    assert run.returncode == 1, run.stderr
    assert "no better than the input" in run.stderr and len(run.stderr.strip().splitlines()[-1]) > 0
    base, doc = design_contract.read(design), design_contract.read(out)
    record = doc.extra["optimize"]
    assert record["written"] == "untuned" and record["improvement"] == 0.0
    assert record["rejected"]["deviation"]["nrmse"] >= record["untuned"]["deviation"]["nrmse"]
    assert doc.to_dict()["members"] == base.to_dict()["members"]
    assert doc.alpha == base.alpha and doc.lamella == base.lamella
    sim = run_simulate(out, points=20)
    assert sim.deviation.nrmse == pytest.approx(record["tuned"]["deviation"]["nrmse"], rel=1e-9)


def test_stock_thicknesses_follow_the_papers_rule(saddle):
    base = design_contract.read(saddle[1])
    assert base.lamella.material == "limewood" and base.lamella.thickness > 0.001
    assert stock_choices(base, None, ())[0] == (0.001,)                  # limewood-1mm, fab/data/panels.toml
    assert stock_choices(base, None, ("thickness",)) == ((), [])
    from dataclasses import replace

    narrow = replace(base, lamella=replace(base.lamella, width=0.004, thickness=0.0004))
    kept, skipped = stock_choices(narrow, None, ())
    assert kept == () and skipped[0]["thickness"] == 0.001              # 1 mm > 4 mm / 5
    with pytest.raises(EggValueError, match="1/5 of the lamella width"):
        stock_choices(narrow, (0.001,), ())


def test_tuned_thickness_shares_reproduce_independently_issue16(saddle, tuned):
    """The default search tries the 1 mm stock; when it takes it, the share of the thickness is
    the input's layout simulated at that thickness, and the layout's share is the rest."""
    record = design_contract.read(tuned).extra["optimize"]
    assert record["thickness_choices"][1:] == [0.001]
    assert record["written"] == "tuned"
    assert record["tuned"]["deviation"]["nrmse"] < record["untuned"]["deviation"]["nrmse"]
    if record["tuned"]["thickness"] == record["untuned"]["thickness"]:
        assert "shares" not in record
        return
    from dataclasses import replace

    base = design_contract.read(saddle[1])
    thin = replace(base, lamella=replace(base.lamella, thickness=record["tuned"]["thickness"]))
    sim = run_simulate(thin, points=record["settings"]["points"])
    shares = record["shares"]
    assert sim.deviation.nrmse == pytest.approx(shares["untuned_at_tuned_thickness"]["deviation"]["nrmse"], rel=1e-9)
    assert 1 - record["improvement"] == pytest.approx((1 - shares["thickness"]) * (1 - shares["layout"]), rel=1e-9)


def test_pattern_search_finds_the_minimum_of_a_smooth_bowl():
    """The pattern search over alpha and the spacing coefficients, on a quadratic bowl whose
    minimum is known (alpha 0.9 rad, family 1's first coefficient -0.12), from uniform spacing."""
    target = {"alpha": 0.9, "c": -0.12}

    class Bowl:
        seen: dict = {}

        def map(self, cands, step, deadline=None, hard=None, enough=None):
            out = []
            for c in cands:
                if out and enough is not None and enough(out[-1]):
                    break
                w = c.warp
                f = ((c.alpha - target["alpha"]) / 0.1) ** 2 + ((w[1][0] - target["c"]) / 0.05) ** 2 + sum(
                    (x / 0.05) ** 2 for fam in w for x in fam) - (w[1][0] / 0.05) ** 2
                out.append(Evaluation(c, 1e-3 * (1 + f), 0.0, 2e-3, True, c.alpha, c.supports, 0.0))
            return out

    start = Candidate(alpha=0.7, supports=(1, 2, 3, 4))
    first = Bowl().map([start], "start")[0]
    s = Search(Bowl(), "nrmse", first, (0.35, 1.45), [], (1, 2, 3, 4), 4, 4, math.inf)
    assert refine_stage(s, (), steps=(1 / 32, 0.02), halvings=3)
    assert s.best.alpha == pytest.approx(0.9, abs=(1.1 / 32) / 8)     # the last step
    assert s.best.candidate.warp[1][0] == pytest.approx(-0.12, abs=0.02 / 8)
    assert max(abs(x) for k, fam in enumerate(s.best.candidate.warp) for j, x in enumerate(fam) if (k, j) != (1, 0)) < 1e-9


def test_candidates_still_running_at_the_deadline_are_ended(saddle):
    """The process pool's workers of candidates still running when the deadline passes are
    ended, so that a long simulation cannot hold the command past its budget; the batch returns
    what finished, and the next batch starts a new pool."""
    import multiprocessing
    import time

    d = design_contract.read(saddle[1])
    job = job_of(d, False, "paper", 20, 300)
    lo, hi = d.alpha_range
    cands = [Candidate(alpha=float(lo + f * (hi - lo))) for f in (0.3, 0.4, 0.5, 0.6, 0.35, 0.45)]
    with Runner(job, workers=2) as runner:
        runner.map([cands[0]], "warm-up")                                # one candidate: run in this process
        start = time.monotonic()
        evaluate(job, cands[0], warm=False)                              # what a new candidate takes here, now
        took = time.monotonic() - start
        before = set(multiprocessing.active_children())                 # children of earlier tests, if any
        deadline = time.monotonic() + 0.25 * took                        # before any of the three can finish
        assert time.monotonic() < deadline                              # the batch starts before the deadline
        got = runner.map(cands[1:4], "test", deadline)
        assert time.monotonic() >= deadline                             # and waits for it before ending them
        assert runner.pool is None and len(got) < 3
        assert not set(multiprocessing.active_children()) - before      # this pool's workers were ended and joined
        again = runner.map(cands[4:], "test")                           # two new candidates: a new pool
        assert runner.pool is not None
    assert len(again) == 2 and all(e.converged for e in again)
