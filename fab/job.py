"""A segment's machine job and its laser time.

The vector job (``egg.vectorjob/1``) is built as the contract's :class:`~egg.contracts.vectorjob.VectorJob`:
polylines in the machine's bed frame (mm, origin front-left, x along the bed width, y along the
bed depth = feed), closed paths repeat their first point, layers in the order they are processed:
engrave, marks, holes, outlines (inner features before outlines).

Its time comes from ``machines.timing.estimate_seconds``: the G-code writer and the GRBL planner
model of ``egg machine simulate``, with the speeds, powers and passes of the one process table
(machines/data/processes.toml). Estimates are cached per job content within a process.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace

import numpy as np

from egg.contracts.vectorjob import Layer, VectorJob

from .segments import LAYER_ORDER, PROCESS, Segment, to_bed

#: estimates already made in this process: sha256 of (job, machine) -> seconds
_CACHE: dict[str, float] = {}
_CACHE_SIZE = 512


def vector_job(name: str, segment: Segment, bed: tuple[float, float], material: str) -> VectorJob:
    """The vector job of one segment; ``bed`` (width, depth) mm, ``material`` a process-table id."""
    layers = to_bed(segment)
    shift = np.array([0.0, segment.feed_offset])
    return VectorJob(
        name=name, bed_mm=(float(bed[0]), float(bed[1])), material=material,
        layers=tuple(Layer(layer, PROCESS[layer], tuple(layers[layer])) for layer in LAYER_ORDER if layers.get(layer)),
        align_marks_mm=tuple(tuple(np.subtract(m, shift)) for m in segment.align_marks),
        engrave_marks_mm=tuple(tuple(np.subtract(m, shift)) for m in segment.engrave_marks),
        feed_offset_mm=float(segment.feed_offset))


def layer_lengths(segment: Segment) -> dict[str, float]:
    """Path length per layer (mm)."""
    return {layer: round(segment.length(layer), 3) for layer in LAYER_ORDER if segment.paths.get(layer)}


def machine_for(bed: tuple[float, float]):
    """(machine profile, note or None): the smallest GRBL profile whose bed holds ``bed`` (mm); for a
    larger bed the largest GRBL profile with that bed, and a note saying so."""
    from egg.errors import EggValueError
    from machines import presets

    try:
        return presets.machine_for_bed(tuple(bed)), None
    except EggValueError:
        grbl = [m for m in presets.machines().values() if m.kind == "grbl"]
        big = max(grbl, key=lambda m: m.bed_mm[0] * m.bed_mm[1])
        return replace(big, bed_mm=(float(bed[0]), float(bed[1]))), (
            f"no machine profile has a {bed[0]:g} x {bed[1]:g} mm bed: laser times use the kinematics of {big.id}; "
            "add your machine to machines/data/machines.toml")


def seconds(job: VectorJob, machine) -> float:
    """Planner-model run time (s) of ``job`` on ``machine`` (machines.timing.estimate_seconds), cached."""
    from machines.timing import estimate_seconds

    key = hashlib.sha256(json.dumps([job.to_dict(), repr(machine)]).encode()).hexdigest()
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.clear()
        _CACHE[key] = estimate_seconds(job, machine=machine)
    return _CACHE[key]
