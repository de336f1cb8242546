"""Inverse design (``egg optimize``): tune the layout so that the deployed grid lands on the
surface, not only the geometry (issue 16).

Every candidate is an exact layout of the same surface (:mod:`egg.design_space`: alpha in the
feasible domain, a smooth spacing function per family, the supports, optionally the lamella
thickness), laid out and simulated by :mod:`egg.evaluation`. The choices are partly discrete
(supports, stocks) and every objective value is a full simulation whose value jumps where a
member changes its path across a mesh vertex, so the search is derivative-free, in the manner of
a coordinate (compass) search (Kolda, Lewis and Torczon, SIAM Review 45, 2003):

1. thickness: each stock the designer names, at the starting layout;
2. alpha: a grid over the feasible domain, then halved steps around the best;
3. supports: moves of one support along the boundary by up to two connections (and, with a
   maximum count, one more or one fewer), the best improving move taken until none improves;
4. spacing: the two coefficients of each family's spacing function stepped by +-h, h halved
   when no step improves;

candidates that only move supports share their layout, hence the model's DOFs, and are
warm-started from the last equilibrium on it (:mod:`egg.evaluation`);

stages 2-4 repeat until a round improves nothing or 75% of the budget is spent. The rest of the
budget draws the trade-off: the deviation against the number of supports (the best set found
for each count, removing and adding one support at a time from the chosen set) and against alpha
(at the chosen spacing and supports), as a Pareto front. The chosen design is then simulated
again with the full settings, and that deviation is what the tuned design.json reports.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import design_space as space
from .contracts import design as design_contract
from .contracts.design import Design
from .errors import EggValueError
from .evaluation import Evaluation, Job, Runner, design_of, simulate_design
from .progress import report

GOALS = ("nrmse", "max")
KEEPABLE = ("alpha", "spacing", "supports")
#: share of the budget the search may use; the rest draws the trade-off
SEARCH_SHARE = 0.75
#: vertices on the longest member of a candidate's simulation without gravity: on the pavilion
#: 2.943 mm NRMSE against 2.950 mm at 50, in half the time
SEARCH_POINTS = 25
#: an evaluation improves on the best when its score is lower by this share
IMPROVEMENT = 1e-3
#: the first round's step of the spacing coefficients: on the archway, a = -0.2 for family 1
#: (close to the monotone limit 0.75 / pi = 0.239) lowered the NRMSE by 12% at alpha 66 deg, which
#: steps of 0.08 reach only after three rounds of 8 candidates
FIRST_SPACING_STEP = 0.16


@dataclass
class Search:
    """The state of a search: the ``runner``, the ``goal``, the ``best`` evaluation so far, the
    feasible alpha ``domain`` (rad), the boundary ``loop`` and the ``corners`` (connection ids),
    the allowed support counts and the ``deadline`` (time.monotonic)."""

    runner: Runner
    goal: str
    best: Evaluation
    domain: tuple[float, float]
    loop: list
    corners: tuple
    min_supports: int
    max_supports: int
    deadline: float
    rounds: list = field(default_factory=list)

    def time_left(self) -> bool:
        return time.monotonic() < self.deadline

    def take(self, evaluations) -> bool:
        """Keep the best of ``evaluations`` if it improves on :attr:`best`; True if it did."""
        top = min(evaluations, key=lambda e: e.score(self.goal), default=None)
        if top is not None and top.score(self.goal) < self.best.score(self.goal) * (1 - IMPROVEMENT):
            self.best = top
            return True
        return False

    def here(self, **changes) -> space.Candidate:
        """The best candidate with explicit supports and ``changes``."""
        return replace(self.best.candidate, **{"supports": self.best.supports, **changes})


def thickness_stage(s: Search, thicknesses) -> None:
    if thicknesses and s.time_left():
        s.take(s.runner.map([s.here(thickness=float(t)) for t in thicknesses], "thickness", s.deadline))


def alpha_stage(s: Search, first: bool) -> bool:
    """A grid over the domain on the first round, then halved steps around the best alpha."""
    improved = False
    step = (s.domain[1] - s.domain[0]) / 8
    if first and s.time_left():
        improved |= s.take(s.runner.map([s.here(alpha=a) for a in space.alpha_grid(s.domain, 7)], "alpha", s.deadline))
    for _ in range(2 if first else 1):
        step /= 2
        if not s.time_left():
            break
        a = s.best.alpha
        cands = [s.here(alpha=space.clip_alpha(a + d, s.domain)) for d in (-step, step)]
        improved |= s.take(s.runner.map(cands, "alpha", s.deadline))
    return improved


def supports_stage(s: Search) -> bool:
    improved = False
    while s.time_left():
        ids = s.best.supports
        sets = space.support_moves(s.loop, ids, s.corners)
        if len(ids) < s.max_supports:
            sets += space.support_additions(s.loop, ids)
        if len(ids) > s.min_supports:
            sets += space.support_removals(ids, s.corners)
        if not sets or not s.take(s.runner.map([s.here(supports=tuple(x)) for x in sets], "supports", s.deadline)):
            break
        improved = True
    return improved


def spacing_stage(s: Search, step: float = 0.08, smallest: float = 0.02) -> bool:
    improved = False
    while step >= smallest and s.time_left():
        w = [list(f) for f in s.best.candidate.warp]
        cands = []
        for fam in (0, 1):
            for k in (0, 1):
                for sign in (1, -1):
                    new = [list(f) for f in w]
                    new[fam][k] = round(new[fam][k] + sign * step, 6)
                    if space.is_monotone(new[fam]):
                        cands.append(s.here(warp=tuple(tuple(f) for f in new)))
        if s.take(s.runner.map(cands, "spacing", s.deadline)):
            improved = True
        else:
            step /= 2
    return improved


def search(s: Search, keep=(), thicknesses=()) -> Evaluation:
    """Run the stages (module doc) until a round improves nothing or the deadline passes."""
    thickness_stage(s, thicknesses)
    first = True
    while s.time_left():
        improved = False
        if "alpha" not in keep:
            improved |= alpha_stage(s, first)
        if "supports" not in keep:
            improved |= supports_stage(s)
        if "spacing" not in keep:
            improved |= spacing_stage(s, step=FIRST_SPACING_STEP if first else FIRST_SPACING_STEP / 4)
        s.rounds.append(s.best.score(s.goal))
        first = False
        if not improved:
            break
    return s.best


def supports_front(s: Search, deadline: float, additions: int = 3) -> None:
    """Evaluate the chosen layout with one support fewer (greedily, down to the corners) and one
    more (up to ``additions`` more), so that every support count has its best set."""
    ids = s.best.supports
    while len(ids) > len(s.corners) and time.monotonic() < deadline:
        evs = s.runner.map([s.here(supports=x) for x in space.support_removals(ids, s.corners)],
                             "front: supports", deadline)
        ids = min(evs, key=lambda e: e.score(s.goal)).supports if evs else ids
        if not evs:
            break
    ids = s.best.supports
    for _ in range(additions):
        if time.monotonic() >= deadline:
            break
        evs = s.runner.map([s.here(supports=x) for x in space.support_additions(s.loop, ids)],
                             "front: supports", deadline)
        if not evs:
            break
        ids = min(evs, key=lambda e: e.score(s.goal)).supports


def alpha_front(s: Search, deadline: float, count: int = 7) -> None:
    """The chosen spacing and supports at ``count`` alphas over the domain."""
    s.runner.map([s.here(alpha=a) for a in space.alpha_grid(s.domain, count)], "front: alpha", deadline)


def pareto(points: list[dict], key: str, goal: str) -> list[dict]:
    """Mark each point ``pareto`` when no other point has a ``key`` at most its own and a lower
    ``goal`` deviation (fewer supports and closer to the surface)."""
    for p in points:
        p["pareto"] = not any(q is not p and q[key] <= p[key] and q[goal] < p[goal] for q in points)
    return points


def fronts(s: Search, goal: str) -> dict:
    """The trade-off from every evaluation: per support count the best set at the chosen layout,
    and per alpha the evaluation at the chosen spacing and supports (plain dicts, metres and
    radians; ``chosen`` marks the tuned design)."""
    best = s.best
    by_count: dict[int, Evaluation] = {}
    by_alpha: dict[float, Evaluation] = {}
    for ev in s.runner.seen.values():
        if ev.error is not None or not ev.converged:
            continue
        same_layout = ev.candidate.layout_key == best.candidate.layout_key
        if same_layout:
            n = len(ev.supports)
            if n not in by_count or ev.score(goal) < by_count[n].score(goal):
                by_count[n] = ev
        if (ev.candidate.warp, ev.candidate.thickness, ev.supports) == (
                best.candidate.warp, best.candidate.thickness, best.supports):
            by_alpha[round(ev.alpha, 9)] = ev
    supports = [{"supports": n, "ids": list(e.supports), "nrmse": e.nrmse, "max": e.max,
                 "chosen": e.supports == best.supports} for n, e in sorted(by_count.items())]
    alphas = [{"alpha": a, "nrmse": e.nrmse, "max": e.max, "chosen": e is best or math.isclose(a, best.alpha)}
              for a, e in sorted(by_alpha.items())]
    return {"supports": pareto(supports, "supports", goal), "alpha": alphas}


def check_options(goal: str, keep, budget: float, supports, max_supports, thicknesses, workers) -> None:
    """Refuse options that cannot be searched (one line each), before any work."""
    if goal not in GOALS:
        raise EggValueError(f"goal {goal!r} is neither nrmse nor max; use --goal nrmse")
    bad = [k for k in keep if k not in KEEPABLE]
    if bad:
        raise EggValueError(f"--keep {bad[0]!r} is not one of {', '.join(KEEPABLE)}; e.g. --keep alpha")
    if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not math.isfinite(budget) or budget <= 0:
        raise EggValueError(f"budget {budget!r} is not a positive number of seconds; use e.g. --budget 10min")
    for name, n in (("--supports", supports), ("--supports max", max_supports)):
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 4):
            raise EggValueError(f"{name} {n!r}: give a whole number of at least 4 (the four corners are always held)")
    if supports is not None and max_supports is not None:
        raise EggValueError("give either --supports N or --supports max N, not both")
    for t in thicknesses:
        if not (isinstance(t, (int, float)) and math.isfinite(t) and 0 < t < 0.1):
            raise EggValueError(f"thickness {t!r} m is not a lamella thickness; give e.g. --thickness 1mm 3mm")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise EggValueError(f"workers {workers!r} must be a positive whole number; use e.g. --workers 2")


def job_of(design: Design, gravity: bool, friction, points: int, max_iter: int) -> Job:
    """The :class:`~egg.evaluation.Job` of a design: its surface, corners, member counts,
    lamella and notch tolerance, with the search's simulation settings."""
    counts = tuple(sum(1 for m in design.members if m.family == f) for f in (0, 1))
    lam = design.lamella
    return Job(design.surface.to_dict(), tuple(tuple(float(x) for x in c) for c in design.corners), counts,
               float(lam.width), float(lam.thickness), lam.material, float(design.notch_tolerance),
               bool(gravity), friction, int(points), int(max_iter))


