"""Presets from ``fab/data/*.toml`` as frozen dataclasses (the vpype PlotterConfig pattern).

All lengths in millimetres, masses in grams. Laser speeds, powers and passes are not here: they
live in the one process table, machines/data/processes.toml (ids in ``process``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from egg.errors import EggValueError


@lru_cache(maxsize=None)
def _load(name: str) -> dict:
    return tomllib.loads(resources.files("fab").joinpath(f"data/{name}.toml").read_text())


def _pick(table: str, key: str) -> dict:
    data = _load(table)
    if key not in data:
        raise EggValueError(f"unknown {table} preset {key!r}; choose one of {', '.join(sorted(data))}")
    return data[key]


@dataclass(frozen=True)
class PanelPreset:
    """A stock panel: ``length_mm`` along the face grain, ``width_mm`` across it."""

    id: str
    name: str
    material: str
    thickness_mm: float
    length_mm: float
    width_mm: float
    grain: str
    process: str
    saw_kerf_mm: float


@dataclass(frozen=True)
class Hardware:
    """Screw, brass shell, washers and nut of one connection (mm, g)."""

    id: str
    screw: str
    screw_d_mm: float
    shell_od_mm: float
    hole_mm: float
    washer_t_mm: float
    washer_od_mm: float
    nut_h_mm: float
    screw_lengths_mm: tuple
    screw_g: float
    washer_g: float
    nut_g: float
    shell_g_per_mm: float


@dataclass(frozen=True)
class Foil:
    id: str
    name: str
    thickness_mm: float
    sheet_length_mm: float
    sheet_width_mm: float
    process: str
    margin_mm: float
    spacing_mm: float


@dataclass(frozen=True)
class Concrete:
    density_kg_m3: float
    min_height_mm: float
    footprint_min_mm: float
    footprint_per_width: float
    anchor_d_mm: float
    anchor_depth_mm: float
    mould_wall_mm: float
    mould_floor_mm: float
    formwork_t_mm: float
    max_tilt_deg: float
    steep_tilt_deg: float = 45.0
    printer_max_mm: float = 250.0


def panel(preset_id: str) -> PanelPreset:
    return PanelPreset(id=preset_id, **_pick("panels", preset_id))


def panels() -> dict[str, PanelPreset]:
    return {k: panel(k) for k in _load("panels")}


def hardware(preset_id: str) -> Hardware:
    d = dict(_pick("hardware", preset_id))
    d["screw_lengths_mm"] = tuple(float(v) for v in d["screw_lengths_mm"])
    return Hardware(id=preset_id, **d)


def hardware_for_width(width_mm: float) -> Hardware:
    """The largest hardware preset whose hole is at most a third of the lamella width."""
    fits = [hardware(k) for k in _load("hardware")]
    fits = [h for h in fits if h.hole_mm <= width_mm / 3]
    if not fits:
        raise EggValueError(
            f"lamella width {width_mm:.1f} mm is too narrow for any screw preset (smallest hole "
            f"{min(hardware(k).hole_mm for k in _load('hardware')):.1f} mm needs three times that); widen the lamella"
        )
    return max(fits, key=lambda h: h.hole_mm)


def foil(preset_id: str = "ptfe-foil-0.1mm") -> Foil:
    return Foil(id=preset_id, **_pick("foil", preset_id))


def concrete() -> Concrete:
    return Concrete(**_load("supports")["concrete"])
