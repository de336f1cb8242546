"""Deployment-check benchmark: 12-megapixel synthetic site photos.

Figures printed:
- corner bias and RMS of each corner backend on rendered tags (the measured inward bias of
  OpenCV's contour corners, and what the edge refit leaves);
- detection time per 12 MP photo (target < 1 s), per backend;
- bundle adjustment time for 150 nodes and 8 photos (target < 5 s);
- accuracy on a 2.2 x 2.2 m grid on a cylinder (12 x 12 = 144 nodes, 0.2 m apart, 0.33 m sag;
  egg.contracts.design.cylinder_grid) photographed from 8 (and 6) viewpoints at 4000 x 3000 px
  with 40 mm tags: RMS node deviation error (target <= 2 mm) and verdicts of the nodes whose true
  deviation is clear of the tolerance by more than 2 mm.

- issue 15 (``--issue15``): the same site with 2, 3, 4, 8 or all supports visible (the other
  supports' tags dropped from the detections), 3 or 8 views, 40 mm tags from 2.6 m and 25 mm
  tags from 1.9 m, and a camera.json that is exact, 5 % off in focal length, 0.15 off in k1, or
  both: RMS node error, whether the registration is sound, verdicts against the truth (wrong =
  "ok" with a true deviation over the tolerance or "off" under it), verdict counts, and whether
  the pushes of the off nodes bring them within tolerance.

Run: python benchmarks/bench_deploy.py [--views 8 6] [--save DIR] [--pavilion DIR] [--issue15]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from deploy_assist import synthetic as S
from deploy_assist.check import Photo, check
from deploy_assist.detection import TagDetector
from deploy_assist.targets import target_from_design
from egg.contracts import design as design_contract
from egg.contracts.design import cylinder_grid

TOL = 0.01


def make_site(seed: int = 7):
    rng = np.random.default_rng(seed)
    design = cylinder_grid(tempfile.mkdtemp(prefix="bench-deploy-"), n_members=12, width=2.2, radius=3.5,
                           thickness=0.003, lamella_width=0.05)
    supports = {s.connection for s in design.supports}
    disp = {}
    for c in design.connections:
        if c.id in supports:
            continue
        # random errors along and across the surface; a few clearly off nodes and a wrong-way bump
        disp[c.id] = rng.normal(0, 0.004, 3) + c.normal * rng.normal(0, 0.006)
    for cid in (52, 53, 65):  # neighbours along member 4 and across to member 5
        disp[cid] = disp.get(cid, 0) + 0.035 * design.connection_by_id[cid].normal
    disp[100] = disp.get(100, 0) + np.array([0.0, 0.025, 0.0])
    scene = S.deployed_scene(design, disp, tag_size=0.04, tag_offset=0.004, tilt_sigma=0.03, rng=rng)
    return design, disp, scene


def pavilion(out: Path) -> None:
    """The real layout of the built-in pavilion (SCF 2020 desktop model, 0.85 x 0.57 m) from
    `egg layout` (the library call), 16 mm tags, a 12 mm wrong-way dip of three neighbours, 6 photos from 0.95 m."""
    from egg.pipeline import run_layout

    out.mkdir(parents=True, exist_ok=True)
    design_path = out / "design.json"
    if not design_path.is_file():
        run_layout("example:pavilion", out=design_path)  # what `egg layout example:pavilion` does
    design = design_contract.read(design_path)
    rng = np.random.default_rng(0)
    supports = {s.connection for s in design.supports}
    disp = {c.id: rng.normal(0, 0.0015, 3) for c in design.connections if c.id not in supports}
    inner = [c.id for c in design.connections if not c.boundary]
    mid = inner[len(inner) // 2]
    member = next(m.connections for m in design.members if mid in m.connections)
    k = member.index(mid)
    for g in member[k - 1:k + 2]:
        disp[g] = disp.get(g, 0) - 0.012 * design.connection_by_id[g].normal
    scene = S.deployed_scene(design, disp, tag_size=0.016)
    cam = S.phone_camera()
    poses = S.viewpoints(6, scene.nodes.mean(axis=0), 0.95, elevation_deg=60)
    t = time.perf_counter()
    images = S.photos(scene, cam, poses)
    print(f"pavilion: {len(design.connections)} nodes, rendered 6 photos in {time.perf_counter() - t:.0f} s")
    t = time.perf_counter()
    res = check([Photo(f"p{i}", im) for i, im in enumerate(images)], target_from_design(design), cam,
                tag_size=0.016, tolerance=0.005)
    errs = [np.linalg.norm(r.deviation - disp.get(c, np.zeros(3))) for c, r in res.nodes.items() if r.measured is not None]
    print(f"  check {time.perf_counter() - t:.1f} s; RMS node error {np.sqrt(np.mean(np.square(errs))) * 1000:.2f} mm; "
          f"{len(errs)}/{len(res.nodes)} measured; first action: {res.actions[0]['text'] if res.actions else '-'}")


def issue15(views=(3, 8)) -> None:
    """The issue-15 matrix (module docstring); one line per case."""
    import dataclasses

    design, disp, scene = make_site()
    truth_cam = S.phone_camera()
    supports = [s.connection for s in design.supports]
    target = target_from_design(design)
    det = TagDetector("opencv")
    cams = {"exact": truth_cam,
            "f+5%": dataclasses.replace(truth_cam, K=truth_cam.K * [[1.05, 1, 1], [1, 1.05, 1], [1, 1, 1]]),
            "k1-0.15": dataclasses.replace(truth_cam, dist=np.asarray(truth_cam.dist) + [-0.15, 0, 0, 0, 0])}
    cams["both"] = dataclasses.replace(cams["f+5%"], dist=cams["k1-0.15"].dist)
    for tag, distance in ((0.04, 2.6), (0.025, 1.9)):
        design, disp, scene = make_site()
        scene = S.deployed_scene(design, disp, tag_size=tag, tag_offset=0.004, tilt_sigma=0.03,
                                 rng=np.random.default_rng(7))
        poses = S.viewpoints(max(views), scene.nodes.mean(axis=0), distance, elevation_deg=55)
        t = time.perf_counter()
        images = S.photos(scene, truth_cam, poses, blur_sigma=0.9, noise_sigma=0.015)
        dets = [det.detect(im) for im in images]
        print(f"issue 15: {tag * 1000:.0f} mm tags from {distance} m, {len(images)} photos rendered and searched in "
              f"{time.perf_counter() - t:.0f} s")
        for nv in views:
            for n_sup in (2, 3, 4, 8, len(supports)):
                keep = set(supports[:: max(1, len(supports) // n_sup)][:n_sup])
                hide = set(supports) - keep
                for name, cam in cams.items():
                    photos = [Photo(f"site{i}", images[i], [d for d in dets[i] if d.tag not in hide])
                              for i in range(nv)]
                    t = time.perf_counter()
                    res = check(photos, target, cam, tag_size=tag, tag_offset=0.004, tolerance=TOL, detector=det)
                    dt = time.perf_counter() - t
                    errs, wrong, pushed, counts = [], 0, [0, 0], {}
                    for c, r in res.nodes.items():
                        v = r.verdict(TOL)
                        counts[v] = counts.get(v, 0) + 1
                        if r.measured is None:
                            continue
                        truth = np.asarray(disp.get(c, np.zeros(3)))
                        errs.append(np.linalg.norm(r.deviation - truth))
                        d = np.linalg.norm(truth)
                        wrong += (v == "ok" and d > TOL) or (v == "off" and d < TOL)
                        if v == "off":
                            pushed[0] += np.linalg.norm(truth + r.push) < TOL
                            pushed[1] += 1
                    reg = res.registration
                    cal = res.reconstruction.calibration or {}
                    print(f"  {nv} views, {n_sup:2d} supports, camera {name:<8}: RMS {np.sqrt(np.mean(np.square(errs))) * 1000:5.2f} mm, "
                          f"{'sound' if reg.sound else 'WEAK '}, wrong verdicts {wrong}, "
                          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                          + f"; pushes fix {pushed[0]}/{pushed[1]}; reproj {res.reconstruction.rms_px:.2f} px; "
                          f"focal {cal.get('focal', 0) / truth_cam.K[0, 0] - 1:+.2%}, k1 {cal.get('k1', 0):+.3f}; "
                          f"{dt:.1f} s; top: {(res.warnings or ['-'])[0][:60]}")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--views", type=int, nargs="+", default=[8, 6])
    ap.add_argument("--save", type=Path)
    ap.add_argument("--distance", type=float, default=2.6, help="camera distance from the grid centre (m)")
    ap.add_argument("--elevation", type=float, default=55.0, help="camera elevation (deg)")
    ap.add_argument("--blur", type=float, default=0.9, help="Gaussian PSF sigma (px)")
    ap.add_argument("--noise", type=float, default=0.015, help="sensor noise sigma (fraction of full scale)")
    ap.add_argument("--backends", nargs="+", default=["opencv", "pupil"])
    ap.add_argument("--pavilion", type=Path, metavar="DIR",
                    help="also run the real pavilion layout (egg layout example:pavilion) in DIR")
    ap.add_argument("--issue15", action="store_true", help="only the issue-15 matrix (few supports, wrong camera)")
    args = ap.parse_args()
    if args.issue15:
        issue15()
        return 0
    if args.pavilion:
        pavilion(args.pavilion)
    print("corner bias (rendered tags, mean inward px / RMS px / found of 24):")
    for backend, refine in (("opencv", False), ("opencv", True), ("pupil", True)):
        try:
            det = TagDetector(backend, refine_edges=refine)
        except Exception as exc:
            print(f"  {backend}: skipped ({exc})")
            continue
        name = backend + (" + edge refit" if backend == "opencv" and refine else " contour" if backend == "opencv" else "")
        cells = []
        for side, blur in ((28, 1.0), (40, 0.8), (40, 1.5), (60, 1.0)):
            b, r, n = S.corner_bias(det, side, blur)
            cells.append(f"{side}px/blur {blur}: {b:+.3f} / {r:.3f} / {n}")
        print(f"  {name:<22} " + "; ".join(cells))
    design, disp, scene = make_site()
    cam = S.phone_camera()
    target = target_from_design(design)
    poses = S.viewpoints(max(args.views), scene.nodes.mean(axis=0), args.distance, elevation_deg=args.elevation)
    t0 = time.perf_counter()
    images = S.photos(scene, cam, poses, blur_sigma=args.blur, noise_sigma=args.noise)
    print(f"rendered {len(images)} photos of {cam.image_size[0]}x{cam.image_size[1]} in {time.perf_counter() - t0:.1f} s")
    if args.save:
        import cv2

        args.save.mkdir(parents=True, exist_ok=True)
        for i, im in enumerate(images):
            cv2.imwrite(str(args.save / f"site{i}.jpg"), im, [cv2.IMWRITE_JPEG_QUALITY, 95])
    for backend in args.backends:
        try:
            det = TagDetector(backend)
        except Exception as exc:  # pupil-apriltags not installed
            print(f"{backend}: skipped ({exc})")
            continue
        times, counts = [], []
        for im in images:
            t = time.perf_counter()
            counts.append(len(det.detect(im)))
            times.append(time.perf_counter() - t)
        print(f"detection [{backend}]: {np.mean(times):.2f} s per 12 MP photo (max {max(times):.2f}; target < 1 s), "
              f"{np.mean(counts):.0f} tags per photo")
        for nv in args.views:
            photos = [Photo(f"site{i}", im) for i, im in enumerate(images[:nv])]
            t = time.perf_counter()
            res = check(photos, target, cam, tag_size=0.04, tag_offset=0.004, tolerance=TOL, detector=det)
            total = time.perf_counter() - t
            errs, sig, right, clear, unmeasured = [], [], 0, 0, 0
            for c, r in res.nodes.items():
                truth = np.asarray(disp.get(c, np.zeros(3)))
                if r.measured is None:
                    unmeasured += 1
                    continue
                errs.append(np.linalg.norm(r.deviation - truth))
                sig.append(r.uncertainty)
                dist = np.linalg.norm(truth)
                if abs(dist - TOL) > 0.002:
                    clear += 1
                    right += r.verdict(TOL) == ("off" if dist > TOL else "ok")
            rms = float(np.sqrt(np.mean(np.square(errs)))) * 1000
            print(f"  {nv} views [{backend}]: bundle adjustment {res.reconstruction.seconds:.2f} s for "
                  f"{len(res.reconstruction.tags)} tags (target < 5 s), whole check {total:.1f} s; "
                  f"RMS node error {rms:.2f} mm (max {max(errs) * 1000:.2f}; target <= 2 mm); "
                  f"verdicts right {right}/{clear} clear nodes; unmeasured {unmeasured}; "
                  f"reprojection {res.reconstruction.rms_px:.2f} px; stated uncertainty RMS "
                  f"{np.sqrt(np.mean(np.square(sig))) * 1000:.2f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
