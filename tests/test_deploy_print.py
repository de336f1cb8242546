"""Printed material: tag sheets at true scale, the id map, size advice, the ChArUco board and
calibration from rendered photos of it."""

import json
import math

import cv2
import numpy as np
import pytest

from deploy_assist.board import board_image, write_board_pages
from deploy_assist.calibration import calibrate
from deploy_assist.detection import TagDetector
from deploy_assist.render import Patch, look_at, render
from deploy_assist.tags import recommend_tag_size, tag_pixels, write_tag_sheets
from deploy_assist.targets import load_target
from egg.contracts import camera as camera_contract
from egg.contracts import design as design_contract
from egg.contracts import tags as tags_contract
from egg.contracts.camera import CameraModel
from egg.contracts.design import cylinder_grid
from egg.contracts.tags import BoardSpec
from egg.errors import EggValueError


def test_tag_sheets_print_at_true_scale(tmp_path):
    design_contract.write(tmp_path / "design.json", cylinder_grid(tmp_path, n_members=3))
    design = design_contract.read(tmp_path / "design.json")
    written, paths = write_tag_sheets(design, 0.04, tmp_path / "tags.pdf")
    assert paths[0].read_bytes()[:4] == b"%PDF"
    tag_map = tags_contract.read(tmp_path / "tags.json")
    assert tag_map == written
    assert tag_map.tags == {i: i for i in range(9)} and tag_map.tag_size == 0.04
    assert tag_map.design.sha256 == design.source.sha256 and tag_map.family == "tag36h11"
    # issue 15: the tag map of another design is an error, naming the fix
    other = tmp_path / "other"
    other.mkdir()
    design_contract.write(other / "design.json", cylinder_grid(other, n_members=3, radius=4.0))
    with pytest.raises(EggValueError, match="made for another design.*egg deploy tags"):
        load_target(other / "design.json", tag_map_path=tmp_path / "tags.json")
    assert load_target(tmp_path / "design.json", tag_map_path=tmp_path / "tags.json").tag_of == tag_map.tags
    png = cv2.imread(str(tmp_path / "tags_p1.png"), cv2.IMREAD_GRAYSCALE)
    dets = TagDetector("opencv").detect(png)
    assert sorted(d.tag for d in dets) == list(range(6))  # 2 x 3 tags of 60 mm cells per A4 page
    px_expected = 40 / 25.4 * 300  # 40 mm at 300 dpi
    for d in dets:
        assert d.side_px == pytest.approx(px_expected, rel=0.01)


def test_size_advice_follows_the_40_px_rule():
    hfov = math.radians(69)
    s = recommend_tag_size(3.0, 4000, hfov)
    assert tag_pixels(s, 3.0, 4000, hfov) >= 40 > tag_pixels(s - 0.005, 3.0, 4000, hfov)
    assert round(s * 1000) % 5 == 0


def test_too_many_nodes_for_36h11_is_refused(tmp_path):
    design = cylinder_grid(tmp_path, n_members=25, points=3, mesh_n=5)  # 625 connections > 587 tags
    with pytest.raises(EggValueError, match="587"):
        write_tag_sheets(design, 0.04, tmp_path / "t.pdf")


def test_board_and_calibration_recover_the_camera(tmp_path):
    spec = BoardSpec()
    paths = write_board_pages(spec, tmp_path / "board.pdf")
    assert json.loads(paths[-1].read_text())["dictionary"] == "DICT_5X5_100"
    assert tags_contract.read_board(paths[-1]) == spec
    tex = board_image(spec).astype(np.float32) / 255
    tex = cv2.copyMakeBorder(tex, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=1.0)  # white paper margin
    w_m = (spec.squares_x + 1) * spec.square
    h_m = (spec.squares_y + 1) * spec.square
    K = np.array([[820.0, 0, 405.0], [0, 820.0, 296.0], [0, 0, 1]])
    truth = CameraModel(K, [-0.12, 0.05, 0.001, -0.0008, 0.0], (800, 600))
    rng = np.random.default_rng(3)
    images = []
    for k in range(8):
        a = 2 * math.pi * k / 8
        eye = np.array([0.12 * math.cos(a), 0.1 * math.sin(a), 0.0]) + np.array([0, 0, 0.32 + 0.04 * (k % 3)])
        eye = eye + np.array([0.15 * math.cos(a), 0.12 * math.sin(a), 0])
        # the board towards each corner of the image in turn (coverage), at changing tilts
        aim = np.array([0.1 * (1 if k % 2 else -1), 0.075 * (1 if k % 4 > 1 else -1), 0.0])
        R, t = look_at(eye, aim + rng.normal(0, 0.02, 3), up=(0, 1, 0))
        board = Patch(tex, (w_m, h_m), np.zeros(3), np.eye(3))
        images.append((f"b{k}", render([board], truth, R, t, supersample=2, blur_sigma=0.6, rng=rng)))
    cam, notes = calibrate(images, spec)
    assert cam.rms_px < 0.5
    assert cam.K[0, 0] == pytest.approx(820, rel=0.01) and cam.K[1, 1] == pytest.approx(820, rel=0.01)
    assert cam.K[0, 2] == pytest.approx(405, abs=5) and cam.K[1, 2] == pytest.approx(296, abs=5)
    assert cam.dist[0] == pytest.approx(-0.12, abs=0.03)
    camera_contract.write(tmp_path / "camera.json", cam)
    again = camera_contract.read(tmp_path / "camera.json")
    assert np.allclose(again.K, cam.K) and again.image_size == (800, 600)
    assert again.views == 8 - len(notes) and tags_contract.board_from_dict(again.board) == spec
    # too few usable photos (two good ones and an unreadable one) are refused
    with pytest.raises(EggValueError, match="only 2 photos"):
        calibrate(images[:2] + [("x", None)], spec)


