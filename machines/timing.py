"""How long a job takes on a GRBL machine: the planner model of ``egg machine simulate``, fast.

:func:`program_time` runs a G-code program through GRBL's look-ahead planner
(:func:`machines.planner.timeline`): junction speeds and trapezoids of a 15-block queue that is
never starved, exactly the model the simulator executes event by event, computed block by block
(about 20x faster). :func:`estimate_seconds` is the time of a vector job: the G-code the writer
makes for it from the process table (speeds, passes, air), on a machine profile. fab's laser-time
estimates call it, so the planned and the simulated time come from one process table and one
planner model (they agree with a streamed ``egg machine simulate`` within a few percent: the
streamed job also waits for the serial line).
"""

from __future__ import annotations

from egg.contracts.vectorjob import VectorJob

from . import gcode, presets
from .planner import timeline
from .program import Program, parse, words

#: the controller settings the planner model reads
KINEMATIC_SETTINGS = (11, 110, 111, 120, 121, 30, 32)
_DEFAULTS = {11: 0.010, 110: 6000.0, 111: 6000.0, 120: 1000.0, 121: 1000.0, 30: 1000.0, 32: 1}


def program_steps(program: Program, laser_mode: bool = True):
    """(target mm or None, feed mm/min or None, sync, dwell s) for every line of ``program``: the
    planner's view of it, with the firmware's buffer syncs (gcode.c: a spindle or coolant change,
    ``G4``, ``M2``/``M30``, and a new S while the spindle is on unless laser mode passes it with a
    motion). ``$`` lines and arcs are taken as the simulator takes them (no motion; straight)."""
    steps = []
    prev = None
    for line in program.lines:
        m = line.modal
        if line.text.startswith("$"):
            steps.append((None, None, False, 0.0))
            prev = m
            continue
        text = line.text
        ws = words(text) if ("M" in text or "G4" in text) else ()  # most lines are plain G0/G1 moves
        gs = {int(v) for k, v in ws if k == "G" and float(v).is_integer()}
        ms = {int(v) for k, v in ws if k == "M" and float(v).is_integer()}
        p_spindle = prev.spindle if prev is not None else "M5"
        p_coolant = prev.coolant if prev is not None else "M9"
        p_s = prev.s if prev is not None else 0.0
        s_sync = m.s != p_s and p_spindle in ("M3", "M4") and not (laser_mode and line.motion and m.motion in (0, 1))
        sync = m.spindle != p_spindle or m.coolant != p_coolant or 4 in gs or bool(ms & {2, 30}) or s_sync
        dwell = next((v for k, v in ws if k == "P"), 0.0) if 4 in gs else 0.0
        target = feed = None
        if line.motion:
            if m.motion == 0:
                target = line.end
            elif m.feed:
                target, feed = line.end, m.feed * (25.4 if m.units == "G20" else 1.0)
        steps.append((target, feed, sync, max(dwell, 0.0)))
        prev = m
    return steps


def program_time(program: Program, settings: dict | None = None, planner_blocks: int = 15) -> tuple[float, list[float]]:
    """Planner-ideal run time (s) of ``program`` on a controller with GRBL ``settings`` ($11, $110,
    $111, $120, $121, $32; missing ones at GRBL's defaults), and the completion time (s) of each line."""
    s = {**_DEFAULTS, **{k: v for k, v in (settings or {}).items() if k in KINEMATIC_SETTINGS}}
    return timeline(program_steps(program, laser_mode=bool(s[32])), accel=float(min(s[120], s[121])),
                    max_rate=float(min(s[110], s[111])) / 60.0, deviation=float(s[11]), size=planner_blocks)


def longest_still_s(program: Program) -> float:
    """The longest time (s) any line of ``program`` keeps the head standing still while GRBL reports
    Run: its longest ``G4`` dwell (0 if none). A move changes the reported position within a status
    poll even at 10 % feed override (0.001 mm resolution), so a still head beyond this is frozen:
    the progress watchdog's measure."""
    return max((dwell for _target, _feed, _sync, dwell in program_steps(program)), default=0.0)


def estimate_seconds(job: VectorJob, machine: presets.MachineProfile | str | None = None,
                     material: presets.MaterialPreset | str | None = None) -> float:
    """Planner-ideal run time (s) of ``job``: the process table's speeds and passes for
    ``job.material`` (or ``material``, a preset or an id), on ``machine`` (a profile or an id;
    default: the smallest GRBL profile whose bed holds the job's bed)."""
    machine = presets.resolve_machine(machine, job.bed_mm)
    material = presets.resolve_material(material, job.material)
    seconds, _ = program_time(parse(gcode.generate(job, material, machine)), settings=machine.grbl_settings(),
                              planner_blocks=machine.planner_blocks)
    return seconds
