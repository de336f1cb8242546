"""Small segment vector jobs and fab jobs for the machines tests (fab/ writes the real ones)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def square(x, y, s):
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s], [x, y]]


def circle(cx, cy, r, n=16):
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    pts = np.c_[cx + r * np.cos(a), cy + r * np.sin(a)]
    pts[-1] = pts[0]
    return pts.tolist()


def vector_job(name="seg", n_parts=2, bed=(400.0, 400.0), material="poplar-plywood-3mm", y0=20.0):
    """A job with engraved labels, marks, holes and outlines of ``n_parts`` lamella-like strips."""
    cut, holes, engrave = [], [], []
    for k in range(n_parts):
        y = y0 + 30.0 * k
        cut.append([[20, y], [220, y], [220, y + 12], [20, y + 12], [20, y]])
        holes += [circle(60 + 50 * j, y + 6, 1.5, 12) for j in range(3)]
        engrave.append([[25, y + 3], [30, y + 9]])
    marks = [[[5, 5], [10, 5]], [[5, 5], [5, 10]]]
    return {"schema": "egg.vectorjob/1", "units": "mm", "name": name, "bed": list(bed), "material": material,
            "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": engrave},
                       {"name": "MARKS", "process": "mark", "paths": marks},
                       {"name": "HOLES", "process": "cut", "paths": holes},
                       {"name": "CUT", "process": "cut", "paths": cut}]}


def fab_job(folder: Path, n_segments=2, n_parts=2, bed=(400.0, 400.0), sticker_sheet=False) -> Path:
    """Write a fab/job.json with one panel of ``n_segments`` segments (and optionally one PTFE
    sticker sheet, as fab does); returns its path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "segments").mkdir(exist_ok=True)
    segs = []
    for i in range(n_segments):
        rel = f"segments/panel-0-seg-{i}.json"
        doc = vector_job(name=f"panel-0-seg-{i}", n_parts=n_parts, bed=bed)
        if i > 0:
            doc["registration"] = {"align_marks_bed_mm": [[5.0, 5.0], [300.0, 5.0]]}
        (folder / rel).write_text(json.dumps(doc))
        segs.append({"index": i, "feed_offset_mm": 350.0 * i, "push_mm": 350.0 if i else 0.0,
                     "window_mm": [0, 350.0 * i, bed[0], 350.0 * i + bed[1]],
                     "vector": rel, "dxf": rel.replace(".json", ".dxf"), "svg": rel.replace(".json", ".svg")})
    doc = {"schema": "egg.fab/1", "panels": [{"index": 0, "segments": segs}], "sticker_sheets": []}
    if sticker_sheet:
        rel = "segments/sheet-0-seg-0.json"
        sheet = {"schema": "egg.vectorjob/1", "units": "mm", "name": "sheet-00-seg-00", "bed": list(bed),
                 "material": "ptfe-foil-0.1mm", "layers": [{"name": "CUT", "process": "cut",
                                                             "paths": [square(10, 10, 20), square(40, 10, 20)]}]}
        (folder / rel).write_text(json.dumps(sheet))
        doc["sticker_sheets"].append({"index": 0, "segments": [{"index": 0, "feed_offset_mm": 0.0, "vector": rel,
                                                                "window_mm": [0, 0, bed[0], bed[1]]}]})
    path = folder / "job.json"
    path.write_text(json.dumps(doc))
    return path
