"""Live check: frames from a camera, or photos arriving in a folder, keep updating the report
while the crew works.

Camera (:func:`watch`): every ``every``-th frame is searched for tags; a frame with at least
``min_tags`` known tags joins a rolling window of the last ``window`` such frames (a frame that
shows nearly the same view as the previous one replaces it, so the window keeps distinct
viewpoints), and the check is re-run on the window.

Folder (:func:`follow`): the folder is polled every ``poll`` seconds; a file counts as arrived
when its size and modification time did not change between two polls and it ends like a whole
image (JPEG end-of-image marker, PNG IEND chunk), so a photo still being copied is left alone
until it is complete. Each photo is read and searched once; its detections are kept and re-used
by every later update (only the bundle adjustment is re-run). Following ends when nothing new
arrived for ``idle`` seconds and nothing is still arriving.

Each update rewrites the report folder (atomically, so a tablet reloading index.html never sees
half a report) and says how many photos it has and which supports. No push is given before the
registration is sound (several photos, at least 4 supports spread over the grid): until then
the actions are held back and the first warning says what is missing.
"""

from __future__ import annotations

import stat
import time
from collections import deque
from pathlib import Path

import numpy as np

from egg.contracts.report import Report
from egg.tolerances import tol

from .check import CheckResult, Photo, check, read_photo, unique_name
from .detection import TagDetector
from .report import write_report

#: the last bytes of a whole image file, by suffix (JPEG end-of-image marker, PNG IEND chunk)
IMAGE_ENDS = {".jpg": b"\xff\xd9", ".jpeg": b"\xff\xd9", ".png": b"IEND\xaeB`\x82"}


def hold_pushes(result: CheckResult, photos: int) -> CheckResult:
    """Say how many photos and which supports this update has; hold back every push unless the
    registration is sound and rests on several photos (a one-photo report must not send the crew
    to move a support)."""
    reg = result.registration
    supports = sorted(reg.supports) if reg is not None else []
    status = (f"{photos} photo(s) so far; supports measured: {', '.join(map(str, supports)) or 'none'} "
              f"of {len(result.target.supports)}")
    sound = reg is not None and reg.sound and result.reconstruction is not None \
        and result.reconstruction.mode == "bundle"
    if sound:
        result.notes.insert(0, status)
        return result
    result.actions = []
    result.pushes = False
    result.warnings.insert(0, f"No pushes yet: {status}; the registration is not sound yet - keep photographing "
                              "the grid and its supports from around it.")
    return result


def _complete(path: Path) -> bool:
    end = IMAGE_ENDS.get(path.suffix.lower())
    if end is None:
        return True
    try:
        with open(path, "rb") as f:
            f.seek(0, 2)
            size = f.tell()
            f.seek(max(0, size - 64))
            return end in f.read()
    except OSError:
        return False


class FolderFollower:
    """New, complete image files of a folder, poll by poll (see the module docstring)."""

    def __init__(self, folder: str | Path):
        from machines.camera import IMAGE_SUFFIXES

        self.folder = Path(folder)
        self.suffixes = IMAGE_SUFFIXES
        self.last: dict[Path, tuple[int, int]] = {}
        self.done: set[Path] = set()

    def poll(self) -> tuple[list[Path], int]:
        """(photos that have arrived since the last poll, sorted by name; files still arriving)."""
        now: dict[Path, tuple[int, int]] = {}
        for p in self.folder.iterdir():
            if p.suffix.lower() in self.suffixes and p not in self.done:
                try:
                    st = p.stat()
                except OSError:  # removed or renamed while we looked
                    continue
                if stat.S_ISREG(st.st_mode):
                    now[p] = (st.st_size, st.st_mtime_ns)
        ready = sorted(p for p, sig in now.items() if self.last.get(p) == sig and sig[0] > 0 and _complete(p))
        self.done.update(ready)
        self.last = {p: sig for p, sig in now.items() if p not in self.done}
        return ready, len(self.last)


def follow(folder, target, camera_model, out_dir, *, tag_size: float, tag_offset: float | None = None,
           tolerance: float = tol.deploy_node, min_tags: int = 4, poll: float = 0.5, idle: float = 0.0,
           detector: TagDetector | None = None, on_update=None, scale: bool = True, force: bool = False,
           clock=time.monotonic, sleep=time.sleep) -> Report | None:
    """Follow ``folder`` as photos arrive (module docstring); lengths in m, times in s.
    ``on_update(report, k)`` after the k-th rewrite. Returns the last report (None: no photo
    showed ``min_tags`` known tags)."""
    detector = detector or TagDetector("opencv")
    known = set(target.node_of_tag)
    follower = FolderFollower(folder)
    photos: list[Photo] = []
    names: set[str] = set()
    rep, updates, last_new = None, 0, clock()
    while True:
        ready, arriving = follower.poll()
        fresh = 0
        for path in ready:
            ph = read_photo(path)
            ph.name = unique_name(path, names)
            if ph.image is not None:
                ph.detections = detector.detect(ph.image)
            photos.append(ph)
            fresh += sum(d.tag in known for d in ph.detections) >= min_tags
        if ready:
            last_new = clock()
        if fresh:
            usable = [ph for ph in photos if ph.detections]
            result = check(usable, target, camera_model, tag_size=tag_size, tag_offset=tag_offset,
                           tolerance=tolerance, detector=detector, scale=scale)
            rep = write_report(hold_pushes(result, len(usable)), out_dir, command="egg deploy watch", force=force)
            updates += 1
            if on_update is not None:
                on_update(rep, updates)
        elif not ready and not arriving and clock() - last_new >= idle:
            return rep
        sleep(poll)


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
        rep = write_report(hold_pushes(result, len(frames)), out_dir, command="egg deploy watch", force=force)
        updates += 1
        if on_update is not None:
            on_update(rep, updates)
        if sleep:
            time.sleep(sleep)
    return rep
