"""The scaling study (SCF 2020, Section 5, Figures 7 and 9): NRMSE over the scale factor f,
with and without gravity, per material; the collapse point; the specific modulus E / rho.

Every (material, f, gravity) case is an independent simulation. They run in parallel on all
cores (concurrent.futures.ProcessPoolExecutor) or, given a scheduler address, on a Dask
distributed cluster (``distributed.Client``), where the design and its surface are scattered
once to all workers.

Collapse: the first factor at which the gravity run converges to a collapsed state: its NRMSE
exceeds ``collapse_ratio`` times the NRMSE without gravity (the jump of the paper's Figure 7)
or a support point left its support by more than a lamella thickness. A run that does not
converge is not a collapse: it is listed apart (``unconverged``), as a failure of the solver.
:func:`run_scale` is ``egg scale`` as a library call; it returns an ``egg.scaling/1``
document (:mod:`egg.contracts.scaling`).
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..contracts.design import Design
from ..contracts.scaling import Case, MaterialSummary, Scaling
from ..errors import EggValueError
from ..progress import report
from .limits import MAX_CASES
from .model import check_scale, check_settings

#: the paper's three materials (SCF 2020, Table 2)
PAPER_MATERIALS = ("limewood", "birch-plywood", "poplar-plywood")


def parse_factors(text: str) -> list[float]:
    """``"1..6"`` -> 1, 2, ..., 6; ``"1..3:0.5"`` -> 1, 1.5, ..., 3; ``"1,2,5"`` -> as listed."""
    text = str(text).strip()
    try:
        if ".." in text:
            rng, _, step = text.partition(":")
            lo, hi = (float(v) for v in rng.split(".."))
            st = float(step) if step else 1.0
            if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(st)) or st <= 0 or hi < lo:
                raise ValueError
            count = (hi - lo) / st
            vals = [] if count > MAX_CASES else list(np.arange(lo, hi + 1e-9 * max(1, hi), st))
        else:
            vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise EggValueError(f"cannot read factors {text!r}; write e.g. 1..6, 1..3:0.5 or 1,2,5") from None
    if len(vals) > MAX_CASES or (".." in text and not vals):
        raise EggValueError(f"factors {text!r} give more than {MAX_CASES} factors; use a larger step")
    check_factors(vals, text)
    return [float(v) for v in vals]


def check_factors(factors, text=None) -> None:
    """Refuse factors that are not positive, finite and at most :data:`egg.sim.limits.MAX_SCALE`."""
    shown = text if text is not None else ",".join(f"{f:g}" for f in factors)
    if not len(factors):
        raise EggValueError("no scale factors given; write e.g. --factors 1..6")
    for f in factors:
        try:
            check_scale(f, example="--factors 1..6")
        except EggValueError as exc:
            raise EggValueError(f"--factors {shown!r}: {exc}") from None


def run_case(design: Design, material: str, scale: float, gravity: bool, friction="paper",
             points: int = 50, max_iter: int = 300, surface=None) -> Case:
    """One simulation of the study; returns its row (plain data, picklable). A case that fails
    with an error is a row too (not converged, NaN figures, the error as status)."""
    from .document import sim_document
    from .simulate import simulate
    from .solver import SolverOptions

    t0 = time.perf_counter()
    try:
        out = simulate(design, scale=scale, gravity=gravity, material=material, friction=friction,
                       points=points, options=SolverOptions(max_iter=max_iter), surface=surface)
        sim = sim_document(out)
        return Case(material, float(scale), bool(gravity), sim.converged, sim.iterations, sim.deviation.nrmse,
                    sim.deviation.mean, sim.deviation.max, sim.peak_stress, len(sim.breaking), sim.status,
                    time.perf_counter() - t0, sim.support_gap, bool(sim.support_gap > sim.settings.thickness))
    except Exception as exc:  # noqa: BLE001 - a failed case is a row of the table, not the end of the study
        return Case(material, float(scale), bool(gravity), False, 0, math.nan, math.nan, math.nan, math.nan, 0,
                    f"failed: {type(exc).__name__}: {exc}", time.perf_counter() - t0)


_JOB = None


def _init_worker(design, surface):
    global _JOB
    _JOB = (design, surface)


def _run_in_worker(args):
    material, scale, gravity, friction, points, max_iter = args
    return run_case(_JOB[0], material, scale, gravity, friction, points, max_iter, surface=_JOB[1])


def _run_scattered(job, material, scale, gravity, friction, points, max_iter):
    return run_case(job[0], material, scale, gravity, friction, points, max_iter, surface=job[1])


def cases(materials, factors, gravity_modes=(False, True)):
    return [(m, float(f), bool(g)) for m in materials for f in factors for g in gravity_modes]


def check_study(design: Design, factors, materials, gravity_modes=(False, True), friction="paper",
                points: int = 50, workers: int | None = None):
    """Everything that can be wrong with a study, checked before any work: factors, material
    ids, the number of cases, workers, and the design itself (its model is built once). Returns
    the design's surface (vertices, faces), read once to be shipped to every worker."""
    from .. import materials as mat_table
    from .model import design_surface, from_design

    check_factors(list(factors))
    for m in materials:
        mat_table.get(m)  # a clear error for an unknown id before any work starts
    n = len(cases(materials, factors, gravity_modes))
    if n > MAX_CASES:
        raise EggValueError(f"{n} simulations is above the limit of {MAX_CASES}; study fewer factors or materials")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise EggValueError(f"workers {workers!r} must be a positive whole number; use e.g. --workers 4")
    surface = design_surface(design)
    from_design(design, points=points, friction=friction, surface=surface)  # a broken design fails here
    return surface


