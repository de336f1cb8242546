"""`egg deploy ...`: tags, board, calibrate, check, watch (a thin layer over the library).

Units are parsed here (``--size 40mm``); everything below works in metres. Heavy imports
(OpenCV, matplotlib, scipy) happen inside the handlers so `egg --help` stays fast.
"""

from __future__ import annotations

import sys
from pathlib import Path

from egg.errors import EggValueError
from egg.units import parse_angle, parse_length


def _resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise EggValueError(f"cannot read resolution {text!r}; write WIDTHxHEIGHT, e.g. 4000x3000") from None
    return w, h


def _missing_opencv(args) -> int:
    from egg.errors import EggError

    raise EggError("`egg deploy` needs OpenCV with the aruco module; "
                   "`pip install opencv-contrib-python-headless` (5.x) and run it again")


def register(subparsers) -> None:
    import importlib.util

    if importlib.util.find_spec("cv2") is None:  # the ezdxf pattern: disable, do not crash
        p = subparsers.add_parser("deploy", help="(disabled: needs opencv-contrib-python-headless)")
        p.set_defaults(func=_missing_opencv)
        return
    deploy = subparsers.add_parser("deploy", help="deployment assist: tags, camera calibration, photo check of the built grid")
    sub = deploy.add_subparsers(dest="deploy_command", metavar="STEP")
    deploy.set_defaults(func=lambda args: (deploy.print_help(), 2)[1])

    p = sub.add_parser("tags", help="printable AprilTag 36h11 sheets, one tag per node (PDF + PNG + id map)")
    p.add_argument("design", help="design.json")
    p.add_argument("--size", help="black-square side, e.g. 40mm (default: recommended from --distance)")
    p.add_argument("--distance", default="3m", help="working distance for the size advice (default 3m)")
    p.add_argument("--resolution", default="4000x3000", help="photo resolution for the size advice (default 4000x3000)")
    p.add_argument("--hfov", default="69deg", help="camera horizontal field of view (default 69deg, a phone main camera)")
    p.add_argument("--out", default="tags.pdf", help="output PDF (default tags.pdf); PNG pages and the .json id map go next to it")
    p.set_defaults(func=_tags)

    p = sub.add_parser("board", help="printable ChArUco calibration board (PDF + PNG + spec .json)")
    p.add_argument("--out", default="board.pdf")
    p.add_argument("--squares", default="7x5", help="squares across x down (default 7x5)")
    p.add_argument("--square", default="35mm", help="square side (default 35mm)")
    p.add_argument("--marker", default="26mm", help="marker side (default 26mm)")
    p.set_defaults(func=_board)

    p = sub.add_parser("calibrate", help="camera.json from photos of the ChArUco board")
    p.add_argument("photos", nargs="+")
    p.add_argument("--board", help="board .json written by `egg deploy board` (default: the default board)")
    p.add_argument("--square", help="measured square side of the printed board, e.g. 34.8mm (overrides the spec)")
    p.add_argument("--max-rms", type=float, default=1.0, help="refuse calibrations above this RMS in px (default 1.0)")
    p.add_argument("--out", default="camera.json")
    p.set_defaults(func=_calibrate)

    for name in ("check", "watch"):
        p = sub.add_parser(name, help="measure the deployed grid from photos and write the report" if name == "check"
                           else "live check: camera frames keep updating the report")
        if name == "check":
            p.add_argument("photos", nargs="+")
        else:
            p.add_argument("--camera", dest="source", default="0",
                           help="camera device index N or stream URL, or a folder of images to replay (default 0)")
            p.add_argument("--every", type=int, help="search every N-th frame (default 5 for a camera, 1 for a folder)")
            p.add_argument("--window", type=int, default=8, help="frames kept for the reconstruction (default 8)")
            p.add_argument("--max-frames", type=int, help="stop after this many frames")
        p.add_argument("--design", required=True, help="design.json")
        p.add_argument("--target", help="sim.json (default: the design surface points)")
        if name == "check":
            p.add_argument("--camera", dest="calibration", required=True, help="camera.json from `egg deploy calibrate`")
        else:
            p.add_argument("--calibration", required=True, help="camera.json from `egg deploy calibrate`")
        p.add_argument("--tag-size", required=True, help="printed black-square side, e.g. 40mm")
        p.add_argument("--tag-offset", help="distance tag centre -> node along the tag normal "
                       "(default: half the design's lamella thickness)")
        p.add_argument("--tolerance", default="10mm", help="allowed node deviation (default 10mm)")
        p.add_argument("--tag-map", help="tag id map .json from `egg deploy tags` (default: tag id = connection id)")
        p.add_argument("--detector", default="opencv", choices=("opencv", "pupil", "auto"),
                       help="corner backend (default opencv with edge-refit corners)")
        p.add_argument("--min-views", type=int, default=1,
                       help="photos needed per node (default 1: a node seen in only one of several photos is "
                            "measured from that view, flagged, and kept only if it is known to +-2 mm from it; "
                            "2 rejects it)")
        p.add_argument("--rigid", action="store_true",
                       help="register on the supports without the global scale factor (default: rigid + scale "
                            "when >= 4 supports are measured)")
        p.add_argument("--out", default="report", help="report folder (default report/)")
        p.set_defaults(func=_check if name == "check" else _watch)


