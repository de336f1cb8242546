"""A segment's vector job (``egg.vectorjob/1``): written by ``egg fab``, one per pass-through
segment, read by ``egg machine`` (docs/formats.md).

The only geometry machines/ sees: polylines in millimetres in the machine's bed frame (origin at
the bed's front-left corner, x along the bed width, y along the depth = feed direction), grouped
in layers processed in the order listed. A closed path repeats its first point. ``material`` is
an id of the process table (machines/data/processes.toml).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..files import write_json
from .audit import Audit
from .document import load

SCHEMA = "egg.vectorjob/1"
FIX = "regenerate it with `egg fab`"
#: a closed path's last point lies within this many mm of its first
CLOSE_TOL_MM = 1e-6
#: coordinates are written to 0.1 um, far below any machine's resolution
DIGITS = 4


@dataclass(frozen=True)
class Layer:
    """One layer: ``process`` is cut, engrave or mark; ``paths`` a tuple of (n, 2) float arrays, mm."""

    name: str
    process: str
    paths: tuple


@dataclass(frozen=True)
class VectorJob:
    """A segment job. ``bed_mm`` (width, depth); ``align_marks_mm``: where the marks engraved by the
    previous segment must lie on the bed for this one; ``engrave_marks_mm``: the marks this segment
    engraves for the next; ``feed_offset_mm``: how far the panel has been pushed; ``push_direction``
    the bed direction it is pushed in."""

    name: str
    bed_mm: tuple
    material: str
    layers: tuple
    align_marks_mm: tuple = ()
    engrave_marks_mm: tuple = ()
    feed_offset_mm: float = 0.0
    push_direction: tuple = (0.0, -1.0)

    @property
    def bounds_mm(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all paths, mm."""
        pts = [p for layer in self.layers for p in layer.paths]
        if not pts:
            return (0.0, 0.0, 0.0, 0.0)
        allp = np.vstack(pts)
        return (*allp.min(axis=0).tolist(), *allp.max(axis=0).tolist())

    def to_dict(self) -> dict:
        r = lambda p: np.round(np.asarray(p, float), DIGITS).tolist()  # noqa: E731
        return {
            "schema": SCHEMA, "units": "mm", "name": self.name, "bed": [float(b) for b in self.bed_mm],
            "material": self.material,
            "layers": [{"name": la.name, "process": la.process, "paths": [r(p) for p in la.paths]} for la in self.layers],
            "feed_offset_mm": round(float(self.feed_offset_mm), DIGITS),
            "push_direction_bed": [float(v) for v in self.push_direction],
            "registration": {"align_marks_bed_mm": [r(m) for m in self.align_marks_mm],
                             "engrave_marks_bed_mm": [r(m) for m in self.engrave_marks_mm]},
        }


def is_closed(path: np.ndarray) -> bool:
    """True when the polyline repeats its first point (a closed contour)."""
    return len(path) > 2 and float(np.abs(path[0] - path[-1]).max()) <= CLOSE_TOL_MM


def from_dict(doc: dict, where: str = "vector job") -> VectorJob:
    """Check an ``egg.vectorjob/1`` dict and return a :class:`VectorJob` (every problem at once)."""
    a = Audit(where, FIX)
    a.require(doc.get("units", "mm") == "mm", f"units is {doc.get('units')!r}, must be 'mm'")
    bed = a.array(doc.get("bed"), (2,), "bed")
    a.require(bool(np.all(bed > 0)), "bed must be [width_mm, depth_mm] with positive sizes")
    layers = []
    for i, layer in enumerate(a.listing(doc.get("layers", []), "layers")):
        layer = a.mapping(layer, f"layers[{i}]")
        process = a.text(layer.get("process"), f"layers[{i}].process")
        paths = []
        for j, path in enumerate(a.listing(layer.get("paths", []), f"layers[{i}].paths")):
            arr = a.array(path, (-1, 2), f"layers[{i}].paths[{j}]")
            a.require(len(arr) >= 2, f"layers[{i}].paths[{j}] has fewer than 2 points")
            paths.append(arr)
        layers.append(Layer(str(layer.get("name", process.upper())), process, tuple(paths)))
    a.require(any(la.paths for la in layers), "the job has no paths")
    reg = a.mapping(doc.get("registration") or {}, "registration")

    def marks(key):
        value = reg.get(key) or []
        return tuple(tuple(m) for m in a.array(value, (-1, 2), f"registration.{key}")) if value else ()

    push = doc.get("push_direction_bed", [0.0, -1.0])
    a.raise_if_any()
    return VectorJob(name=a.text(doc.get("name", "job"), "name"), bed_mm=(float(bed[0]), float(bed[1])),
                     material=str(doc.get("material", "")), layers=tuple(layers),
                     align_marks_mm=marks("align_marks_bed_mm"), engrave_marks_mm=marks("engrave_marks_bed_mm"),
                     feed_offset_mm=a.number(doc.get("feed_offset_mm", 0.0), "feed_offset_mm"),
                     push_direction=tuple(a.array(push, (2,), "push_direction_bed")))


def read(path: str | Path) -> VectorJob:
    """Read and check a vector job file."""
    doc, _ = load(path, SCHEMA, FIX)
    return from_dict(doc, where=str(path))


def write(path: str | Path, job: VectorJob) -> Path:
    """Write ``job`` atomically."""
    return write_json(path, job.to_dict())
