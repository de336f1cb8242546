"""Inverse design (``egg optimize``): tune the layout so that the deployed grid lands on the
surface, not only the geometry (issue 16).

Every candidate is an exact layout of the same surface (:mod:`egg.design_space`: alpha in the
feasible domain, a smooth spacing function per family, the supports, the lamella thickness among
the stocks of its material), laid out and simulated by :mod:`egg.evaluation`. The choices are
partly discrete (supports, stocks) and every objective value is a full simulation whose value
jumps where a member changes its path across a mesh vertex, so the search is derivative-free, in
the manner of a coordinate (compass) search (Kolda, Lewis and Torczon, SIAM Review 45, 2003):

1. thickness: the design's and each stock (at most 1/5 of the width, SCF 2020 3.4), at the best
   layout so far;
2. alpha: a grid over the feasible domain, then halved steps around the best;
3. spacing: the coefficients of each family's spacing function stepped by +-h / k, h halved
   when no step improves;
4. supports: moves of one support along the boundary by up to two connections (and, with a
   maximum count, one more or one fewer), until none improves;

polls are opportunistic: once a candidate improves, no new one of its batch starts (the
candidates along the last improving direction go first), and the best of those run is taken;

candidates that only move supports share their layout, hence the model's DOFs, and are
warm-started from the last equilibrium on it (:mod:`egg.evaluation`); a candidate where a member
breaks (E kappa h / 2 above the strength) does not count.

Stages 1-4 repeat until a round improves nothing or 55% of the budget is spent; then, up to 75%, a pattern
search (Hooke and Jeeves) moves alpha and all spacing coefficients at once with shrinking steps.
The rest of the budget draws the trade-off: the deviation against the number of supports (the
best set found for each count, removing and adding one support at a time from the chosen set)
and against alpha (at the chosen spacing and supports), as a Pareto front. The chosen design is
then simulated again from the design surface, and that deviation is what the tuned design.json
reports; when it is not lower than the input's, the input design is written instead.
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
KEEPABLE = ("alpha", "spacing", "supports", "thickness")
#: share of the budget the search may use; the rest draws the trade-off
SEARCH_SHARE = 0.75
#: share of the budget after which stages 1-4 stop, leaving the rest of the search to the pattern
#: search (on a loaded machine the first round alone can fill the search share)
ROUNDS_SHARE = 0.55
#: an evaluation improves on the best when its score is lower by this share
IMPROVEMENT = 1e-3
#: the first round's step of the spacing coefficients: on the archway, a = -0.2 for family 1
#: (close to the monotone limit 0.75 / pi = 0.239) lowered the NRMSE by 12% at alpha 66 deg, which
#: steps of 0.08 reach only after three rounds of 8 candidates
FIRST_SPACING_STEP = 0.16
#: the first steps of the final pattern search (:func:`refine_stage`): alpha by 1/32 of the
#: domain's width, the spacing coefficients by 0.08 / k (on a loaded machine the compass stages
#: may not have reached the spacing at all: on the archway they were cut before it at 55% of a
#: 10 min budget, at 19 s a candidate)
REFINE_STEPS = (1 / 32, 0.08)
#: how often the pattern search halves its steps before it stops (the last: 1/256 and 0.01)
REFINE_HALVINGS = 3
#: the paper's rule for the section: thickness below 1/5 of the width (SCF 2020, Section 3.4)
MAX_THICKNESS_PER_WIDTH = 0.2


@dataclass
class Search:
    """The state of a search: the ``runner``, the ``goal``, the ``best`` evaluation so far, the
    feasible alpha ``domain`` (rad), the boundary ``loop`` and the ``corners`` (connection ids),
    the allowed support counts and the ``deadline`` (time.monotonic), the best score after each
    round (``rounds``)."""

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
    #: a member of the starting design already breaks (then breaking does not rule a candidate out)
    start_breaks: bool = False
    #: until when (time.monotonic) candidates still running at the deadline are waited for
    hard: float | None = None
    #: the direction of the last improving move (:func:`direction`): polls try it first
    hint: tuple = ()

    def time_left(self) -> bool:
        return time.monotonic() < self.deadline

    def feasible(self, ev: Evaluation) -> bool:
        """A candidate counts when no member breaks (bending stress E kappa h / 2 above the
        material's strength), unless the starting design already breaks."""
        return self.start_breaks or not ev.breaks

    def take(self, evaluations) -> bool:
        """Keep the best feasible one of ``evaluations`` if it improves on :attr:`best`; True if it did."""
        top = min((e for e in evaluations if self.feasible(e)), key=lambda e: e.score(self.goal), default=None)
        if top is not None and top.score(self.goal) < self.best.score(self.goal) * (1 - IMPROVEMENT):
            self.best = top
            return True
        return False

    def poll(self, candidates, step: str, opportunistic: bool = True) -> bool:
        """Evaluate ``candidates`` (those along the last improving direction first) and keep the
        best if it improves (:meth:`take`); ``opportunistic``: no new candidate starts once one
        improves (Kolda, Lewis and Torczon 2003, 3.7), so that a successful poll costs about as
        many candidates as there are workers."""
        before = self.best
        if self.hint:
            candidates = sorted(candidates, key=lambda c: -sum(
                x * y for x, y in zip(direction(before.candidate, c, self.domain), self.hint)))
        bar = before.score(self.goal) * (1 - IMPROVEMENT)
        enough = (lambda e: self.feasible(e) and e.score(self.goal) < bar) if opportunistic else None
        if not self.take(self.runner.map(candidates, self.label(step), self.deadline, self.hard, enough)):
            return False
        self.hint = direction(before.candidate, self.best.candidate, self.domain)
        return True

    def label(self, step: str) -> str:
        """The progress label of ``step`` with the best score so far (mm)."""
        return f"{step} (best {1e3 * self.best.score(self.goal):.3f} mm)"

    def here(self, **changes) -> space.Candidate:
        """The best candidate with explicit supports and ``changes``."""
        return replace(self.best.candidate, **{"supports": self.best.supports, **changes})


def direction(a: space.Candidate, b: space.Candidate, domain) -> tuple[float, ...]:
    """The move from ``a`` to ``b`` in the continuous choices: alpha as a share of the domain's
    width, then every spacing coefficient times its term's k (its effect on the slope w')."""
    da = ((b.alpha or 0.0) - (a.alpha or 0.0)) / (domain[1] - domain[0]) if None not in (a.alpha, b.alpha) else 0.0
    dw = [(k + 1) * (y - x) for fa, fb in zip(a.warp, b.warp) for k, (x, y) in enumerate(zip(fa, fb))]
    return (da, *dw)


def thickness_stage(s: Search, thicknesses) -> bool:
    """Each stock thickness at the best layout so far."""
    if not thicknesses or not s.time_left():
        return False
    return s.poll([s.here(thickness=None if t is None else float(t)) for t in (None, *thicknesses)], "thickness", opportunistic=False)


def alpha_stage(s: Search, first: bool) -> bool:
    """A grid over the domain on the first round, then halved steps around the best alpha."""
    improved = False
    step = (s.domain[1] - s.domain[0]) / 8
    if first and s.time_left():
        improved |= s.poll([s.here(alpha=a) for a in space.alpha_grid(s.domain, 7)], "alpha", opportunistic=False)
    for _ in range(2 if first else 1):
        step /= 2
        if not s.time_left():
            break
        a = s.best.alpha
        cands = [s.here(alpha=space.clip_alpha(a + d, s.domain)) for d in (-step, step)]
        improved |= s.poll(cands, "alpha")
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
        if not sets or not s.poll([s.here(supports=tuple(x)) for x in sets], "supports"):
            break
        improved = True
    return improved


def spacing_stage(s: Search, step: float = 0.08, smallest: float = 0.02) -> bool:
    improved = False
    while step >= smallest and s.time_left():
        cands = [s.here(warp=w) for w in space.warp_steps(s.best.candidate.warp, step)]
        if s.poll(cands, "spacing"):
            improved = True
        else:
            step /= 2
    return improved


def refine_stage(s: Search, keep=(), steps=REFINE_STEPS, halvings: int = REFINE_HALVINGS) -> bool:
    """A pattern search over the continuous choices at once (Hooke and Jeeves, J. ACM 8, 1961):
    alpha and every spacing coefficient polled by +-their step in one batch, together with the
    pattern move (the last improving move repeated); the best improving point is taken, and
    when none improves, every step is halved, ``halvings`` times. ``steps``: (alpha as a share
    of the domain's width, spacing coefficient)."""
    width = s.domain[1] - s.domain[0]
    da, dc = steps[0] * width, steps[1]
    improved, last = False, None
    for _ in range(halvings + 1):
        while s.time_left():
            here = s.best.candidate
            cands = []
            if "alpha" not in keep:
                cands += [s.here(alpha=space.clip_alpha(s.best.alpha + d, s.domain)) for d in (-da, da)]
            if "spacing" not in keep:
                cands += [s.here(warp=w) for w in space.warp_steps(here.warp, dc)]
            if last is not None:
                cands.append(last)
            before = s.best
            if not s.poll(cands, "refine"):
                last = None
                break
            improved = True
            last = pattern_move(s, before, s.best)
        da, dc = da / 2, dc / 2
    return improved


def pattern_move(s: Search, before: Evaluation, after: Evaluation) -> space.Candidate | None:
    """The candidate one more move of ``before`` -> ``after`` along the same direction (alpha
    kept in the domain, spacing kept monotone), or None when it leaves the design space."""
    a, b = before.candidate, after.candidate
    alpha = space.clip_alpha(2 * after.alpha - before.alpha, s.domain)
    w = tuple(tuple(round(2 * y - x, 6) for x, y in zip(fa, fb)) for fa, fb in zip(a.warp, b.warp))
    if not all(space.is_monotone(f) for f in w):
        return None
    return s.here(alpha=alpha, warp=w)


def search(s: Search, keep=(), thicknesses=(), rounds_until: float | None = None) -> Evaluation:
    """Run the stages (module doc) until a round improves nothing or ``rounds_until``
    (time.monotonic; None: the deadline) passes, then, until the deadline, the pattern search
    over the continuous choices, and once more the supports when it moved."""
    deadline = s.deadline
    s.deadline = deadline if rounds_until is None else min(rounds_until, deadline)
    first = True
    while s.time_left():
        improved = thickness_stage(s, thicknesses)
        if "alpha" not in keep:
            improved |= alpha_stage(s, first)
        if "spacing" not in keep:
            improved |= spacing_stage(s, step=FIRST_SPACING_STEP if first else FIRST_SPACING_STEP / 4)
        if "supports" not in keep:
            improved |= supports_stage(s)
        s.rounds.append(s.best.score(s.goal))
        first = False
        if not improved:
            break
    s.deadline = deadline
    if not ({"alpha", "spacing"} <= set(keep)) and refine_stage(s, keep) and "supports" not in keep:
        supports_stage(s)
    if s.rounds and s.best.score(s.goal) < s.rounds[-1]:
        s.rounds.append(s.best.score(s.goal))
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


def stock_choices(base: Design, thicknesses, keep) -> tuple[tuple[float, ...], list[dict]]:
    """The lamella thicknesses (m) the search may try besides the design's: ``thicknesses`` as
    given, or None: the stocks of the design's material (:func:`egg.materials.stock_thicknesses`),
    those thicker than 1/5 of the width left out (SCF 2020, 3.4; the design's own thickness is
    always the other choice); nothing with ``keep`` "thickness". Returns them and the stocks
    left out, with the reason."""
    from .materials import stock_thicknesses

    if "thickness" in keep:
        return (), []
    lam = base.lamella
    given = thicknesses is not None
    pool = tuple(float(t) for t in thicknesses) if given else stock_thicknesses(lam.material)
    limit = MAX_THICKNESS_PER_WIDTH * float(lam.width)
    if given:
        for t in pool:
            if t > limit * (1 + 1e-9):
                raise EggValueError(f"--thickness {1e3 * t:g} mm is more than 1/5 of the lamella width "
                                    f"({1e3 * lam.width:g} mm), the paper's limit for a grid that deploys; "
                                    f"give a thickness of at most {1e3 * limit:g} mm")
    skipped = [{"thickness": t, "why": f"more than 1/5 of the width ({1e3 * limit:g} mm)"}
               for t in pool if t > limit * (1 + 1e-9)]
    keepers = tuple(t for t in pool if t <= limit * (1 + 1e-9) and not math.isclose(t, lam.thickness, abs_tol=1e-9))
    return keepers, skipped


def side_record(design: Design, sim, candidate: space.Candidate | None = None) -> dict:
    """The choices and simulated deviation of one side (tuned or untuned) of the record."""
    extra = candidate.to_dict() if candidate is not None else {"spacing_warp": None}
    return {**extra, "alpha": float(design.alpha), "spacing": design.spacing,
            "supports": [x.connection for x in design.supports], "thickness": float(design.lamella.thickness),
            "converged": bool(sim.converged), "deviation": sim.deviation.to_dict(),
            "deviation_midsurface": sim.deviation_midsurface.to_dict(), "breaking": list(sim.breaking),
            "utilisation": max((m.utilisation for m in sim.stress), default=0.0)}


def better(tuned, untuned, goal: str) -> bool:
    """True when the ``tuned`` simulation converged and deviates less than the ``untuned`` one
    by the ``goal``, and breaks no member that the untuned one did not break."""
    if not tuned.converged:
        return False
    if untuned.converged:
        key = (lambda sim: sim.deviation.nrmse) if goal == "nrmse" else (lambda sim: sim.deviation.max)
        if key(tuned) >= key(untuned):
            return False
    return not set(tuned.breaking) - set(untuned.breaking)


def run_optimize(design: str | Path | Design, *, out: str | Path | None = None, goal: str = "nrmse",
                 supports: int | None = None, max_supports: int | None = None, keep=(), budget: float = 600.0,
                 thicknesses=None, gravity: bool = False, friction: str | float = "paper", points: int = 50,
                 search_points: int | None = None, max_iter: int = 300, workers: int | None = None,
                 scheduler: str | None = None, scheduler_timeout: float = 10.0,
                 allow_insecure_scheduler: bool = False, client=None, pictures: str | Path | None = None,
                 force: bool = False, progress=None) -> Design:
    """``egg optimize``: a tuned design of the same surface whose simulated grid lands closer to
    it (module doc for the search).

    ``design``: design.json (a path) or a :class:`~egg.contracts.design.Design` laid out by
    ``egg layout``; ``goal``: "nrmse" or "max" (the simulated deviation to lower); ``supports``:
    a fixed number N of supports, corners included (default: as many as the design has), or
    ``max_supports``: at most N; ``keep``: any of "alpha", "spacing", "supports", "thickness",
    left as they are; ``budget``: seconds of search (the final simulations come on top);
    ``thicknesses``: lamella thicknesses (m) to try besides the design's (None: the stocks of
    the design's material, :func:`stock_choices`). Simulation settings as in
    :func:`egg.sim.run_simulate` (``gravity``, ``friction``, ``points``, ``max_iter``); the
    candidates are simulated with ``search_points`` vertices on the longest member (None: as
    ``points``), the chosen design and the untuned one once more, from the design surface, with
    ``points``. ``workers``: processes (default all cores), or ``scheduler``/``client``: a Dask
    scheduler as for ``egg scale`` (:func:`egg.sim.cluster.connect`).

    ``out``: the tuned design.json (None: not written; an existing file must be a design
    unless ``force``); ``pictures``: a folder for front_supports.png and front_alpha.png, owned
    through :class:`egg.outputs.OutputFolder`. Returns the tuned
    :class:`~egg.contracts.design.Design`; its field ``optimize`` records the tuned choices, the
    simulated deviation of the tuned and the untuned design with the settings that reproduce it,
    and the trade-off fronts. When the tuned design's final simulation does not deviate less
    than the untuned one (:func:`better`), the input design is what is returned and written,
    and ``optimize.written`` is "untuned" (the command then exits 1).
    """
    from contextlib import nullcontext

    from .outputs import OutputFolder, check_output, is_special, write_output_json
    from .sim.model import check_settings
    from .sim.simulate import as_design, inputs_of

    keep = tuple(keep)
    given = None if thicknesses is None else tuple(float(t) for t in thicknesses)
    check_options(goal, keep, budget, supports, max_supports, given or (), workers)
    check_settings(points=points, friction=friction, max_iter=max_iter)
    search_points = points if search_points is None else search_points
    check_settings(points=search_points)
    base = as_design(design)
    stocks, skipped = stock_choices(base, given, keep)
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
                       started + SEARCH_SHARE * budget, start_breaks=first.breaks, hard=started + budget)
            search(s, keep, stocks, rounds_until=started + ROUNDS_SHARE * budget)
            front_deadline = started + budget
            if "alpha" not in keep and time.monotonic() < front_deadline:
                alpha_front(s, front_deadline)
            if "supports" not in keep:
                supports_front(s, front_deadline)
            trade = fronts(s, goal)
            tuned, record = final_record(job, base, s, points, progress)
            record.update({
                "goal": goal, "budget_s": float(budget), "seconds": round(time.monotonic() - started, 3),
                "evaluations": runner.count,
                "warm_started": sum(1 for e in runner.seen.values() if e.warm), "rounds": s.rounds,
                "settings": {"gravity": bool(gravity), "friction": friction, "points": int(points), "scale": 1.0,
                             "max_iter": int(max_iter), "search_points": int(search_points)},
                "thickness_choices": [float(base.lamella.thickness), *stocks], "thickness_skipped": skipped,
                "fronts": trade,
            })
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


