"""Live check with a mocked camera (a replay of rendered frames): the report keeps updating."""

import json

import numpy as np
import pytest

from deploy_assist import synthetic as S
from deploy_assist.targets import target_from_design
from deploy_assist.watch import watch
from egg.contracts.design import cylinder_grid
from egg.errors import EggValueError
from machines.camera import Camera, ReplayCamera


def test_replay_camera_drives_the_live_report(tmp_path):
    design = cylinder_grid(tmp_path, n_members=4, width=0.6, radius=2.0)
    push = {5: 0.03 * np.array(design.connection_by_id[5].normal)}
    scene = S.deployed_scene(design, push, tag_size=0.05)
    cam = S.phone_camera(900, 675)
    frames = S.photos(scene, cam, S.viewpoints(4, [0, 0, 0], 1.1, elevation_deg=65))
    frames.insert(1, np.full_like(frames[0], 110))  # a frame showing no tags is skipped
    camera = ReplayCamera(frames)
    assert isinstance(camera, Camera)
    seen = []
    report = watch(camera, target_from_design(design), cam, tmp_path / "live", tag_size=0.05,
                   tolerance=0.01, on_update=lambda r, k: seen.append(r.mode))
    assert len(seen) == 4 and seen[0] == "single-photo" and seen[-1] == "bundle"
    assert report.summary["off"] == 1
    doc = json.loads((tmp_path / "live" / "report.json").read_text())
    verdicts = {n["connection"]: n["verdict"] for n in doc["nodes"]}
    assert verdicts[5] == "off"
    assert sum(v == "ok" for v in verdicts.values()) >= 9
    assert camera.read() is None  # the replay ended


def test_replay_camera_needs_frames(tmp_path):
    with pytest.raises(EggValueError):
        ReplayCamera([])
    (tmp_path / "a.png").write_bytes(b"")
    cam = ReplayCamera(tmp_path)
    assert cam.read() is None  # the only (unreadable) image is skipped: no frame


def test_issue15_watch_follows_a_folder_that_fills_over_time(tmp_path):
    """Photos are copied into the site folder one by one (one of them in two halves, a partial
    copy): each complete photo updates the report once, a partial copy is never read, the
    detections of earlier photos are re-used, and no push is given before the registration is
    sound."""
    import threading
    import time

    import cv2

    from deploy_assist import detection
    from deploy_assist.watch import follow

    design = cylinder_grid(tmp_path, n_members=4, width=0.6, radius=2.0)
    push = {5: 0.03 * np.array(design.connection_by_id[5].normal)}
    scene = S.deployed_scene(design, push, tag_size=0.05)
    cam = S.phone_camera(900, 675)
    frames = S.photos(scene, cam, S.viewpoints(4, [0, 0, 0], 1.1, elevation_deg=65))
    blobs = [cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes() for f in frames]
    site = tmp_path / "site"
    site.mkdir()

    def copy_in():
        for k, blob in enumerate(blobs):
            path = site / f"IMG_{k:04d}.jpg"
            if k == 2:  # a slow copy: half the file, a pause of several polls, the rest
                path.write_bytes(blob[: len(blob) // 2])
                time.sleep(0.6)
                with open(path, "ab") as f:
                    f.write(blob[len(blob) // 2:])
            else:
                path.write_bytes(blob)
            time.sleep(0.8)

    searched = []
    real = detection.TagDetector("opencv")

    class Counting:
        def detect(self, image):
            searched.append(image.shape)
            return real.detect(image)

    updates = []
    writer = threading.Thread(target=copy_in)
    writer.start()
    report = follow(site, target_from_design(design), cam, tmp_path / "live", tag_size=0.05, tolerance=0.01,
                    poll=0.1, idle=1.5, detector=Counting(), on_update=lambda r, k: updates.append(r))
    writer.join()
    assert len(searched) == 4  # every photo searched once, also the one copied slowly
    counts = [len(u.photos) for u in updates]  # one update per poll that brought a photo
    assert counts[0] == 1 and counts[-1] == 4 and counts == sorted(set(counts))
    assert all(p["note"] == "" for p in report.photos) and len(report.photos) == 4
    # the first update (one photo) gives no push and says why; the last one is sound and pushes
    assert updates[0].actions == () and updates[0].warnings[0].startswith("No pushes yet: 1 photo(s) so far")
    assert all(n.push is None for n in updates[0].nodes)
    assert report.registration.sound and report.notes[0].startswith("4 photo(s) so far")
    assert [a["connection"] for a in report.actions] == [5]
