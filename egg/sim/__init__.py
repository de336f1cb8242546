"""Physical simulation of elastic geodesic grids: discrete elastic rods with sliding notches.

TOG 2020 Section 5 and SCF 2020 Section 5. Build a structure by hand (:class:`Structure`) or
from a design.json (:func:`egg.sim.model.from_design`, :func:`egg.sim.simulate.simulate`) and
find its static equilibrium with :func:`solve`. Modules: frames, rods, connections, sliding,
anchors, gravity (energy terms), energy (their sum), solver (Newton), model (design.json),
simulate (continuation, sim.json), flat (deployment from the flat grid), deviation, stress,
scaling, pictures, synthetic (a hand-made cylinder design), cli.

The names below are imported lazily so that ``egg --help`` does not load scipy.
"""

_API = {
    "Section": "section", "Structure": "structure", "System": "structure",
    "solve": "solver", "Result": "solver", "SolverOptions": "solver",
}

__all__ = list(_API)


def __getattr__(name):
    if name in _API:
        import importlib

        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
