"""Every bad input gets a clear message, and the nodes that can be measured are still reported."""

import dataclasses
import json

import cv2
import numpy as np
import pytest

from deploy_assist import synthetic as S
from deploy_assist.check import Photo, check, read_photo
from deploy_assist.render import tag_patch
from deploy_assist.targets import target_from_design
from egg.cli import main
from egg.contracts import design as design_contract
from egg.contracts.design import cylinder_grid

TAG, TOL = 0.05, 0.01


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    # 4 x 4 nodes 0.23 m apart on a cylinder, a diamond reaching 0.5 m from the centre
    design = cylinder_grid(tmp_path_factory.mktemp("design"), n_members=4, width=0.7, radius=1.5)
    scene = S.deployed_scene(design, tag_size=TAG)
    # a stray tag (id 300, not in the design) and a second copy of tag 5 lying beside the grid
    R = np.eye(3)
    scene.patches.append(tag_patch(300, TAG, [0.35, 0.35, -0.04], R))
    scene.patches.append(tag_patch(5, TAG, [-0.35, 0.35, -0.04], R))
    cam = S.phone_camera(1000, 750)
    poses = S.viewpoints(4, [0, 0, 0], 1.3, elevation_deg=65)
    return design, scene, cam, S.photos(scene, cam, poses)


def test_bad_photos_and_bad_tags_are_listed_with_reasons(site, tmp_path):
    design, scene, cam, images = site
    bad = tmp_path / "bad.jpg"
    bad.write_text("not an image")
    blank = np.full((750, 1000), 120, np.uint8)
    photos = [Photo(f"p{i}.jpg", im) for i, im in enumerate(images)]
    photos += [read_photo(bad), read_photo(tmp_path / "nope.jpg"), Photo("blank.jpg", blank)]
    res = check(photos, target_from_design(design), cam, tag_size=TAG, tolerance=TOL)
    assert res.tag_offset == design.lamella.thickness / 2  # the default: tag on top of the lamella
    notes = {p.name: p.note for p in res.photos}
    assert "cannot read" in notes["bad.jpg"]
    assert "not found" in notes["nope.jpg"]
    assert "no tags found" in notes["blank.jpg"]
    reasons = {(r["tag"], r["reason"].split(";")[0]) for r in res.rejected}
    assert any(t == 300 and "not in the design" in why for t, why in reasons)
    assert any(t == 5 and "same tag id" in why for t, why in reasons)
    # every other node is still measured, within tolerance (nothing was displaced)
    for c, r in res.nodes.items():
        if c == 5:
            assert r.verdict(TOL) == "unmeasured" and "same tag id" in r.reason
        else:
            assert r.verdict(TOL) == "ok", (c, r.reason)


def test_too_few_views_and_missing_tags(site):
    design, scene, cam, images = site
    # keep only two photos and hide tag 0 from one of them: seen once -> rejected, not guessed
    imgs = [images[0].copy(), images[1]]
    target = target_from_design(design)
    probe = check([Photo("a", imgs[0])], target, cam, tag_size=TAG)
    corners = probe.photos[0].used[0]
    cv2.fillConvexPoly(imgs[0], np.round(corners).astype(np.int32), 120)
    photos = [Photo("a", imgs[0]), Photo("b", imgs[1])]
    res = check(photos, target, cam, tag_size=TAG, tolerance=TOL, min_views=2)
    assert res.nodes[0].verdict(TOL) == "unmeasured"
    assert any(r["tag"] == 0 and "only 1" in r["reason"] for r in res.rejected)
    measured = [r for r in res.nodes.values() if r.measured is not None]
    assert len(measured) >= 8
    # by default it is measured from its one view and kept only if that view pins it to 2 mm
    res1 = check(photos, target, cam, tag_size=TAG, tolerance=TOL)
    est = res1.reconstruction.tags.get(0)
    assert est is None and res1.nodes[0].verdict(TOL) == "unmeasured"
    assert any(r["tag"] == 0 and "only known to +-" in r["reason"] for r in res1.rejected)
    # accepting any single view: measured, flagged, with a larger uncertainty than the others
    res2 = check(photos, target, cam, tag_size=TAG, tolerance=TOL, single_view_max_sigma=1.0)
    r0 = res2.nodes[0]
    assert r0.views == 1 and "only 1 photo" in r0.reason and r0.uncertainty > 0.002
    others = [r.uncertainty for c, r in res2.nodes.items() if r.views >= 2]
    assert r0.uncertainty > 3 * np.median(others)
    assert any("only one photo" in n for n in res2.notes)
    # a node no photo shows is listed as missing
    design2 = dataclasses.replace(design, connections=design.connections + (
        dataclasses.replace(design.connections[0], id=99),))
    res2 = check([Photo("a", images[0]), Photo("b", images[1])], target_from_design(design2), cam, tag_size=TAG)
    assert [m["tag"] for m in res2.missing] == [99]


def test_cli_without_calibration_still_reports_and_bad_design_exits_2(site, tmp_path, capsys):
    design, scene, cam, images = site
    design_contract.write(tmp_path / "design.json", design)
    paths = []
    for i, im in enumerate(images):
        p = tmp_path / f"p{i}.png"
        cv2.imwrite(str(p), im)
        paths.append(str(p))
    out = tmp_path / "rep"
    rc = main(["deploy", "check", *paths, "--design", str(tmp_path / "design.json"), "--tag-size", "50mm",
               "--out", str(out)])
    assert rc in (0, 1)
    err = capsys.readouterr().err
    assert "no camera calibration" in err
    doc = json.loads((out / "report.json").read_text())
    assert doc["schema"] == "egg.deploy/1" and doc["camera"]["nominal"] is True
    assert doc["summary"]["ok"] + doc["summary"]["off"] >= 10
    assert any("No camera calibration" in n for n in doc["warnings"])
    # a camera file named on the command line that is not there is an error, and nothing is written
    rc = main(["deploy", "check", *paths, "--design", str(tmp_path / "design.json"), "--camera",
               str(tmp_path / "none.json"), "--tag-size", "50mm", "--out", str(tmp_path / "rep1")])
    assert rc == 2 and "none.json: no such file" in capsys.readouterr().err
    assert not (tmp_path / "rep1").exists()
    (tmp_path / "broken.json").write_text("{")
    rc = main(["deploy", "check", *paths, "--design", str(tmp_path / "broken.json"), "--tag-size", "50mm",
               "--out", str(tmp_path / "rep2")])
    assert rc == 2 and "not valid JSON" in capsys.readouterr().err
    assert not (tmp_path / "rep2").exists()


def test_deploy_command_disables_itself_without_opencv(monkeypatch, capsys):
    import argparse
    import importlib.util

    from deploy_assist import cli

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "cv2" else real(name, *a))
    parser = argparse.ArgumentParser(prog="egg")
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["deploy"])
    from egg.errors import EggError

    with pytest.raises(EggError, match="opencv-contrib-python-headless"):
        args.func(args)
