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
