"""The materials table: stiffness, density and strength of lamella materials.

Data lives in ``data/materials.toml`` (data files, not Python tables). Units are SI: E and G
in Pa, density in kg/m^3, strength in Pa. The specific modulus lambda = E / rho (m^2/s^2) is
the figure of merit for scaling (SCF 2020, Section 5).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from .errors import EggValueError


@dataclass(frozen=True)
class Material:
    """A lamella material. ``E``, ``G``, ``bending_strength`` in Pa; ``density`` in kg/m^3."""

    id: str
    name: str
    E: float
    G: float
    density: float
    bending_strength: float
    grain: str
    source: str

    @property
    def specific_modulus(self) -> float:
        """lambda = E / rho in m^2/s^2 (SCF 2020, Table 2 gives it in 1e6 m^2/s^2)."""
        return self.E / self.density


@lru_cache(maxsize=1)
def table() -> dict[str, Material]:
    """All materials of the table, by id."""
    text = resources.files("egg").joinpath("data/materials.toml").read_text()
    return {key: Material(id=key, **value) for key, value in tomllib.loads(text).items()}


def get(material_id: str) -> Material:
    """The material called ``material_id``; a clear error lists the known ids otherwise."""
    materials = table()
    if material_id not in materials:
        raise EggValueError(
            f"unknown material {material_id!r}; choose one of {', '.join(sorted(materials))}"
        )
    return materials[material_id]


def stock_thicknesses(material_id: str) -> tuple[float, ...]:
    """The lamella thicknesses (m) one can buy in ``material_id``: those of the sheet stocks
    (panel presets, fab/data/panels.toml, the one table of stocks that `egg fab` nests on) of
    that material, thinnest first; () when none is listed."""
    from fab.presets import panels

    return tuple(sorted({round(p.thickness_mm / 1000.0, 6) for p in panels().values() if p.material == material_id}))