def run_study(design: Design, factors, materials, gravity_modes=(False, True), friction="paper",
              points: int = 50, workers: int | None = None, scheduler: str | None = None,
              client=None, progress=None, max_iter: int = 300, connect_timeout: float = 10.0,
              allow_insecure_scheduler: bool = False, surface=None) -> list[Case]:
    """Run every case; returns the rows in case order.

    ``scheduler``: address of a Dask scheduler (``tls://host:8786``, or ``tcp://`` on this
    machine; elsewhere only with ``allow_insecure_scheduler``, see :func:`egg.sim.cluster.connect`);
    ``client``: an existing ``distributed.Client`` (tests pass one on a LocalCluster). Otherwise
    a process pool with ``workers`` processes (default: all cores). ``surface``: what
    :func:`check_study` returned, if it was called (else it is called here).
    """
    if surface is None:
        surface = check_study(design, factors, materials, gravity_modes, friction, points, workers)
    todo = cases(materials, factors, gravity_modes)
    extra = (friction, points, max_iter)
    rows: list = [None] * len(todo)
    if client is not None or scheduler:
        from .cluster import as_completed, connect

        own = client is None
        if own:
            client = connect(scheduler, connect_timeout, allow_insecure_scheduler)
        try:
            job = client.scatter((design, surface), broadcast=True)
            futs = [client.submit(_run_scattered, job, *c, *extra, pure=False) for c in todo]
            index = {f.key: i for i, f in enumerate(futs)}
            for k, fut in enumerate(as_completed(futs), 1):
                rows[index[fut.key]] = fut.result()
                report(progress, "scale: simulations (dask)", k, len(todo))
        finally:
            if own:
                client.close()
        return rows
    n = workers or os.cpu_count() or 1
    if n == 1:
        for k, c in enumerate(todo):
            rows[k] = run_case(design, *c, *extra, surface=surface)
            report(progress, "scale: simulations", k + 1, len(todo))
        return rows
    with ProcessPoolExecutor(max_workers=min(n, len(todo)), initializer=_init_worker,
                             initargs=(design, surface)) as pool:
        futs = {pool.submit(_run_in_worker, (*c, *extra)): i for i, c in enumerate(todo)}
        from concurrent.futures import as_completed as pool_completed

        for k, fut in enumerate(pool_completed(futs), 1):
            rows[futs[fut]] = fut.result()
            report(progress, "scale: simulations", k, len(todo))
    return rows


