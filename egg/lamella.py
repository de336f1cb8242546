"""Lamella sizing: width about 2% of the patch size, thickness below width / 5 (SCF 2020,
Section 3.4). Defaults follow the desktop model's 10:1 section (1 mm x 10 mm limewood)."""

from __future__ import annotations

from dataclasses import dataclass

from . import materials
from .errors import EggValueError


@dataclass(frozen=True)
class Lamella:
    """Cross-section ``width`` x ``thickness`` (m) and the material id."""

    width: float
    thickness: float
    material: str

    def warnings(self) -> list[str]:
        if self.thickness > self.width / 5:
            return [f"lamella thickness {1000 * self.thickness:.1f} mm exceeds width/5 = {200 * self.width:.1f} mm: "
                    "it will resist twisting and the grid may not deploy; use a thinner section"]
        return []


def size(patch_size: float, width: float | None = None, thickness: float | None = None,
         material: str = "limewood") -> Lamella:
    """Default section for a patch of size ``patch_size`` (m, its largest extent)."""
    materials.get(material)  # validates the id
    width = round(0.02 * patch_size, 3) if width is None else width
    thickness = round(width / 10, 4) if thickness is None else thickness
    if width <= 0 or thickness <= 0:
        raise EggValueError(f"lamella width and thickness must be positive, got {width} m x {thickness} m")
    return Lamella(float(width), float(thickness), material)
