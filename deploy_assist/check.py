"""The deployment check: photos + target + camera -> per-node deviations and verdicts.

Pipeline: read photos -> detect tags -> sort out bad input (unreadable photo, no tags, tag id not
in the design, the same id twice in one photo) -> reconstruct tag poses (bundle adjustment, or
the single-photo quick mode) -> nodes behind the tags -> register on the supports -> compare.
Nothing here stops at the first problem: every problem becomes a note, a ``missing`` or a
``rejected`` entry, and every node that can be measured is still reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from egg.contracts import camera as camera_contract
from egg.contracts.camera import CameraModel
from egg.errors import EggValueError
from egg.progress import Progress, report
from egg.tolerances import tol

from .comparison import COMPASS, UP, NodeResult, actions, bumps
from .detection import Detection, TagDetector
from .reconstruction import Reconstruction, reconstruct
from .registration import Registration, register, relative_cov
from .targets import Target

#: the photo size assumed for a nominal camera when no photo could be read (px)
NOMINAL_SIZE = (4000, 3000)


@dataclass
class Photo:
    name: str
    image: np.ndarray | None  # BGR or grey uint8; None when unreadable
    detections: list[Detection] = field(default_factory=list)
    used: dict[int, np.ndarray] = field(default_factory=dict)  # tag -> corners kept
    note: str = ""


@dataclass
class CheckResult:
    target: Target
    camera: CameraModel
    photos: list[Photo]
    reconstruction: Reconstruction | None
    registration: Registration | None
    nodes: dict[int, NodeResult]
    missing: list[dict]
    rejected: list[dict]
    bumps: list[dict]
    actions: list[dict]
    tolerance: float
    tag_size: float
    tag_offset: float
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    site_frame: dict | None = None
    pushes: bool = True  # False: the report gives no push (watch, before the registration is sound)


def read_photo(path: str | Path) -> Photo:
    """Read one photo; an unreadable file becomes a Photo with a note instead of an error."""
    import cv2

    path = Path(path)
    if not path.is_file():
        return Photo(path.name, None, note="file not found; check the path")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        return Photo(path.name, None, note="cannot read this image (not a JPEG/PNG/TIFF, or damaged); re-export it")
    return Photo(path.name, image)


def unique_name(path: Path, taken: set[str]) -> str:
    """The photo's file name, or - when another photo has it already - its name with its
    folder (``site2/a.jpg``), then numbered; added to ``taken``."""
    path = Path(path)
    name = path.name
    if name in taken:
        name = f"{path.parent.name}/{path.name}" if path.parent.name else name
    base, k = name, 1
    while name in taken:
        k += 1
        name = f"{base} ({k})"
    taken.add(name)
    return name


def camera_for_photos(photos: list[Photo], camera: CameraModel | None) -> tuple[CameraModel, tuple | None, list[str]]:
    """The camera for these photos, their most common size (w, h) px (None: no photo readable)
    and notes: a nominal camera without a calibration, a calibration rescaled to the photos.
    A calibration of another aspect ratio is a one-line error."""
    sizes = [ph.image.shape[1::-1] for ph in photos if ph.image is not None]
    size = max(set(sizes), key=sizes.count) if sizes else None  # the most common photo size
    notes = []
    if camera is None:  # no calibration: a nominal phone camera, clearly flagged
        camera = camera_contract.nominal(size or NOMINAL_SIZE)
        notes.append("No camera calibration: assumed a 69 deg field of view and no lens distortion; "
                     "deviations are approximate - calibrate the camera with `egg deploy calibrate`")
    if size is None or tuple(camera.image_size) == size:
        return camera, size, notes
    notes.append(f"calibration was made at {camera.image_size[0]}x{camera.image_size[1]}; "
                 f"scaled to the photos' {size[0]}x{size[1]}")
    return camera.scaled_to(size), size, notes


def check(photos: list[Photo], target: Target, camera: CameraModel | None, *, tag_size: float,
          tag_offset: float | None = None,
          tolerance: float = tol.deploy_node, detector: TagDetector | None = None, min_views: int = 1,
          scale: bool = True, single_view_max_sigma: float = tol.deploy_single_view_sigma,
          progress: Progress | None = None) -> CheckResult:
    """Run the whole check. Lengths in metres. ``photos`` as from :func:`read_photo`.
    ``min_views``: photos needed per node; with the default 1 a node seen in one photo only (of
    several) is measured from that view inside the bundle adjustment, and kept (flagged) only if
    its single-view uncertainty is below ``single_view_max_sigma`` (m); 2 rejects all such nodes.
    (On 12 MP benchmark photos with 25-35 px tags, single-view nodes were off by 1-12 mm.)
    ``scale``: let the registration on (>= 4) supports fit one scale factor (see registration).
    ``tag_offset`` (tag centre -> node along the tag normal) defaults to half the design's lamella
    thickness: the tag lies on the top lamella, the node is mid-way through it (paper ~0.1 mm
    neglected)."""
    if not tag_size > 0:
        raise EggValueError("the tag size must be positive; pass the printed black-square side, e.g. --tag-size 40mm")
    if not tolerance > 0:
        raise EggValueError("the tolerance must be positive; pass the allowed node deviation, e.g. --tolerance 10mm")
    detector = detector or TagDetector("opencv")
    if tag_offset is None:
        tag_offset = target.thickness / 2
    node_of_tag = target.node_of_tag
    rejected: list[dict] = []
    cam, size, notes = camera_for_photos(photos, camera)
    for k, ph in enumerate(photos):
        report(progress, "detecting tags", k, len(photos))
        if ph.image is None:
            continue
        h, w = ph.image.shape[:2]
        if (w, h) != size:
            ph.note = f"photo is {w}x{h} but the others are {size[0]}x{size[1]}; take all photos in one mode"
            continue
        if not ph.detections:  # watch() passes frames it has already searched
            ph.detections = detector.detect(ph.image)
        ph.used = {}
        if not ph.detections:
            ph.note = ("no tags found; check focus and light, and that tags are at least ~40 px wide "
                       "(move closer or print bigger tags)")
            continue
        counts: dict[int, int] = {}
        for d in ph.detections:
            counts[d.tag] = counts.get(d.tag, 0) + 1
        for d in ph.detections:
            if d.tag not in node_of_tag:
                rejected.append({"tag": d.tag, "photo": ph.name,
                                 "reason": "tag id is not in the design (a tag from another sheet?); remove it or "
                                           "pass the tag map written by `egg deploy tags`"})
            elif counts[d.tag] > 1:
                rejected.append({"tag": d.tag, "photo": ph.name,
                                 "reason": f"the same tag id appears {counts[d.tag]} times in this photo; "
                                           "a tag was printed twice - replace the wrong copy"})
            else:
                ph.used[d.tag] = d.corners
    report(progress, "detecting tags", len(photos), len(photos))
    # a tag id printed twice is ambiguous in every photo, also where only one copy shows
    doubled = {r["tag"] for r in rejected if "same tag id" in r["reason"]}
    for ph in photos:
        for t in sorted(doubled & set(ph.used)):
            del ph.used[t]
            rejected.append({"tag": t, "photo": ph.name, "reason": "this tag id appears twice in another photo, so "
                                                                 "this copy is ambiguous; replace the wrong copy"})
    usable = [ph for ph in photos if ph.used]
    index = target.index()
    design_centres, design_normals = {}, {}
    for c, t in target.tag_of.items():
        if c in index:
            n = target.normals[index[c]]
            design_centres[t] = target.points[index[c]] + tag_offset * n
            design_normals[t] = n
    recon = None
    if usable:
        recon = reconstruct([ph.used for ph in usable], cam, design_centres, design_normals, tag_size, tag_offset,
                            min_views=min_views, photo_names=[ph.name for ph in usable], progress=progress)
        rejected += recon.rejected
        for n in recon.photo_notes:
            for ph in usable:
                if ph.name == n["photo"]:
                    ph.note = n["reason"]
        if recon.mode == "single-photo":
            notes.append("Single photo (quick mode): each tag's pose comes from one view, so depth errors grow "
                         "with distance squared; take 6-8 photos from around the grid for mm accuracy")
    shape_sigma = relative_sigmas(recon)
    if recon is not None and recon.mode == "bundle":
        for t, e in list(recon.tags.items()):  # one view is kept only where it is precise on its own
            if e.views == 1 and shape_sigma.get(t, e.sigma) > single_view_max_sigma:
                rejected.append({"tag": t, "photo": e.photos[0] if e.photos else "", "reason": (
                    f"seen in only 1 photo, and from that view alone it is only known to +-{shape_sigma.get(t, e.sigma) * 1000:.0f} mm; "
                    "take another photo that shows it")})
                del recon.tags[t]
    measured = {node_of_tag[t]: e.node for t, e in (recon.tags.items() if recon else []) if t in node_of_tag}
    target_pts = {int(c): target.points[k] for k, c in enumerate(target.ids)}
    variances = {node_of_tag[t]: shape_sigma.get(t, e.sigma) ** 2 / 3 for t, e in (recon.tags.items() if recon else [])
                 if t in node_of_tag}
    reg = None
    if measured:
        reg = register(measured, target_pts, target.supports, inlier_tol=max(tolerance, tol.deploy_inlier_min),
                       with_scale=scale, variances=variances, tolerance=tolerance)
        if reg.note:
            notes.append(reg.note)
    reg_sigma = registered_sigmas(recon, reg, target) if reg is not None and reg.method != "none" else {}
    nodes: dict[int, NodeResult] = {}
    seen_tags = {d.tag for ph in photos for d in ph.detections}
    missing = []
    rejected_tags = {r["tag"] for r in rejected}
    for k, c in enumerate(target.ids):
        c = int(c)
        t = target.tag_of[c]
        r = NodeResult(c, t, target.points[k], target.normals[k])
        est = recon.tags.get(t) if recon else None
        if est is not None and reg is not None and reg.method != "none":
            r.measured = reg.apply(est.node[None])[0]
            r.uncertainty = reg_sigma.get(t, float(np.hypot(est.sigma * reg.scale, reg.point_sigma(target.points[k:k + 1])[0])))
            r.views = est.views
        elif t not in seen_tags:
            r.reason = "tag not seen in any photo"
            missing.append({"tag": t, "connection": c, "reason": "not seen in any photo; photograph this node"})
        elif t in rejected_tags:
            r.reason = "; ".join(sorted({x["reason"] for x in rejected if x["tag"] == t}))
        elif reg is None or reg.method == "none":
            r.reason = "measured, but the measurement could not be placed in the target frame"
        else:
            r.reason = "seen, but not in a usable photo"
        nodes[c] = r
    if recon is not None and recon.mode == "bundle":
        weak = sorted(c for c, r in nodes.items() if r.measured is not None and r.views == 1)
        for c in weak:
            nodes[c].reason = ("seen in only 1 photo: measured from that view alone, so less accurate; "
                               "take another photo that shows it")
        if weak:
            notes.append(f"{len(weak)} node(s) seen in only one photo ({', '.join(map(str, weak[:20]))}"
                         f"{', ...' if len(weak) > 20 else ''}) were measured from that view alone, with a larger "
                         "uncertainty; take more photos that show them")
    groups = bumps(nodes, target.neighbours, tolerance)
    acts = actions(nodes, target.neighbours, tolerance, groups)
    if not usable:
        notes.append("no photo gave usable tags; nothing could be measured")
    warnings = top_warnings(target, recon, reg, nodes, notes)
    notes = [n for n in notes if n not in warnings]
    return CheckResult(target, cam, photos, recon, reg, nodes, missing, rejected, groups, acts, tolerance,
                       tag_size, tag_offset, notes, warnings, site_frame(target))


def relative_sigmas(recon: Reconstruction | None) -> dict[int, float]:
    """Tag id -> 1-sigma (m, sqrt(trace)) of each tag centre relative to the whole reconstruction
    (its similarity gauge removed by a fit on all tags, :func:`registration.relative_cov`): how well
    the photos fix the tag within the grid, whatever fixes the grid."""
    if recon is None or recon.position_cov is None or not recon.cov_tags:
        return {}
    centres = np.array([recon.tags[t].centre if t in recon.tags else np.zeros(3) for t in recon.cov_tags])
    known = np.array([t in recon.tags for t in recon.cov_tags])
    if known.sum() < 3:
        return {}
    rel = relative_cov(recon.position_cov, centres, np.flatnonzero(known), np.ones(int(known.sum())), True)
    return {t: float(np.sqrt(max(np.trace(rel[k]), 0.0))) for k, t in enumerate(recon.cov_tags) if t in recon.tags}


def registered_sigmas(recon: Reconstruction | None, reg: Registration, target: Target) -> dict[int, float]:
    """Tag id -> 1-sigma (m, sqrt(trace)) of the registered node: the measurement error left after
    the registration's fit (:func:`registration.relative_cov` with the registration's points and
    weights) plus the registration's own uncertainty at the node (the scatter of the points it
    rests on, :meth:`Registration.point_cov`)."""
    if recon is None or recon.position_cov is None:
        return {}
    col = {t: k for k, t in enumerate(recon.cov_tags)}
    fit = [(col[target.tag_of[c]], w) for c, w in reg.weights.items() if target.tag_of.get(c) in col]
    if len(fit) < 3:
        return {}
    centres = np.array([recon.tags[t].centre if t in recon.tags else np.zeros(3) for t in recon.cov_tags])
    rel = relative_cov(recon.position_cov, centres, np.array([f[0] for f in fit]), np.array([f[1] for f in fit]),
                       reg.cov.shape[0] == 7)
    A = reg.scale * reg.R
    index = target.index()
    node_of = target.node_of_tag
    out = {}
    for t, k in col.items():
        if t not in recon.tags or node_of.get(t) not in index:
            continue
        point = target.points[index[node_of[t]]][None]
        cov = A @ rel[k] @ A.T + reg.point_cov(point)[0]
        out[t] = float(np.sqrt(max(np.trace(cov), 0.0)))
    return out


def site_frame(target: Target) -> dict:
    """The site frame of the crew's instructions (the target frame: x east, y north, z up) and a
    hint that ties north to the supports: the pair of supports whose direction is closest to +y."""
    index = target.index()
    sup = [s for s in target.supports if s in index]
    hint, best = "", 0.0
    for a in sup:
        for b in sup:
            d = target.points[index[b]] - target.points[index[a]]
            d = d - (d @ UP) * UP
            if np.linalg.norm(d) > 0 and d[1] / np.linalg.norm(d) > max(best, 0.9):
                best, hint = d[1] / np.linalg.norm(d), f"north is the direction from support {a} towards support {b}"
    return {"east": [1.0, 0.0, 0.0], "north": [0.0, 1.0, 0.0], "up": UP.tolist(), "north_hint": hint,
            "compass": list(COMPASS)}


def top_warnings(target: Target, recon: Reconstruction | None, reg: Registration | None,
                 nodes: dict[int, NodeResult], notes: list[str]) -> list[str]:
    """What the crew must read before the actions, one sentence each: a weak registration with
    what to photograph, a camera model that does not fit the photos or was corrected a lot, a
    single photo, a nominal camera."""
    out = []
    if reg is not None and not reg.sound:
        unseen = [s for s in target.supports if s not in set(reg.supports)]
        sig = [r.uncertainty for r in nodes.values() if r.uncertainty is not None]
        worst = f" nodes are only known to +-{max(sig) * 1000:.0f} mm," if sig else ""
        if len(target.supports) < 4:
            what = f"the design has only {len(target.supports)} supports, so the grid was placed on its design shape"
        elif len(reg.supports) >= 4:
            what = (f"the {len(reg.supports)} supports measured do not spread over the grid (or disagree), so the grid "
                    "was placed on its design shape")
        else:
            what = (f"only {len(reg.supports)} of the {len(target.supports)} supports were measured, so the grid was "
                    "placed on its design shape")
        ask = (f" photograph supports {', '.join(map(str, unseen[:8]))} (each in 2 or more photos) so that at least 4 "
               "supports around the grid are measured, then check again" if unseen else
               " photograph every support from 2 or more directions, then check again")
        out.append(f"Weak registration: {what};{worst} no node is called ok or off unless that is certain -{ask}.")
    if recon is not None and recon.rms_px is not None and np.isfinite(recon.rms_px) \
            and recon.rms_px > tol.deploy_reprojection_warn_px:
        out.append(f"The camera model does not fit the photos (reprojection error {recon.rms_px:.2f} px, above "
                   f"{tol.deploy_reprojection_warn_px:.1f} px): recalibrate with `egg deploy calibrate` using the "
                   "camera and zoom of these photos; uncertainties were raised to match.")
    cal = recon.calibration if recon is not None else None
    if cal and cal["refined"] and (abs(cal["focal"] / cal["focal_given"] - 1) > tol.deploy_focal_warn
                                   or abs(cal["k1"] - cal["k1_given"]) > tol.deploy_k1_warn):
        out.append(f"The photos disagree with the calibration: focal length {cal['focal_given']:.0f} -> "
                   f"{cal['focal']:.0f} +- {cal['focal_sigma']:.1f} px, k1 {cal['k1_given']:+.3f} -> {cal['k1']:+.3f} "
                   f"+- {cal['k1_sigma']:.3f} (refined from the photos and used); recalibrate this camera.")
    out += [n for n in notes if n.startswith(("Single photo", "No camera calibration"))]
    return out
