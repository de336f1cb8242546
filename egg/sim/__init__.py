"""Physical simulation of elastic geodesic grids: discrete elastic rods with sliding notches.

TOG 2020 Section 5 and SCF 2020 Section 5. Build a structure by hand (:class:`Structure`) and
find its static equilibrium with :func:`solve`, or simulate a design: :func:`run_simulate`
(``egg simulate``, returns an :class:`egg.contracts.sim.Sim`) and :func:`run_scale` (``egg scale``,
returns an :class:`egg.contracts.scaling.Scaling`). Modules: frames, rods, connections, sliding,
anchors, gravity (energy terms), energy (their sum), solver (Newton), linear (its sparse
Cholesky on a fixed Hessian pattern), model (a design as a
structure), simulate (continuation, :func:`run_simulate`), document (the sim.json of an outcome),
flat (deployment from the flat grid), deviation, stress, scaling (:func:`run_scale`), cluster
(Dask, optional), pictures, cli.

The names below are imported lazily so that ``egg --help`` does not load scipy.
"""

_API = {
    "Section": "section", "Structure": "structure", "System": "structure",
    "solve": "solver", "Result": "solver", "SolverOptions": "solver",
    "run_simulate": "simulate", "run_scale": "scaling", "demo_step": "simulate",
}

__all__ = list(_API)


def __getattr__(name):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
