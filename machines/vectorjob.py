"""Segment vector jobs (``egg.vectorjob/1``) and the segments listed by fab/job.json (``egg.fab/1``).

A vector job is the only geometry machines/ sees: polylines in millimetres in the machine's bed
frame (origin at the bed's front-left corner, x along the bed width, y along the depth = feed
direction), grouped in layers that are processed in the order listed. A closed path repeats its
first point.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from egg.errors import EggFileError, EggValueError
from egg.files import read_json

SCHEMA = "egg.vectorjob/1"
#: a closed path's last point lies within this many mm of its first
CLOSE_TOL_MM = 1e-6


@dataclass(frozen=True)
class Layer:
    """One layer: ``paths`` is a list of (n, 2) float arrays in mm."""

    name: str
    process: str
    paths: tuple


@dataclass(frozen=True)
class VectorJob:
    """A segment job. ``align_marks_mm``: where the marks engraved by the previous segment must lie
    on the bed for this one (fab's ``registration.align_marks_bed_mm``), mm; may be empty."""

    name: str
    bed_mm: tuple
    material: str
    layers: tuple
    align_marks_mm: tuple = ()

    @property
    def bounds_mm(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all paths, mm."""
        pts = [p for layer in self.layers for p in layer.paths]
        if not pts:
            return (0.0, 0.0, 0.0, 0.0)
        allp = np.vstack(pts)
        return (*allp.min(axis=0).tolist(), *allp.max(axis=0).tolist())


def is_closed(path: np.ndarray) -> bool:
    """True when the polyline repeats its first point (a closed contour)."""
    return len(path) > 2 and float(np.abs(path[0] - path[-1]).max()) <= CLOSE_TOL_MM


def from_dict(doc: dict, where: str = "vector job") -> VectorJob:
    """Validate an ``egg.vectorjob/1`` dict and return a :class:`VectorJob`."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise EggValueError(f"{where}: not an {SCHEMA} document (schema={doc.get('schema') if isinstance(doc, dict) else None!r}); "
                            "pass a segment vector job written by `egg fab`")
    if doc.get("units", "mm") != "mm":
        raise EggValueError(f"{where}: units must be 'mm', not {doc.get('units')!r}; regenerate it with `egg fab`")
    bed = doc.get("bed")
    if not (isinstance(bed, (list, tuple)) and len(bed) == 2 and all(float(b) > 0 for b in bed)):
        raise EggValueError(f"{where}: 'bed' must be [width_mm, depth_mm] with positive sizes")
    layers = []
    for i, layer in enumerate(doc.get("layers", [])):
        process = layer.get("process")
        if not isinstance(process, str):
            raise EggValueError(f"{where}: layer {i} has no 'process'; give one of cut, engrave, mark")
        paths = []
        for j, path in enumerate(layer.get("paths", [])):
            arr = np.asarray(path, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2 or not np.isfinite(arr).all():
                raise EggValueError(f"{where}: layer {layer.get('name', i)!r} path {j} is not a list of >= 2 finite [x, y] points")
            paths.append(arr)
        layers.append(Layer(name=str(layer.get("name", process.upper())), process=process, paths=tuple(paths)))
    if not any(layer.paths for layer in layers):
        raise EggValueError(f"{where}: the job has no paths; check the segment window in `egg fab`")
    marks = (doc.get("registration") or {}).get("align_marks_bed_mm") or []
    try:
        marks = tuple((float(x), float(y)) for x, y in marks)
    except (TypeError, ValueError):
        raise EggValueError(f"{where}: registration.align_marks_bed_mm must be a list of [x, y] in mm") from None
    return VectorJob(name=str(doc.get("name", "job")), bed_mm=(float(bed[0]), float(bed[1])),
                     material=str(doc.get("material", "")), layers=tuple(layers), align_marks_mm=marks)


def read(path: str | Path) -> VectorJob:
    """Read and validate a vector job file."""
    return from_dict(read_json(path), where=str(path))


def to_dict(job: VectorJob) -> dict:
    """The ``egg.vectorjob/1`` document of ``job`` (inverse of :func:`from_dict`)."""
    doc = {"schema": SCHEMA, "units": "mm", "name": job.name, "bed": list(job.bed_mm), "material": job.material,
           "layers": [{"name": l.name, "process": l.process, "paths": [p.tolist() for p in l.paths]} for l in job.layers]}
    if job.align_marks_mm:
        doc["registration"] = {"align_marks_bed_mm": [list(m) for m in job.align_marks_mm]}
    return doc


@dataclass(frozen=True)
class Segment:
    """One pass-through segment of fab/job.json: ``vector`` is an absolute path to its vector job.
    ``sheet`` is "panel" for lamella panels and "sheet" for PTFE sticker sheets."""

    panel: str
    index: int
    feed_offset_mm: float
    vector: Path
    window_mm: tuple
    sheet: str = "panel"
    push_mm: float | None = None

    @property
    def key(self) -> str:
        return f"{self.sheet}-{self.panel}-segment-{self.index:02d}"


def is_fab_job(path: str | Path) -> bool:
    """True if ``path`` is a JSON file with schema ``egg.fab/1``."""
    try:
        return json.loads(Path(path).read_text()).get("schema") == "egg.fab/1"
    except (OSError, ValueError, AttributeError):
        return False


def fab_segments(job_path: str | Path) -> list[Segment]:
    """All segments of a fab/job.json in processing order: lamella panels, then PTFE sticker sheets,
    each sheet's segments in index order."""
    job_path = Path(job_path)
    doc = read_json(job_path)
    if doc.get("schema") != "egg.fab/1":
        raise EggValueError(f"{job_path}: not an egg.fab/1 job (schema={doc.get('schema')!r}); pass fab/job.json from `egg fab`")
    out = []
    for sheet, field_name in (("panel", "panels"), ("sheet", "sticker_sheets")):
        for p, panel in enumerate(doc.get(field_name) or []):
            pid = str(panel.get("id", panel.get("index", p)))
            for seg in sorted(panel.get("segments", []), key=lambda s: int(s.get("index", 0))):
                if "vector" not in seg:
                    raise EggValueError(f"{job_path}: {sheet} {pid} segment {seg.get('index')} has no 'vector' file; "
                                        "regenerate with `egg fab`")
                vec = (job_path.parent / seg["vector"]).resolve()
                if not vec.is_file():
                    raise EggFileError(f"{vec}: vector job of {sheet} {pid} segment {seg.get('index')} is missing; rerun `egg fab`")
                push = seg.get("push_mm")
                out.append(Segment(panel=pid, index=int(seg.get("index", 0)),
                                   feed_offset_mm=float(seg.get("feed_offset_mm", 0.0)), vector=vec,
                                   window_mm=tuple(seg.get("window_mm", (0, 0, 0, 0))), sheet=sheet,
                                   push_mm=float(push) if push is not None else None))
    if not out:
        raise EggValueError(f"{job_path}: the job lists no segments; run `egg fab` again")
    return out


def select_segments(segments: list[Segment], spec: str | None) -> list[Segment]:
    """Pick segments by ``spec``: None = all, ``"3"`` = the 4th overall, ``"P:S"`` = panel P segment S."""
    if spec is None:
        return segments
    if ":" in spec:
        panel, index = spec.split(":", 1)
        chosen = [s for s in segments if s.panel == panel and str(s.index) == index and s.sheet == "panel"]
        if panel.startswith("sheet-"):  # sheet-K:S picks a sticker sheet
            chosen = [s for s in segments if s.sheet == "sheet" and s.panel == panel[6:] and str(s.index) == index]
    else:
        try:
            chosen = [segments[int(spec)]]
        except (ValueError, IndexError):
            chosen = []
    if not chosen:
        known = ", ".join(f"{'sheet-' if s.sheet == 'sheet' else ''}{s.panel}:{s.index}" for s in segments)
        raise EggValueError(f"no segment {spec!r}; give a number 0..{len(segments) - 1} or PANEL:INDEX (known: {known})")
    return chosen
