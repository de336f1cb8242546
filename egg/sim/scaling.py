"""The scaling study (SCF 2020, Section 5, Figures 7 and 9): NRMSE over the scale factor f,
with and without gravity, per material; the collapse point; the specific modulus E / rho.

Every (material, f, gravity) case is an independent simulation. They run in parallel on all
cores (concurrent.futures.ProcessPoolExecutor) or, given a scheduler address, on a Dask
distributed cluster (``distributed.Client``), where the design is scattered once to all
workers.

Collapse: the first factor at which the gravity run fails to converge or its NRMSE exceeds
``collapse_ratio`` times the NRMSE without gravity (the jump of the paper's Figure 7).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..errors import EggValueError
from ..progress import report


def parse_factors(text: str) -> list[float]:
    """``"1..6"`` -> 1, 2, ..., 6; ``"1..3:0.5"`` -> 1, 1.5, ..., 3; ``"1,2,5"`` -> as listed."""
    text = str(text).strip()
    try:
        if ".." in text:
            rng, _, step = text.partition(":")
            lo, hi = (float(v) for v in rng.split(".."))
            st = float(step) if step else 1.0
            if st <= 0 or hi < lo:
                raise ValueError
            vals = list(np.arange(lo, hi + 1e-9 * max(1, hi), st))
        else:
            vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise EggValueError(f"cannot read factors {text!r}; write e.g. 1..6, 1..3:0.5 or 1,2,5") from None
    if not vals or min(vals) <= 0:
        raise EggValueError(f"scale factors must be positive, got {text!r}")
    return [float(v) for v in vals]


def run_case(design: dict, material: str, scale: float, gravity: bool, friction="paper",
             points: int = 50, max_iter: int = 300) -> dict:
    """One simulation of the study; returns its row (plain data, picklable)."""
    from .simulate import sim_document, simulate
    from .solver import SolverOptions

    t0 = time.perf_counter()
    try:
        out = simulate(design, scale=scale, gravity=gravity, material=material, friction=friction,
                       points=points, options=SolverOptions(max_iter=max_iter))
        doc = sim_document(out)
        return {"material": material, "scale": scale, "gravity": gravity,
                "converged": doc["converged"], "iterations": doc["iterations"],
                "nrmse": doc["deviation"]["nrmse"], "mean": doc["deviation"]["mean"],
                "max": doc["deviation"]["max"],
                "sigma_max": max((s["sigma_max"] for s in doc["stress"]), default=0.0),
                "breaking": len(doc["breaking"]), "status": doc["status"],
                "seconds": time.perf_counter() - t0}
    except Exception as exc:  # a failed case is a row of the table, not the end of the study
        return {"material": material, "scale": scale, "gravity": gravity, "converged": False,
                "iterations": 0, "nrmse": float("nan"), "mean": float("nan"), "max": float("nan"),
                "sigma_max": float("nan"), "breaking": 0,
                "status": f"failed: {type(exc).__name__}: {exc}", "seconds": time.perf_counter() - t0}


_DESIGN = None


def _init_worker(design):
    global _DESIGN
    _DESIGN = design


def _run_in_worker(args):
    return run_case(_DESIGN, *args)


def cases(materials, factors, gravity_modes=(False, True)):
    return [(m, float(f), bool(g)) for m in materials for f in factors for g in gravity_modes]


def run_study(design: dict, factors, materials, gravity_modes=(False, True), friction="paper",
              points: int = 50, workers: int | None = None, scheduler: str | None = None,
              client=None, progress=None, max_iter: int = 300,
              connect_timeout: float = 10.0) -> list[dict]:
    """Run every case; returns the rows in case order.

    ``scheduler``: address of a Dask scheduler (``tcp://host:8786``); ``client``: an existing
    ``distributed.Client`` (tests pass one on a LocalCluster). Otherwise a process pool with
    ``workers`` processes (default: all cores).
    """
    from .. import materials as mat_table

    for m in materials:
        mat_table.get(m)  # a clear error for an unknown id before any work starts
    from .model import from_design

    from_design(design, points=points)  # a clear error for a broken design, before any work
    todo = cases(materials, factors, gravity_modes)
    extra = (friction, points, max_iter)
    rows: list = [None] * len(todo)
    if client is not None or scheduler:
        own = client is None
        if own:
            try:
                from distributed import Client
            except ImportError:
                raise EggValueError("--scheduler needs dask's distributed package; pip install distributed") from None
            try:
                client = Client(scheduler, timeout=f"{connect_timeout}s")
            except OSError as exc:
                raise EggValueError(f"cannot reach the Dask scheduler at {scheduler} ({exc}); check the address") from None
        try:
            from distributed import as_completed

            dfut = client.scatter(design, broadcast=True)
            futs = [client.submit(run_case, dfut, *c, *extra, pure=False) for c in todo]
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
            rows[k] = run_case(design, *c, *extra)
            report(progress, "scale: simulations", k + 1, len(todo))
        return rows
    with ProcessPoolExecutor(max_workers=n, initializer=_init_worker, initargs=(design,)) as pool:
        futs = {pool.submit(_run_in_worker, (*c, *extra)): i for i, c in enumerate(todo)}
        from concurrent.futures import as_completed

        for k, fut in enumerate(as_completed(futs), 1):
            rows[futs[fut]] = fut.result()
            report(progress, "scale: simulations", k, len(todo))
    return rows


def summarise(rows: list[dict], collapse_ratio: float = 3.0, compare_at: float | None = None) -> dict:
    """Per material: NRMSE curves, collapse factor; materials compared at one factor."""
    from .. import materials as mat_table

    out = {"materials": {}, "collapse_ratio": collapse_ratio}
    mats = sorted({r["material"] for r in rows}, key=[r["material"] for r in rows].index)
    factors = sorted({r["scale"] for r in rows})
    compare_at = compare_at if compare_at is not None else (5.0 if 5.0 in factors else factors[-1])
    for m in mats:
        mt = mat_table.get(m)
        curve = {}
        for r in rows:
            if r["material"] == m:
                curve.setdefault(r["scale"], {})["gravity" if r["gravity"] else "no_gravity"] = r
        collapse = None
        for f in factors:
            g, ng = curve.get(f, {}).get("gravity"), curve.get(f, {}).get("no_gravity")
            if g is None:
                continue
            ref = ng["nrmse"] if ng and ng["converged"] else None
            if not g["converged"] or (ref and g["nrmse"] > collapse_ratio * ref):
                collapse = f
                break
        at = curve.get(compare_at, {}).get("gravity")
        out["materials"][m] = {
            "E": mt.E, "density": mt.density, "specific_modulus": mt.specific_modulus,
            "bending_strength": mt.bending_strength, "collapse_factor": collapse,
            "nrmse_gravity": {str(f): curve[f]["gravity"]["nrmse"] for f in factors if "gravity" in curve.get(f, {})},
            "nrmse_no_gravity": {str(f): curve[f]["no_gravity"]["nrmse"] for f in factors if "no_gravity" in curve.get(f, {})},
            f"nrmse_at_{compare_at:g}": at["nrmse"] if at else None,
        }
    ranked = sorted((v[f"nrmse_at_{compare_at:g}"], m) for m, v in out["materials"].items()
                    if v[f"nrmse_at_{compare_at:g}"] is not None and np.isfinite(v[f"nrmse_at_{compare_at:g}"]))
    out["compare_at"] = compare_at
    out["ranking_at_compare"] = [m for _, m in ranked]
    return out
