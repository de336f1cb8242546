"""Designs for the fab tests and benchmark: real layouts (``egg layout`` on the examples) and the
exact cylinder grid of :func:`egg.contracts.design.cylinder_grid`, written as design.json.

The cylinder grid is made in 3 mm poplar plywood (the ``poplar-plywood-3mm`` stock) and the
pavilion at 1 mm limewood (``limewood-1mm``), so both have a matching stock.
"""

from __future__ import annotations

from pathlib import Path

from egg.contracts import design as contract


def cylinder(folder: Path, n_members: int = 4, width: float = 0.6, radius: float = 1.0, lamella_width: float = 0.03,
             thickness: float = 0.003, material: str = "poplar-plywood", notch_slack: float = 0.006) -> Path:
    """Write ``folder/design.json`` of an exact cylinder grid (metres) and return its path."""
    folder = Path(folder)
    d = contract.cylinder_grid(folder, n_members=n_members, width=width, radius=radius, lamella_width=lamella_width,
                               thickness=thickness, material=material, notch_slack=notch_slack)
    path = folder / "design.json"
    contract.write(path, d)
    return path


def cylinder_mm(folder: Path, **kw) -> contract.DesignMM:
    """The millimetre view of a cylinder grid, read back through the contract."""
    return contract.read(cylinder(folder, **kw)).mm()


def layout(folder: Path, example: str = "pavilion", members: tuple[int, int] | None = (8, 8),
           thickness: str = "1mm", extra: tuple[str, ...] = ()) -> Path:
    """``egg layout example:NAME`` into ``folder/design.json`` (limewood at ``thickness``)."""
    from egg.cli import main

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "design.json"
    argv = ["layout", f"example:{example}", "--out", str(path), "--thickness", thickness, *extra]
    if members:
        argv += ["--members", str(members[0]), str(members[1])]
    rc = main(argv)
    if rc != 0:
        raise RuntimeError(f"egg layout example:{example} failed ({rc})")
    return path