def run_optimize(design: str | Path | Design, *, out: str | Path | None = None, goal: str = "nrmse",
                 supports: int | None = None, max_supports: int | None = None, keep=(), budget: float = 600.0,
                 thicknesses=(), gravity: bool = False, friction: str | float = "paper", points: int = 50,
                 search_points: int | None = None, max_iter: int = 300, workers: int | None = None,
                 scheduler: str | None = None, scheduler_timeout: float = 10.0,
                 allow_insecure_scheduler: bool = False, client=None, pictures: str | Path | None = None,
                 force: bool = False, progress=None) -> Design:
    """``egg optimize``: a tuned design of the same surface whose simulated grid lands closer to
    it (module doc for the search).

    ``design``: design.json (a path) or a :class:`~egg.contracts.design.Design` laid out by
    ``egg layout``; ``goal``: "nrmse" or "max" (the simulated deviation to lower); ``supports``:
    a fixed number N of supports, corners included (default: as many as the design has), or
    ``max_supports``: at most N; ``keep``: any of "alpha", "spacing", "supports", left as they
    are; ``budget``: seconds of search (the final simulations come on top); ``thicknesses``:
    lamella thicknesses (m) of stocks to try besides the design's. Simulation settings as in
    :func:`egg.sim.run_simulate` (``gravity``, ``friction``, ``points``, ``max_iter``); the
    candidates are simulated with ``search_points`` vertices on the longest member (None: 25
    without gravity; with gravity ``points``, as coarse rods can stall the load continuation),
    the chosen design and the untuned one with ``points``. ``workers``: processes (default all cores), or
    ``scheduler``/``client``: a Dask scheduler as for ``egg scale``
    (:func:`egg.sim.cluster.connect`).

    ``out``: the tuned design.json (None: not written; an existing file must be a design
    unless ``force``); ``pictures``: a folder for front_supports.png and front_alpha.png, owned
    through :class:`egg.outputs.OutputFolder`. Returns the tuned
    :class:`~egg.contracts.design.Design`; its field ``optimize`` records the tuned choices, the
    simulated deviation of the tuned and the untuned design with the settings that reproduce it,
    and the trade-off fronts.
    """
    from contextlib import nullcontext

    from .outputs import OutputFolder, check_output, is_special, write_output_json
    from .sim.model import check_settings
    from .sim.simulate import as_design, inputs_of

    keep = tuple(keep)
    thicknesses = tuple(float(t) for t in thicknesses)
    check_options(goal, keep, budget, supports, max_supports, thicknesses, workers)
    check_settings(points=points, friction=friction, max_iter=max_iter)
    if search_points is None:
        search_points = points if gravity else min(points, SEARCH_POINTS)
    check_settings(points=search_points)
    base = as_design(design)
    if out is not None:
        check_output(out, design_contract.SCHEMA, force)
    started = time.monotonic()
    own = scheduler is not None and client is None
    if own:
        from .sim.cluster import connect

        client = connect(scheduler, scheduler_timeout, allow_insecure_scheduler)
    job = job_of(base, gravity, friction, search_points, max_iter)
    try:
        folder = (OutputFolder(pictures, command="egg optimize", inputs=inputs_of(base), force=force)
                  if pictures is not None else nullcontext())
        with folder, Runner(job, workers=workers, client=client, progress=progress) as runner:
            corners = space.corner_ids(base)
            loop = space.boundary_loop(base)
            ids = tuple(s.connection for s in base.supports)
            count = supports if supports is not None else len(set(ids) | set(corners))
            count = count if max_supports is None else min(count, max_supports)
            start = space.Candidate(alpha=float(base.alpha),
                                    supports=space.resize_supports(loop, ids, corners, count))
            first = runner.map([start], "untuned")[0]
            if first.error is not None:
                raise EggValueError(f"the design cannot be laid out again ({first.error}); lay it out with "
                                    "`egg layout` on its surface first")
            lo_n = count if max_supports is None else len(corners)
            hi_n = count if max_supports is None else max_supports
            s = Search(runner, goal, first, tuple(base.alpha_range), loop, corners, lo_n, hi_n,
                       started + SEARCH_SHARE * budget)
            search(s, keep, thicknesses)
            front_deadline = started + budget
            if "alpha" not in keep and time.monotonic() < front_deadline:
                alpha_front(s, front_deadline)
            if "supports" not in keep:
                supports_front(s, front_deadline)
            trade = fronts(s, goal)
            report(progress, "optimize: final simulations", 0, 2)
            tuned = design_of(job, s.best.candidate)
            tuned = design_contract.from_dict(tuned.to_dict())  # what the file holds, as it is read back
            final = simulate_design(job, tuned, points)
            report(progress, "optimize: final simulations", 1, 2)
            untuned = simulate_design(job, base, points)
            report(progress, "optimize: final simulations", 2, 2)
            record = {
                "goal": goal, "budget_s": float(budget), "seconds": round(time.monotonic() - started, 3),
                "evaluations": runner.count,
                "warm_started": sum(1 for e in runner.seen.values() if e.warm), "rounds": s.rounds,
                "settings": {"gravity": bool(gravity), "friction": friction, "points": int(points), "scale": 1.0,
                             "max_iter": int(max_iter), "search_points": int(search_points)},
                "tuned": {**s.best.candidate.to_dict(), "alpha": tuned.alpha,
                          "supports": [x.connection for x in tuned.supports],
                          "thickness": tuned.lamella.thickness, "converged": final.converged,
                          "deviation": final.deviation.to_dict(),
                          "deviation_midsurface": final.deviation_midsurface.to_dict()},
                "untuned": {"alpha": base.alpha, "supports": [x.connection for x in base.supports],
                            "spacing": base.spacing, "thickness": base.lamella.thickness,
                            "converged": untuned.converged, "deviation": untuned.deviation.to_dict(),
                            "deviation_midsurface": untuned.deviation_midsurface.to_dict()},
                "improvement": 1.0 - final.deviation.nrmse / untuned.deviation.nrmse
                if untuned.deviation.nrmse > 0 else 0.0,
                "fronts": trade,
            }
            if pictures is not None:
                from .optimize_pictures import front_pictures

                files = front_pictures(trade, goal, folder.path)
                record["pictures"] = {k: str(v) for k, v in files.items()}
            tuned = replace(tuned, extra={**tuned.extra, "optimize": record})
            inside = (out is not None and pictures is not None and not is_special(Path(out))
                      and Path(out).parent.resolve() == Path(pictures).resolve())
            if inside:  # the folder's own file, replaced on a re-run like its pictures
                design_contract.write(folder.path(Path(out).name), tuned)
            elif out is not None:
                write_output_json(out, tuned.to_dict(), force=force)
    finally:
        if own:
            client.close()
    return tuned


