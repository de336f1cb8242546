"""DXF output: R2000, millimetres ($INSUNITS = 4), layers of docs/fab.md (ezdxf).

Only CIRCLE and LWPOLYLINE entities (a slot's half circles as bulges, bulge = tan(90deg/4) = 1),
no TEXT and no SPLINE (NOTES, "DXF"). Every file is audited; an audit error aborts the run.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from egg.errors import EggError
from egg.files import write_atomic

from .geometry import Circle, Feature, Poly, Slot

#: layer -> AutoCAD colour index: CUT red (Trotec default cut colour), HOLES blue,
#: ENGRAVE black/white, MARKS green; extra layers are drawing aids that are never cut.
LAYERS = {"CUT": 1, "HOLES": 5, "ENGRAVE": 7, "MARKS": 3, "OUTLINE": 8, "WINDOWS": 4, "TABS": 6}


def new_document():
    import ezdxf

    doc = ezdxf.new("R2000", units=4)
    doc.header["$MEASUREMENT"] = 1
    for name, color in LAYERS.items():
        if name not in doc.layers:
            doc.layers.add(name, color=color)
    return doc


def add_feature(msp, f: Feature) -> None:
    attribs = {"layer": f.layer}
    s = f.shape
    if isinstance(s, Circle):
        msp.add_circle((s.cx, s.cy), s.r, dxfattribs=attribs)
    elif isinstance(s, Slot):
        msp.add_lwpolyline(s.bulge_vertices(), format="xyb", close=True, dxfattribs=attribs)
    elif isinstance(s, Poly):
        msp.add_lwpolyline(list(s.points), format="xy", close=s.closed, dxfattribs=attribs)
    else:  # pragma: no cover
        raise TypeError(type(s))


def add_path(msp, layer: str, pts: np.ndarray) -> None:
    pts = np.asarray(pts, float)
    closed = len(pts) > 2 and np.allclose(pts[0], pts[-1], atol=1e-9)
    coords = pts[:-1] if closed else pts
    msp.add_lwpolyline([tuple(p) for p in coords], format="xy", close=closed, dxfattribs={"layer": layer})


def save(doc, path: str | Path) -> Path:
    """Audit and write ``doc`` atomically; an audit error is a bug, never a silent file."""
    auditor = doc.audit()
    if auditor.has_errors:
        raise EggError(f"{path}: ezdxf audit found {len(auditor.errors)} errors; please report this bug")
    buf = io.StringIO()
    doc.write(buf)
    return write_atomic(path, buf.getvalue())


def write_features(path: str | Path, features: list[Feature], extra_rects: list[tuple] = ()) -> Path:
    """A DXF of ``features``; ``extra_rects`` are (layer, x0, y0, x1, y1) drawing aids."""
    doc = new_document()
    msp = doc.modelspace()
    for f in features:
        add_feature(msp, f)
    for layer, x0, y0, x1, y1 in extra_rects:
        msp.add_lwpolyline([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True, dxfattribs={"layer": layer})
    return save(doc, path)


def write_paths(path: str | Path, layers: dict[str, list[np.ndarray]], frame: tuple | None = None) -> Path:
    """A DXF of polylines by layer (a segment in the machine frame); ``frame`` = bed rectangle."""
    doc = new_document()
    msp = doc.modelspace()
    for layer, paths in layers.items():
        for p in paths:
            add_path(msp, layer, p)
    if frame is not None:
        x0, y0, x1, y1 = frame
        msp.add_lwpolyline([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], close=True, dxfattribs={"layer": "WINDOWS"})
    return save(doc, path)