def test_calibration_refuses_a_large_reprojection_error():
    spec = BoardSpec()
    tex = board_image(spec).astype(np.float32) / 255
    tex = cv2.copyMakeBorder(tex, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=1.0)
    K = np.array([[820.0, 0, 399.5], [0, 820.0, 299.5], [0, 0, 1]])
    truth = CameraModel(K, [0, 0, 0, 0, 0], (800, 600))
    rng = np.random.default_rng(4)
    images = []
    for k in range(6):
        a = 2 * math.pi * k / 6
        R, t = look_at([0.2 * math.cos(a), 0.15 * math.sin(a), 0.33], [0, 0, 0], up=(0, 1, 0))
        img = render([Patch(tex, ((spec.squares_x + 1) * spec.square, (spec.squares_y + 1) * spec.square),
                            np.zeros(3), np.eye(3))], truth, R, t, supersample=2, rng=rng)
        # a "bent board": shear the photo's right half so corners stop fitting one plane
        h, w = img.shape
        mapx, mapy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
        mapy += (np.maximum(mapx - w / 2, 0) / w * 12.0 * (1 if k % 2 else -1)).astype(np.float32)
        images.append((f"b{k}", cv2.remap(img, mapx, mapy, cv2.INTER_LINEAR)))
    with pytest.raises(EggValueError, match="refusing this calibration"):
        calibrate(images, spec, max_rms_px=0.5)


def _board_photos(spec, aims, tilt=0.2, straight=False):
    tex = board_image(spec).astype(np.float32) / 255
    tex = cv2.copyMakeBorder(tex, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=1.0)
    truth = CameraModel(np.array([[820.0, 0, 399.5], [0, 820.0, 299.5], [0, 0, 1]]), [0, 0, 0, 0, 0], (800, 600))
    rng = np.random.default_rng(5)
    out = []
    for k, aim in enumerate(aims):
        a = 2 * math.pi * k / len(aims)
        if straight:  # the camera moved sideways, never turned: every view parallel to the board
            R, t = look_at([-aim[0], -aim[1], 0.4], [-aim[0], -aim[1], 0.0], up=(0, 1, 0))
        else:
            R, t = look_at([tilt * math.cos(a), 0.75 * tilt * math.sin(a), 0.4], aim, up=(0, 1, 0))
        board = Patch(tex, ((spec.squares_x + 1) * spec.square, (spec.squares_y + 1) * spec.square), np.zeros(3),
                      np.eye(3))
        out.append((f"b{k}", render([board], truth, R, t, supersample=2, rng=rng)))
    return out


def test_issue15_calibration_checks_coverage_spread_and_the_board_file():
    spec = BoardSpec()
    # the board only in the middle of the image: the corners would be guessed -> refused, named
    middle = _board_photos(spec, [[0, 0, 0]] * 6)
    with pytest.raises(EggValueError, match="never reached the top-left, top-right, bottom-left, bottom-right corner"):
        calibrate(middle, spec)
    # photos of another board than the board file describes: an error, not a fall-back
    other = tags_contract.board_from_dict({"squares_x": 5, "squares_y": 4, "square": 0.05, "marker": 0.04,
                                           "dictionary": "DICT_4X4_50"}, "b")
    with pytest.raises(EggValueError, match="show board markers but not the 5 x 4 board"):
        calibrate(middle, other)
    # every view straight on (no tilt): refused, with what to do
    corners = [[0.1 * (1 if k % 2 else -1), 0.075 * (1 if k % 4 > 1 else -1), 0.0] for k in range(6)]
    flat = _board_photos(spec, corners, straight=True)
    with pytest.raises(EggValueError, match="same way in every photo.*tilt it"):
        calibrate(flat, spec)