#: the demo's search: a short budget, without gravity (the demo stays quick: a candidate under
#: gravity needs full rods, several times slower)
DEMO_BUDGET = 12.0


def demo_step(out_dir: Path, design_path: Path, progress=None) -> dict:
    """The inverse-design step of ``egg demo``: a short search (:data:`DEMO_BUDGET` seconds,
    without gravity) writing ``optimize/tuned.json`` and the fronts'
    pictures under ``out_dir``; returns the tuned design next to the untuned one for the HTML
    summary (``figures``, ``pictures`` relative to ``out_dir``, the design's link)."""
    folder = Path(out_dir) / "optimize"
    tuned = run_optimize(design_path, out=folder / "tuned.json", budget=DEMO_BUDGET, pictures=folder,
                         progress=progress)
    r = tuned.extra["optimize"]
    t, u = r["tuned"], r["untuned"]

    def figures(side: dict) -> str:
        d = side["deviation"]
        return (f"NRMSE {1e3 * d['nrmse']:.3f} mm, max {1e3 * d['max']:.2f} mm; alpha "
                f"{math.degrees(side['alpha']):.2f} deg, {len(side['supports'])} supports")

    return {
        "tuned design": "optimize/tuned.json",
        "figures": {"simulated": "without gravity, as the search ran",
                    "untuned (alpha auto, uniform spacing)": figures(u), "tuned": figures(t),
                    "NRMSE lower by": f"{100 * r['improvement']:.1f}%",
                    "candidates simulated": f"{r['evaluations']} in {r['seconds']:.0f} s (budget {DEMO_BUDGET:g} s)"},
        "pictures": [f"optimize/{Path(v).name}" for v in r.get("pictures", {}).values()],
    }
