"""GRBL 1.1 laser-mode G-code from a segment vector job.

Rules (GRBL 1.1 laser mode, gnea/grbl wiki "Grbl v1.1 Laser Mode"):
- ``G21 G90`` (mm, absolute); ``M4`` dynamic power by default (power scales with speed, off when
  stopped), ``M3`` constant power on request;
- S only on motion lines: a line with only ``S`` forces a planner sync and stalls the job;
- ``G0`` travels carry ``S0``: the beam is off on every travel whatever the sender and the
  controller's laser mode (GRBL's ``$32=1`` turns it off on G0 by itself; a file that relied on
  that would fire along the travels on a controller without it); the first cut of every path
  sets F and S again; the header names the settings the file expects ($30, $32);
- air assist (the process table's ``air``) with ``M8`` on / ``M9`` off, switched only where it
  changes (a coolant change waits for the planner to empty, as a spindle change does);
- layers in the job's order, with engraving/marks first, then holes/inner features, then outlines,
  so parts stay in the panel while it is cut; within a layer a travel-minimising order
  (:mod:`machines.ordering`); ``passes`` whole-layer passes;
- a safe header (``M5`` before anything, beam off) and footer (``M5``, ``M9``, park with ``G0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from egg.contracts.vectorjob import VectorJob
from egg.errors import EggValueError

from . import ordering
from .presets import MachineProfile, MaterialPreset

_RANK = {"engrave": 0, "mark": 0}


def layer_rank(name: str, process: str) -> int:
    """Processing rank of a layer: engrave/marks 0, holes and inner cuts 1, outlines 2."""
    if process in _RANK:
        return 0
    upper = name.upper()
    if any(k in upper for k in ("HOLE", "INNER", "SLOT", "NOTCH")):
        return 1
    return 2


@dataclass(frozen=True)
class GcodeOptions:
    """``laser``: "M4" (dynamic, default) or "M3"; ``decimals`` of coordinates (mm)."""

    laser: str = "M4"
    decimals: int = 3
    optimise: bool = True


def _comment(text) -> str:
    """``text`` for a ``;`` comment: one line of printable characters (a name from a document must
    not end the comment and start a G-code line)."""
    return "".join(c if c.isprintable() else " " for c in " ".join(str(text).split()))


def _fmt(v: float, d: int) -> str:
    s = f"{v:.{d}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def generate(job: VectorJob, material: MaterialPreset, machine: MachineProfile,
             options: GcodeOptions = GcodeOptions()) -> str:
    """G-code text for ``job`` on ``machine`` with the processes of ``material``. Coordinates in mm."""
    if options.laser not in ("M3", "M4"):
        raise EggValueError(f"laser mode must be M3 or M4, not {options.laser!r}")
    w, d = machine.bed_mm
    x0, y0, x1, y1 = job.bounds_mm
    if x0 < -1e-6 or y0 < -1e-6 or x1 > w + 1e-6 or y1 > d + 1e-6:
        raise EggValueError(f"job {job.name!r} spans x {x0:.1f}..{x1:.1f}, y {y0:.1f}..{y1:.1f} mm, outside the "
                            f"{w:g} x {d:g} mm bed of {machine.id}; choose a larger machine profile or re-segment in `egg fab`")
    dec = options.decimals
    step = 10.0 ** -dec
    out = [
        f"; egg machine gcode: job {_comment(job.name)}, material {_comment(material.id)}, machine {_comment(machine.id)}",
        f"; egg s_max={machine.s_max:g} laser={options.laser}",
        f"; expects GRBL 1.1 with $30={machine.s_max:g} (the S of full power; every S here assumes it) and $32=1 "
        f"(laser mode: {options.laser} power follows the speed); every G0 travel carries S0, so the beam is off on "
        "travels in any sender, with or without laser mode",
        "G21 G90 G94",
        "M5",
        f"{options.laser} S0",
    ]
    pos = np.array([0.0, 0.0])
    layers = sorted(job.layers, key=lambda l: layer_rank(l.name, l.process))  # stable: keeps job order
    n_path = 0
    air = False
    for layer in layers:
        if not layer.paths:
            continue
        proc = material.process(layer.process)
        feed = min(proc.speed_mm_min, machine.max_feed_mm_min)
        s = _fmt(proc.s_value(machine.s_max), 1)
        paths = ordering.order_paths(list(layer.paths), start=pos) if options.optimise else list(layer.paths)
        out.append(f"; layer {_comment(layer.name)}: {layer.process}, {proc.power_pct:g} % power, F{feed:g} mm/min, "
                   f"{proc.passes} pass(es), {len(paths)} paths, air {'on' if proc.air else 'off'}, "
                   f"focus {proc.focus_mm:g} mm below the surface")
        if proc.air != air:
            out.append("M8" if proc.air else "M9")
            air = proc.air
        for k in range(proc.passes):
            for path in paths:
                n_path += 1
                out.append(f"; path {n_path} layer {_comment(layer.name)} pass {k + 1}")
                out.append(f"G0 X{_fmt(path[0][0], dec)} Y{_fmt(path[0][1], dec)} S0")
                first = True
                pts = path.tolist()
                lx, ly = pts[0]
                for x, y in pts[1:]:
                    if max(abs(x - lx), abs(y - ly)) < step:
                        continue
                    tail = f" F{feed:g} S{s}" if first else ""
                    out.append(f"G1 X{_fmt(x, dec)} Y{_fmt(y, dec)}{tail}")
                    first, lx, ly = False, x, y
                pos = path[-1]
    px, py = machine.park_mm
    out += ["M5"] + (["M9"] if air else []) + [f"G0 X{_fmt(px, dec)} Y{_fmt(py, dec)} S0", "; end"]
    return "\n".join(out) + "\n"


def frame(bounds_mm: tuple[float, float, float, float], feed_mm_min: float = 3000.0, marks_mm=(),
          dwell_s: float = 2.0, power_s: float = 0.0) -> str:
    """G-code that traces the bounding box (xmin, ymin, xmax, ymax) in mm with the beam off (M5, S0),
    then stops ``dwell_s`` over each registration mark in ``marks_mm`` so the operator can align the
    panel. ``power_s`` > 0: the box is traced at that S with constant power (M3), a visible dot for
    diode lasers without a red pointer; the stops over the marks stay beam off."""
    x0, y0, x1, y1 = bounds_mm
    f = _fmt(feed_mm_min, 1)
    pts = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
    s = _fmt(power_s, 1) if power_s > 0 else "0"
    out = ["; egg machine frame: " + (f"low power M3 S{s}" if power_s > 0 else "beam off (M5, S0)"), "G21 G90 G94",
           "M5", f"G0 X{_fmt(x0, 3)} Y{_fmt(y0, 3)} S0"] + (["M3 S0"] if power_s > 0 else [])
    out += [f"G1 X{_fmt(x, 3)} Y{_fmt(y, 3)} F{f} S{s}" for x, y in pts[1:]]
    if power_s > 0:
        out.append("M5")
    for k, (x, y) in enumerate(marks_mm):
        out += [f"; registration mark {k + 1}", f"G1 X{_fmt(x, 3)} Y{_fmt(y, 3)} F{f} S0", f"G4 P{_fmt(dwell_s, 2)}"]
    out.append("M5")
    return "\n".join(out) + "\n"