def _tags(args) -> int:
    from egg.files import read_json

    from .tags import recommend_tag_size, tag_pixels, write_tag_sheets
    from .targets import file_ref

    w, _ = _resolution(args.resolution)
    hfov = parse_angle(args.hfov)
    distance = parse_length(args.distance)
    advice = recommend_tag_size(distance, w, hfov)
    size = parse_length(args.size, "mm") if args.size else advice
    px = tag_pixels(size, distance, w, hfov)
    print(f"tag size {size * 1000:.0f} mm spans {px:.0f} px at {distance:.1f} m on a {w} px wide photo "
          f"(need >= 40 px; recommended >= {advice * 1000:.0f} mm)")
    if px < 40:
        print(f"warning: {size * 1000:.0f} mm tags are too small at {distance:.1f} m; print >= {advice * 1000:.0f} mm "
              "or photograph from closer", file=sys.stderr)
    design = read_json(args.design)
    paths = write_tag_sheets(design, size, args.out, design_ref=file_ref(args.design))
    print(f"wrote {paths[0]} ({len(paths) - 2} pages), PNG pages and the id map {paths[-1]}")
    return 0


def _board(args) -> int:
    from .board import BoardSpec, write_board

    sx, sy = _resolution(args.squares)
    spec = BoardSpec(sx, sy, parse_length(args.square, "mm"), parse_length(args.marker, "mm"))
    paths = write_board(spec, args.out)
    print(f"wrote {paths[0]}, {paths[1]} and the board spec {paths[-1]}")
    return 0


def _calibrate(args) -> int:
    import dataclasses

    import cv2

    from .board import BoardSpec, read_board
    from .calibration import calibrate
    from .camera_model import write_camera

    spec = read_board(args.board) if args.board else BoardSpec()
    if args.square:
        sq = parse_length(args.square, "mm")
        spec = dataclasses.replace(spec, square=sq, marker=spec.marker * sq / spec.square)
    images = [(p.name, cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)) for p in _expand(args.photos)]
    cam, notes = calibrate(images, spec, max_rms_px=args.max_rms)
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    write_camera(args.out, cam)
    print(f"wrote {args.out}: fx={cam.K[0, 0]:.1f} fy={cam.K[1, 1]:.1f} px, RMS {cam.rms_px:.3f} px "
          f"from {cam.extra['views']} photos")
    return 0


def _common(args):
    from .camera_model import read_camera
    from .detection import TagDetector
    from .targets import load_target

    target = load_target(args.design, args.target, args.tag_map)
    if Path(args.calibration).is_file():
        camera = read_camera(args.calibration)
    else:
        print(f"warning: {args.calibration}: no camera calibration found; assuming a 69 deg phone camera without "
              "distortion, so the results are only approximate - run `egg deploy board` and "
              "`egg deploy calibrate PHOTOS... --out camera.json` and check again", file=sys.stderr)
        camera = None
    opts = {"tag_size": parse_length(args.tag_size, "mm"), "tag_offset": parse_length(args.tag_offset, "mm") if args.tag_offset else None,
            "tolerance": parse_length(args.tolerance, "mm")}
    return target, camera, opts, TagDetector(args.detector)


def _summary(result) -> str:
    from .report import report_json

    s = report_json(result)["summary"]
    return f"{s['ok']} ok, {s['off']} off, {s['unmeasured']} not measured"


def _expand(paths: list[str]) -> list[Path]:
    """Photo arguments, a folder standing for the images in it (sorted by name)."""
    from machines.camera import IMAGE_SUFFIXES

    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES)
        else:
            out.append(p)
    return out


def _check(args) -> int:
    from egg.progress import stderr_progress

    from .check import check, read_photo
    from .report import write_report

    target, camera, opts, detector = _common(args)
    photos = [read_photo(p) for p in _expand(args.photos)]
    result = check(photos, target, camera, detector=detector, min_views=args.min_views, scale=not args.rigid,
                   progress=stderr_progress(), **opts)
    path = write_report(result, args.out)
    for ph in photos:
        if ph.note:
            print(f"photo {ph.name}: {ph.note}", file=sys.stderr)
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {path}: {_summary(result)}")
    for a in result.actions[:10]:
        print(f"  {a['text']}")
    return 0


def _watch(args) -> int:
    from machines.camera import OpenCVCamera, ReplayCamera

    from .watch import watch

    target, camera, opts, detector = _common(args)
    src = args.source
    folder = Path(src).is_dir()
    cam = ReplayCamera(src) if folder else OpenCVCamera(int(src) if src.isdigit() else src)
    every = args.every or (1 if folder else 5)

    def show(result, k):
        print(f"update {k}: {_summary(result)}", flush=True)

    try:
        result, updates = watch(cam, target, camera, args.out, window=args.window, every=every, scale=not args.rigid,
                                max_frames=args.max_frames, detector=detector, on_update=show, **opts)
    finally:
        cam.close()
    if result is None:
        raise EggValueError("no frame showed at least 4 known tags; point the camera at the grid")
    print(f"wrote {Path(args.out) / 'report.json'} after {updates} updates")
    return 0


__all__ = ["register"]
