"""Live check: frames from a camera keep updating the report while the crew works.

Every ``every``-th frame is searched for tags; a frame with at least ``min_tags`` known tags
joins a rolling window of the last ``window`` such frames (a frame that shows nearly the same
view as the previous one replaces it, so the window keeps distinct viewpoints), and the check
is re-run on the window and the report folder rewritten (atomically, so a tablet reloading
index.html never sees half a report).
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np

from egg.contracts.report import Report
from egg.tolerances import tol

from .check import Photo, check
from .detection import TagDetector
from .report import write_report


def _similar(a: Photo, b: Photo, frac: float = 0.02) -> bool:
    common = set(a.used) & set(b.used)
    if len(common) < 4:
        return False
    shift = np.median([np.linalg.norm(a.used[t].mean(0) - b.used[t].mean(0)) for t in common])
    return shift < frac * a.image.shape[1]


def watch(camera, target, camera_model, out_dir, *, tag_size: float, tag_offset: float | None = None,
          tolerance: float = tol.deploy_node, window: int = 8, every: int = 1, min_tags: int = 4,
          max_frames: int | None = None, detector: TagDetector | None = None, on_update=None, sleep: float = 0.0,
          scale: bool = True, force: bool = False) -> Report | None:
    """Run until the camera yields no frame (or ``max_frames``). ``camera``: a
    :class:`machines.camera.Camera`; ``camera_model``: its calibration or None; lengths in m.
    ``on_update(report, k)`` after the k-th rewrite. Returns the last report (None: no update)."""
    detector = detector or TagDetector("opencv")
    known = set(target.node_of_tag)
    frames: deque[Photo] = deque(maxlen=window)
    rep, updates, n = None, 0, 0
    while max_frames is None or n < max_frames:
        frame = camera.read()
        if frame is None:
            break
        n += 1
        if (n - 1) % every:
            continue
        dets = detector.detect(frame)
        ph = Photo(f"frame{n:05d}", frame, dets)
        ids = [d.tag for d in dets]
        ph.used = {d.tag: d.corners for d in dets if d.tag in known and ids.count(d.tag) == 1}
        if len(ph.used) < min_tags:
            continue
        if frames and _similar(frames[-1], ph):
            frames[-1] = ph
        else:
            frames.append(ph)
        result = check(list(frames), target, camera_model, tag_size=tag_size, tag_offset=tag_offset,
                       tolerance=tolerance, detector=detector, min_views=1, scale=scale)
        rep = write_report(result, out_dir, command="egg deploy watch", force=force)
        updates += 1
        if on_update is not None:
            on_update(rep, updates)
        if sleep:
            time.sleep(sleep)
    return rep
