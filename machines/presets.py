"""The process table and the machine profiles: frozen dataclasses loaded from TOML data files.

This is vpype's ``PlotterConfig`` pattern: the numbers live in ``machines/data/processes.toml`` (the
ONE process table: material -> cut, engrave, mark -> speed, power, passes, air, focus) and
``machines/data/machines.toml``; a user may pass their own TOML file with the same layout. The
G-code writer, the Trotec job colours and the time estimate (:mod:`machines.timing`, which fab
calls) all read it here. Units are in the names (``speed_mm_min``, ``bed_mm``); power is in percent
of the machine's maximum.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

from egg.errors import EggFileError, EggValueError

PROCESSES = ("cut", "engrave", "mark")


@dataclass(frozen=True)
class Process:
    """Laser parameters of one process on one material: power in % of full power, speed mm/min,
    passes, pulse frequency Hz (CO2), ``air`` the air assist on or off, ``focus_mm`` how far below
    the material's top surface the beam is focused (mm; 0 = on the surface)."""

    power_pct: float
    speed_mm_min: float
    passes: int = 1
    frequency_hz: float = 1000.0
    air: bool = True
    focus_mm: float = 0.0

    def s_value(self, s_max: float) -> float:
        """GRBL spindle word S for this power on a controller whose full power is ``s_max`` ($30)."""
        return self.power_pct / 100.0 * s_max


@dataclass(frozen=True)
class MaterialPreset:
    """A material with its processes (``cut``, ``engrave``, ``mark``, ...)."""

    id: str
    name: str
    thickness_mm: float
    processes: dict = field(default_factory=dict)
    warning: str = ""

    def process(self, name: str) -> Process:
        if name not in self.processes:
            raise EggValueError(
                f"material {self.id!r} has no {name!r} process; it has {', '.join(sorted(self.processes))}: "
                f"add [{self.id}.{name}] to the process table"
            )
        return self.processes[name]


@dataclass(frozen=True)
class MachineProfile:
    """A laser: bed size (mm), S range, kinematics for time estimates, serial defaults, park point."""

    id: str
    name: str
    kind: str
    bed_mm: tuple
    s_max: float
    max_feed_mm_min: float
    accel_mm_s2: float
    junction_deviation_mm: float = 0.01
    rx_buffer: int = 128
    planner_blocks: int = 15
    baud: int = 115200
    park_mm: tuple = (0.0, 0.0)

    def grbl_settings(self) -> dict:
        """The GRBL settings a controller of this profile has: rates $110/$111 (mm/min), accelerations
        $120/$121 (mm/s^2), junction deviation $11 (mm), full power $30, laser mode $32, travel $130/$131 (mm)."""
        return {110: self.max_feed_mm_min, 111: self.max_feed_mm_min, 120: self.accel_mm_s2, 121: self.accel_mm_s2,
                11: self.junction_deviation_mm, 30: self.s_max, 32: 1, 130: self.bed_mm[0], 131: self.bed_mm[1]}


def _read_toml(path: Path | None, default: str) -> dict:
    if path is None:
        return tomllib.loads(resources.files("machines").joinpath("data", default).read_text())
    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such preset file; check the path")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise EggFileError(f"{path}: not valid TOML ({exc}); fix the file") from None


def _load_materials(path: Path | None) -> dict[str, MaterialPreset]:
    out = {}
    for key, value in _read_toml(path, "processes.toml").items():
        value = dict(value)
        procs = {}
        for name in list(value):
            if isinstance(value[name], dict):
                try:
                    procs[name] = Process(**value.pop(name))
                except TypeError as exc:
                    raise EggValueError(f"process table [{key}.{name}]: {exc}; use power_pct, speed_mm_min, passes, "
                                        "frequency_hz, air, focus_mm") from None
        for name, proc in procs.items():
            if not (0.0 <= proc.power_pct <= 100.0) or proc.speed_mm_min <= 0 or proc.passes < 1 \
                    or not isinstance(proc.air, bool) or not (0.0 <= proc.focus_mm <= 50.0):
                raise EggValueError(f"process [{key}.{name}] out of range: power_pct must be 0..100, speed_mm_min > 0, "
                                    "passes >= 1, air true or false, focus_mm 0..50")
        out[key] = MaterialPreset(id=key, name=value.get("name", key), thickness_mm=float(value.get("thickness_mm", 0.0)),
                                  processes=procs, warning=value.get("warning", ""))
    return out


def _load_machines(path: Path | None) -> dict[str, MachineProfile]:
    out = {}
    for key, value in _read_toml(path, "machines.toml").items():
        value = dict(value)
        value["bed_mm"] = tuple(float(v) for v in value.get("bed_mm", (0, 0)))
        value["park_mm"] = tuple(float(v) for v in value.get("park_mm", (0, 0)))
        try:
            out[key] = MachineProfile(id=key, **value)
        except TypeError as exc:
            raise EggValueError(f"machine profile [{key}]: {exc}; see machines/data/machines.toml for the fields") from None
    return out


@lru_cache(maxsize=8)
def materials(path: str | None = None) -> dict[str, MaterialPreset]:
    """All material presets, by id (the built-in table, or the TOML file at ``path``)."""
    return _load_materials(Path(path) if path else None)


@lru_cache(maxsize=8)
def machines(path: str | None = None) -> dict[str, MachineProfile]:
    """All machine profiles, by id (the built-in table, or the TOML file at ``path``)."""
    return _load_machines(Path(path) if path else None)


def material(material_id: str, path: str | None = None) -> MaterialPreset:
    """The preset called ``material_id``; a clear error lists the known ids otherwise."""
    table = materials(path)
    if material_id not in table:
        raise EggValueError(f"unknown material preset {material_id!r}; choose one of {', '.join(sorted(table))} "
                            "or add it to the process table")
    return table[material_id]


def machine(machine_id: str, path: str | None = None) -> MachineProfile:
    """The machine profile called ``machine_id``; a clear error lists the known ids otherwise."""
    table = machines(path)
    if machine_id not in table:
        raise EggValueError(f"unknown machine profile {machine_id!r}; choose one of {', '.join(sorted(table))}")
    return table[machine_id]


def machine_for_bed(bed_mm: tuple, kind: str = "grbl", path: str | None = None) -> MachineProfile:
    """The smallest profile of ``kind`` whose bed holds ``bed_mm`` (width, depth); for ``--machine auto``."""
    fits = [m for m in machines(path).values() if m.kind == kind and m.bed_mm[0] >= bed_mm[0] - 1e-6
            and m.bed_mm[1] >= bed_mm[1] - 1e-6]
    if not fits:
        raise EggValueError(f"no {kind} machine profile has a bed of at least {bed_mm[0]:g} x {bed_mm[1]:g} mm; "
                            "add one to machines.toml or pass --machine")
    return min(fits, key=lambda m: m.bed_mm[0] * m.bed_mm[1])
