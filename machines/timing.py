"""How long a vector job takes on a machine: the G-code the writer makes for it, run through the
GRBL planner model (``egg machine simulate``'s ideal time). fab's estimates call this, so the
planned and the simulated time come from one process table and one planner model."""

from __future__ import annotations

from egg.contracts.vectorjob import VectorJob

from . import gcode, presets
from .grbl_sim import ideal_time
from .simulate import machine_settings


def estimate_seconds(job: VectorJob, machine: presets.MachineProfile | None = None,
                     material: presets.MaterialPreset | None = None) -> float:
    """Planner-ideal run time (s) of ``job``: the process table's speeds and passes for
    ``job.material`` (or ``material``), on ``machine`` (default: the smallest GRBL profile whose
    bed holds the job's bed)."""
    machine = machine or presets.machine_for_bed(job.bed_mm)
    material = material or presets.material(job.material)
    text = gcode.generate(job, material, machine)
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith(";")]
    seconds, _ = ideal_time(lines + ["G4P0"], settings=machine_settings(machine), planner_blocks=machine.planner_blocks)
    return seconds