def summarise(rows: list[Case], collapse_ratio: float = 3.0, compare_at: float | None = None,
              design=None) -> Scaling:
    """The study's document: per material NRMSE curves and collapse factor; materials ranked at
    ``compare_at`` (default 5 if studied, else the largest factor) by how much self-weight
    changes the deviation, |NRMSE with gravity / NRMSE without - 1|
    (:meth:`MaterialSummary.gravity_change`; the collapse criterion's measure), smallest first:
    what the specific modulus E / rho governs (SCF 2020, Section 5). Not by the NRMSE with
    gravity alone: it also carries the material's shape without gravity, which depends on G / E
    (birch plywood across the grain twists 3 times stiffer relative to its bending than
    limewood) and can outweigh the self-weight at f = 5; and not by the signed change: on a
    grid that springs up without gravity (the archway) self-weight first pulls it nearer the
    design, the more the softer the material."""
    from .. import materials as mat_table

    mats = list(dict.fromkeys(r.material for r in rows))
    factors = sorted({r.scale for r in rows})
    compare_at = compare_at if compare_at is not None else (5.0 if 5.0 in factors else factors[-1])
    summaries, changes = [], {}
    for m in mats:
        mt = mat_table.get(m)
        curve: dict[float, dict[str, Case]] = {}
        for r in rows:
            if r.material == m:
                curve.setdefault(r.scale, {})["gravity" if r.gravity else "no_gravity"] = r
        collapse, unconverged = None, []
        for f in factors:
            g, ng = curve.get(f, {}).get("gravity"), curve.get(f, {}).get("no_gravity")
            if g is None:
                continue
            if not g.converged:
                unconverged.append(f)
                continue
            ref = ng.nrmse if ng and ng.converged else None
            if collapse is None and (g.lost_support or (ref and g.nrmse > collapse_ratio * ref)):
                collapse = f
        at = curve.get(compare_at, {}).get("gravity")
        at_ng = curve.get(compare_at, {}).get("no_gravity")
        if at is not None and at_ng is not None and at.converged and at_ng.converged:
            changes[m] = abs(at.nrmse / at_ng.nrmse - 1.0) if at_ng.nrmse > 0 else math.nan
        summaries.append(MaterialSummary(
            m, mt.E, mt.density, mt.specific_modulus, mt.bending_strength, collapse,
            {f: c["gravity"].nrmse for f, c in sorted(curve.items()) if "gravity" in c},
            {f: c["no_gravity"].nrmse for f, c in sorted(curve.items()) if "no_gravity" in c},
            at.nrmse if at is not None and at.converged and math.isfinite(at.nrmse) else None, tuple(unconverged)))
    ranking = tuple(sorted((m for m, c in changes.items() if math.isfinite(c)), key=changes.get))
    return Scaling(design, tuple(factors), tuple(rows), tuple(summaries), collapse_ratio, compare_at, ranking)


def run_scale(design: str | Path | Design, *, factors=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), materials=PAPER_MATERIALS,
              friction: str | float = "paper", points: int = 50, max_iter: int = 300,
              compare_at: float | None = None, workers: int | None = None, scheduler: str | None = None,
              scheduler_timeout: float = 10.0, allow_insecure_scheduler: bool = False, client=None,
              out: str | Path | None = None, force: bool = False, progress=None) -> Scaling:
    """``egg scale``: simulate ``design`` at every scale factor in ``factors`` (0 < f <= 100),
    with and without gravity, for every material id in ``materials``, in parallel.

    ``design``: design.json or a :class:`~egg.contracts.design.Design`; ``friction``, ``points``,
    ``max_iter`` as in :func:`egg.sim.run_simulate`; ``compare_at``: the factor at which the
    materials are ranked (default 5); ``workers``: processes (default all cores);
    ``scheduler``: a Dask scheduler address instead (``scheduler_timeout`` seconds to connect;
    see :func:`egg.sim.cluster.connect` for ``allow_insecure_scheduler``). ``out``: a folder for
    scaling.json, scaling.csv, nrmse_vs_scale.png and materials.png (None: nothing written),
    owned through :class:`egg.outputs.OutputFolder` (``force`` writes beside files it did not
    write). Returns the :class:`~egg.contracts.scaling.Scaling` document; ``failed`` lists the
    cases that did not converge. Bad input raises a one-line error before any work.
    """
    from contextlib import nullcontext

    from ..outputs import OutputFolder
    from .simulate import as_design, inputs_of

    factors = [float(f) for f in factors]
    check_factors(factors)
    materials = [str(m).strip() for m in materials if str(m).strip()]
    if not materials:
        raise EggValueError("no materials given; name at least one material id, e.g. --materials limewood")
    if compare_at is not None and (not math.isfinite(compare_at) or compare_at <= 0):
        raise EggValueError(f"compare_at {compare_at} must be a positive factor; use e.g. --compare-at 5")
    check_settings(points=points, friction=friction, max_iter=max_iter)
    d = as_design(design)
    surface = check_study(d, factors, materials, friction=friction, points=points, workers=workers)
    own = scheduler is not None and client is None
    if own:  # connected before anything is written: a bad address leaves no trace
        from .cluster import connect

        client = connect(scheduler, scheduler_timeout, allow_insecure_scheduler)
    try:
        folder = (OutputFolder(out, command="egg scale", inputs=inputs_of(d), force=force)
                  if out is not None else nullcontext())
        with folder:
            rows = run_study(d, factors, materials, friction=friction, points=points, workers=workers,
                             client=client, progress=progress, max_iter=max_iter, surface=surface)
            study = summarise(rows, compare_at=compare_at, design=d.source)
            if out is not None:
                from ..contracts.scaling import write
                from .pictures import scaling_pictures

                pics = scaling_pictures(study, folder.path)
                study = study.with_pictures({k: Path(v).name for k, v in pics.items()})
                folder.write("scaling.csv", study.csv())
                write(folder.path("scaling.json"), study)
    finally:
        if own:
            client.close()
    return study