def final_record(job: Job, base: Design, s: Search, points: int, progress=None) -> tuple[Design, dict]:
    """The chosen design and the input simulated once more from the design surface with
    ``points``, and the record's figures: ``tuned`` and ``untuned``, the ``improvement``, and,
    when the thickness changed, how much of it the thickness alone gives (the input's layout at
    the tuned thickness) and how much the layout (``shares``). When the tuned design is not
    :func:`better`, the input is the design returned, ``written`` is "untuned" and the search's
    choice is kept under ``rejected``."""
    report(progress, "optimize: final simulations", 0, 2)
    chosen = design_contract.from_dict(design_of(job, s.best.candidate).to_dict())  # as the file reads back
    final = simulate_design(job, chosen, points)
    report(progress, "optimize: final simulations", 1, 2)
    untuned = simulate_design(job, base, points)
    report(progress, "optimize: final simulations", 2, 2)

    def lower(a, b) -> float:
        return 1.0 - a.deviation.nrmse / b.deviation.nrmse if b.deviation.nrmse > 0 else 0.0

    record = {"untuned": side_record(base, untuned)}
    tuned_side = side_record(chosen, final, s.best.candidate)
    if not better(final, untuned, s.goal):
        record.update({"written": "untuned", "tuned": record["untuned"], "improvement": 0.0,
                       "rejected": {**tuned_side, "improvement": lower(final, untuned)}})
        return base, record
    record.update({"written": "tuned", "tuned": tuned_side, "improvement": lower(final, untuned)})
    h = chosen.lamella.thickness
    if not math.isclose(h, base.lamella.thickness, abs_tol=1e-9):
        thinner = replace(base, lamella=replace(base.lamella, thickness=h))  # the section is not in the layout
        thin = simulate_design(job, thinner, points)
        record["shares"] = {"untuned_at_tuned_thickness": side_record(thinner, thin),
                            "thickness": lower(thin, untuned), "layout": lower(final, thin)}
    return chosen, record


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
                    "untuned (alpha auto, uniform spacing)": figures(u),
                    "tuned": figures(t) if r["written"] == "tuned" else
                    "no better design found within the budget: the input design is kept",
                    "NRMSE lower by": f"{100 * r['improvement']:.1f}%",
                    "candidates simulated": f"{r['evaluations']} in {r['seconds']:.0f} s (budget {DEMO_BUDGET:g} s)"},
        "pictures": [f"optimize/{Path(v).name}" for v in r.get("pictures", {}).values()],
    }
