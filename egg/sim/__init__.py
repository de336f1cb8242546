"""Physical simulation of elastic geodesic grids: discrete elastic rods with sliding notches.

TOG 2020 Section 5 and SCF 2020 Section 5. Build a structure by hand (:class:`Structure`) or
from a design.json (:func:`egg.sim.model.from_design`) and find its static equilibrium with
:func:`solve`. Modules: frames, rods, connections, sliding, anchors, gravity (energy terms),
energy (their sum), solver (Newton), model (design.json), deviation, stress, scaling, pictures.
"""

from .section import Section
from .solver import Result, SolverOptions, solve
from .structure import Structure, System

__all__ = ["Section", "Structure", "System", "solve", "Result", "SolverOptions"]
