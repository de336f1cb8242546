"""Evaluating candidate layouts for ``egg optimize``: lay each out exactly, simulate it, and
measure how far the deployed grid lands from the design surface.

A :class:`Job` (plain data: the surface record, the corners, the member counts, the lamella and
the simulation settings) and a :class:`~egg.design_space.Candidate` go to :func:`evaluate`,
which returns an :class:`Evaluation`. Candidates run in parallel through the same machinery as
``egg scale`` (:mod:`egg.sim.scaling`): a process pool on this machine, or the workers of a Dask
scheduler (:mod:`egg.sim.cluster`). Every worker process keeps the patch check (geodesic quad,
distance maps: the slow part of a layout) and its last few layouts, so a candidate that only
moves the supports is simulated without a new layout. Such a candidate has the same degrees of
freedom as the last one simulated on that layout (the supports are anchors, not DOFs), so its
simulation is warm-started from that equilibrium (``egg.sim.simulate.simulate(...,
initial=)``) instead of from the design surface.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

from . import cladding, planar_patch
from . import surface as surface_mod
from .contracts import design as design_contract
from .contracts.design import Design
from .design_space import Candidate, member_starts, with_supports
from .errors import EggError
from .progress import report

#: layouts a worker remembers (the supports stage re-uses one layout for many candidates)
LAYOUT_CACHE = 8
#: warm-start candidates that share a layout from the last equilibrium on it (module doc)
WARM_START = True


@dataclass(frozen=True)
class Job:
    """What every candidate shares: ``surface`` (the design's surface record, a dict),
    ``corners`` (4 x 3, m), member ``counts`` per family, the lamella ``width``, ``thickness``
    (m) and ``material``, the ``notch_tolerance`` (m), and the simulation settings
    (``gravity``, ``friction``, ``points`` on the longest member, ``max_iter``)."""

    surface: dict
    corners: tuple
    counts: tuple[int, int]
    width: float
    thickness: float
    material: str
    notch_tolerance: float
    gravity: bool = False
    friction: str | float = "paper"
    points: int = 25
    max_iter: int = 300

    @property
    def patch_key(self) -> tuple:
        return (self.surface.get("path"), self.surface.get("sha256"), self.corners)


@dataclass(frozen=True)
class Evaluation:
    """The simulated deviation of a candidate: ``nrmse``, ``mean``, ``max`` (m), whether the
    simulation ``converged``, the ``alpha`` (rad) and ``supports`` (connection ids) it used, the
    wall time in seconds, whether the simulation started ``warm`` (from the equilibrium of an
    earlier candidate on the same layout), and the ``error`` (one line) when it could not be
    laid out or simulated, and whether a member ``breaks`` (its bending stress above the
    material's strength)."""

    candidate: Candidate
    nrmse: float
    mean: float
    max: float
    converged: bool
    alpha: float
    supports: tuple[int, ...]
    seconds: float
    error: str | None = None
    warm: bool = False
    #: some member's peak bending stress E kappa h / 2 exceeds the material's strength
    breaks: bool = False

    def score(self, goal: str) -> float:
        """The objective (m): NRMSE or max deviation; infinite when it failed or did not converge."""
        if self.error is not None or not self.converged:
            return math.inf
        return self.nrmse if goal == "nrmse" else self.max


_PATCHES: dict = {}
_LAYOUTS: OrderedDict = OrderedDict()
#: per layout key, the solver result of the last converged simulation on that layout
_STATES: OrderedDict = OrderedDict()
#: a Dask worker runs several candidates in threads of one process: one layout at a time
_LOCK = threading.RLock()


def patch_of(job: Job):
    """(surface, patch check) of the job, computed once per process (:func:`egg.layout.check_patch`)."""
    from .layout import check_patch

    with _LOCK:
        if job.patch_key not in _PATCHES:
            surf = surface_mod.load_recorded(job.surface)
            _PATCHES.clear()
            _PATCHES[job.patch_key] = (surf, check_patch(surf, [list(c) for c in job.corners]))
        return _PATCHES[job.patch_key]


def design_of(job: Job, cand: Candidate) -> Design:
    """The exact layout of ``cand`` (:func:`egg.pipeline.layout_design` with the patch check
    re-used and, for a spacing other than uniform, the members' start positions given), as the
    design contract reads it back (raises its one-line error when it refuses the layout)."""
    from .pipeline import layout_design

    with _LOCK:
        key = (job.patch_key, job.counts, cand.layout_key)
        design = _LAYOUTS.get(key)
        if design is None:
            surf, check = patch_of(job)
            alpha = "auto" if cand.alpha is None else float(cand.alpha)
            starts = None
            if not cand.uniform:
                at = cladding.choose_alpha(check.scan) if cand.alpha is None else float(cand.alpha)
                quad = planar_patch.corners(check.patch.lengths, at)
                starts = {}
                for fam in (0, 1):
                    clad = cladding.curve(check.maps[fam], quad, check.patch.lengths)
                    starts[fam] = member_starts(clad.u1, clad.u2, job.counts[fam], cand.warp[fam])
            _, design = layout_design(surf, [list(c) for c in job.corners], alpha=alpha, members=job.counts,
                                      width=job.width, thickness=cand.thickness or job.thickness,
                                      material=job.material, notch_tolerance=job.notch_tolerance, check=check,
                                      starts=starts)
            if starts is not None:
                design = replace(design, spacing="tuned")
            # as design.json holds it, read back through the contract: a layout the contract refuses
            # (e.g. a connection a few micrometres past its member's end near the domain's edge) is
            # no candidate
            design = design_contract.from_dict(design.to_dict())
            _LAYOUTS[key] = design
            while len(_LAYOUTS) > LAYOUT_CACHE:
                _LAYOUTS.popitem(last=False)
        _LAYOUTS.move_to_end(key)
    return design if cand.supports is None else with_supports(design, cand.supports)


def simulate_design(job: Job, design: Design, points: int | None = None, initial=None):
    """The :class:`~egg.contracts.sim.Sim` of ``design`` with the job's settings (``points``
    overrides the job's); ``initial``: a warm start (:func:`simulate_outcome`)."""
    from .sim.document import sim_document

    return sim_document(simulate_outcome(job, design, points, initial))


def simulate_outcome(job: Job, design: Design, points: int | None = None, initial=None):
    """The :class:`~egg.sim.simulate.Outcome` of ``design`` with the job's settings, warm-started
    from the solver result ``initial`` of a model with the same DOFs when given (None: from the
    design surface)."""
    from .sim.simulate import simulate
    from .sim.solver import SolverOptions

    surf = patch_of(job)[0] if job.patch_key in _PATCHES else None
    return simulate(design, gravity=job.gravity, friction=job.friction, points=points or job.points,
                    options=SolverOptions(max_iter=job.max_iter),
                    surface=None if surf is None else (surf.vertices, surf.faces), initial=initial)


def evaluate(job: Job, cand: Candidate, warm: bool | None = None) -> Evaluation:
    """Lay out and simulate one candidate, warm-started (``warm``; None: :data:`WARM_START`) from
    the last converged equilibrium this process found on the same layout. A candidate that has
    no exact layout or whose simulation fails is an evaluation with an ``error``, not an
    exception (the search goes on)."""
    from .sim.document import sim_document

    t0 = time.perf_counter()
    key = (job.patch_key, job.counts, job.points, job.gravity, job.friction, cand.layout_key)
    warm = WARM_START if warm is None else warm
    try:
        design = design_of(job, cand)
        with _LOCK:
            initial = _STATES.get(key) if warm else None
        try:
            out = simulate_outcome(job, design, initial=initial)
        except EggError:
            if initial is None:
                raise
            initial, out = None, simulate_outcome(job, design)
        if initial is not None and not out.converged:  # a warm start never costs convergence
            initial, out = None, simulate_outcome(job, design)
        sim = sim_document(out)
    except EggError as exc:
        return Evaluation(cand, math.inf, math.inf, math.inf, False, math.nan, (), time.perf_counter() - t0,
                          " ".join(str(exc).split()))
    if sim.converged:
        with _LOCK:
            _STATES[key] = out.result
            _STATES.move_to_end(key)
            while len(_STATES) > LAYOUT_CACHE:
                _STATES.popitem(last=False)
    d = sim.deviation
    return Evaluation(cand, d.nrmse, d.mean, d.max, sim.converged, float(design.alpha),
                      tuple(s.connection for s in design.supports), time.perf_counter() - t0,
                      warm=initial is not None, breaks=bool(sim.breaking))


class Runner:
    """Evaluates batches of candidates: serially (``workers=1``), in a process pool of
    ``workers`` processes (default: all cores), or on a Dask ``client``; remembers every
    candidate it evaluated."""

    def __init__(self, job: Job, workers: int | None = None, client=None, progress=None):
        self.job, self.client, self.progress = job, client, progress
        self.workers = workers or os.cpu_count() or 1
        self.pool = self.scattered = None
        self.seen: dict[Candidate, Evaluation] = {}
        self.count = 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop_pool()

    def stop_pool(self) -> None:
        """Shut the process pool down without waiting for the candidates still running: their
        worker processes are ended (a candidate whose simulation runs long would otherwise hold
        the command past its budget). The next batch starts a new pool."""
        if self.pool is None:
            return
        # the pool's worker processes (concurrent.futures keeps them by pid; Python 3.14 has terminate_workers),
        # ended first, so that the shutdown that waits for the pool's own thread to join them is quick
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=2)
            if proc.is_alive():  # SIGTERM not taken in time: SIGKILL
                proc.kill()
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool = None

    def map(self, candidates, step: str, deadline: float | None = None, hard: float | None = None,
            enough=None) -> list[Evaluation]:
        """The evaluations of ``candidates`` in order (each new one run once). After
        ``deadline`` (time.monotonic) no new candidate is started; those still running are
        waited for until ``hard`` (None: ``deadline``), then their workers are ended; those not
        evaluated are left out of the list. ``enough``: a test of an evaluation; once one passes
        it, no new candidate of the batch starts (an opportunistic poll)."""
        todo = [c for c in dict.fromkeys(candidates) if c not in self.seen]
        if deadline is not None and time.monotonic() > deadline:
            todo = []
        done = 0
        report(self.progress, f"optimize: {step}", 0, max(len(todo), 1))
        for cand, ev in self._run(todo, deadline, deadline if hard is None else max(hard, deadline), enough):
            self.seen[cand] = ev
            done += 1
            self.count += 1
            report(self.progress, f"optimize: {step}", done, len(todo))
        if done < len(todo):
            report(self.progress, f"optimize: {step}", len(todo), len(todo))
        return [self.seen[c] for c in candidates if c in self.seen]

    def _run(self, todo, deadline, hard, enough):
        if not todo:
            return

        def late() -> bool:
            return deadline is not None and time.monotonic() > deadline

        if self.client is not None:
            from .sim.cluster import as_completed

            if self.scattered is None:
                self.scattered = self.client.scatter(self.job, broadcast=True)
            futures = [self.client.submit(evaluate, self.scattered, c, pure=False) for c in todo]
            which = {f.key: c for f, c in zip(futures, todo)}
            for fut in as_completed(futures):
                ev = fut.result()
                yield which[fut.key], ev
                if late() or (enough is not None and enough(ev)):
                    self.client.cancel([f for f in futures if not f.done()])
                    return
            return
        if self.workers == 1 or len(todo) == 1:
            for c in todo:
                if late():
                    return
                ev = evaluate(self.job, c)
                yield c, ev
                if enough is not None and enough(ev):
                    return
            return
        if self.pool is None:
            patch_of(self.job)  # computed here once: the forked workers inherit it
            self.pool = ProcessPoolExecutor(max_workers=self.workers)
        from concurrent.futures import TimeoutError as FuturesTimeout
        from concurrent.futures import as_completed as pool_completed

        futures = {self.pool.submit(evaluate, self.job, c): c for c in todo}
        timeout = None if hard is None else max(0.0, hard - time.monotonic())
        try:
            for fut in pool_completed(futures, timeout=timeout):
                if fut.cancelled():
                    continue
                ev = fut.result()
                yield futures[fut], ev
                if late() or (enough is not None and enough(ev)):
                    for other in futures:
                        other.cancel()  # those not started yet; the running ones are still collected
        except FuturesTimeout:
            pass
        if any(not f.done() for f in futures):  # the hard deadline passed with candidates still running
            self.stop_pool()
