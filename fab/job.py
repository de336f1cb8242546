"""The documents fab writes: one ``egg.vectorjob/1`` per segment and ``fab/job.json`` (egg.fab/1).

A vector job holds polylines in the machine's bed frame (mm, origin front-left, x along the bed
width, y along the bed depth = feed), closed paths repeat their first point, layers in the order
they are processed: engrave, marks, holes, outlines (inner features before outlines).
"""

from __future__ import annotations

import numpy as np

from .segments import LAYER_ORDER, PROCESS, Segment, to_bed

VECTORJOB_SCHEMA = "egg.vectorjob/1"
FAB_SCHEMA = "egg.fab/1"
DIGITS = 4  # 0.1 um: far below any machine's resolution


def _round_path(p: np.ndarray) -> list[list[float]]:
    return np.round(np.asarray(p, float), DIGITS).tolist()


def vector_job(name: str, segment: Segment, bed: tuple[float, float], material: str) -> dict:
    """The egg.vectorjob/1 document of one segment."""
    layers = to_bed(segment)
    doc = {"schema": VECTORJOB_SCHEMA, "units": "mm", "name": name, "bed": [float(bed[0]), float(bed[1])],
           "material": material, "layers": []}
    for layer in LAYER_ORDER:
        paths = layers.get(layer, [])
        if paths:
            doc["layers"].append({"name": layer, "process": PROCESS[layer], "paths": [_round_path(p) for p in paths]})
    doc["feed_offset_mm"] = round(segment.feed_offset, DIGITS)
    # bed = panel - (0, feed_offset): between segments the panel moves toward bed -y (the front),
    # its uncut part coming in through the back flap
    doc["push_direction_bed"] = [0.0, -1.0]
    doc["registration"] = {
        "align_marks_bed_mm": [[round(x, DIGITS), round(y - segment.feed_offset, DIGITS)] for x, y in segment.align_marks],
        "engrave_marks_bed_mm": [[round(x, DIGITS), round(y - segment.feed_offset, DIGITS)] for x, y in segment.engrave_marks],
    }
    return doc


def layer_lengths(segment: Segment) -> dict[str, float]:
    return {layer: round(segment.length(layer), 3) for layer in LAYER_ORDER if segment.paths.get(layer)}
