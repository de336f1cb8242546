"""The lamella cross-section: a thin rectangle of width w and thickness h.

Stiffnesses (SI): EA (N), B1 = E w h^3/12 (easy bending, out of the lamella's plane, N m^2),
B2 = E h w^3/12 (bending in its plane), GJ with Saint-Venant's torsion constant of a thin
rectangle J = w h^3/3 (1 - 0.63 h/w) (Roark's Formulas for Stress and Strain, 8th ed.,
Table 10.7 case 4, leading terms), and the mass per length rho w h (kg/m).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import EggValueError


@dataclass(frozen=True)
class Section:
    """Width and thickness in metres, E and G in Pa, density in kg/m^3."""

    width: float
    thickness: float
    E: float
    G: float
    density: float
    bending_strength: float = float("inf")
    material: str = "custom"

    def __post_init__(self):
        for name in ("width", "thickness", "E", "G"):
            if not getattr(self, name) > 0:
                raise EggValueError(f"lamella {name} must be positive, got {getattr(self, name)}; fix the cross-section")
        if self.density < 0:
            raise EggValueError("density must not be negative; fix the material")

    @classmethod
    def from_material(cls, width: float, thickness: float, material_id: str) -> "Section":
        """A section of the material ``material_id`` from egg/data/materials.toml."""
        from .. import materials

        m = materials.get(material_id)
        return cls(width, thickness, m.E, m.G, m.density, m.bending_strength, m.id)

    def scaled(self, f: float) -> "Section":
        """The section scaled linearly by ``f`` (SCF 2020, Section 5: width and thickness x f)."""
        return replace(self, width=self.width * f, thickness=self.thickness * f)

    @property
    def area(self) -> float:
        return self.width * self.thickness

    @property
    def EA(self) -> float:
        return self.E * self.area

    @property
    def B1(self) -> float:
        """Easy-axis bending stiffness E w h^3 / 12 (N m^2)."""
        return self.E * self.width * self.thickness**3 / 12.0

    @property
    def B2(self) -> float:
        """Stiff-axis (in-plane) bending stiffness E h w^3 / 12 (N m^2)."""
        return self.E * self.thickness * self.width**3 / 12.0

    @property
    def J(self) -> float:
        """Torsion constant of a thin rectangle (m^4)."""
        a, b = max(self.width, self.thickness), min(self.width, self.thickness)
        return a * b**3 / 3.0 * (1.0 - 0.63 * b / a)

    @property
    def GJ(self) -> float:
        return self.G * self.J

    @property
    def mass_per_length(self) -> float:
        return self.density * self.area
