"""`egg deploy ...`: tags, board, calibrate, check, watch (a thin layer over the library).

Each handler parses its flags (units at the edge: lengths via :mod:`egg.units`, a bare number is
millimetres; angles deg/rad), calls one function of :mod:`deploy_assist.commands` and prints.
Heavy imports happen inside the library calls so `egg --help` stays fast.
"""

from __future__ import annotations

import argparse
import math
import sys

from egg.tolerances import tol
from egg.units import LENGTH_HELP, angle_arg, count_arg, length_arg, number_arg, positive_length

#: the largest count on either side of a WxH pair (pixels of a photo, squares of a board)
PAIR_MAX = 100_000


def pixel_pair(text: str, what: str = "resolution") -> tuple[int, int]:
    """argparse type: ``"WxH"`` of two positive whole numbers (pixels, or squares of a board),
    e.g. ``4000x3000``. The one parser of such pairs (lengths WxH: :func:`egg.units.parse_size`)."""
    try:
        w, h = (int(v) for v in str(text).strip().lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot read {what} {str(text).strip()!r}; write WIDTHxHEIGHT with whole "
                                         "numbers, e.g. 4000x3000") from None
    if not (0 < w <= PAIR_MAX and 0 < h <= PAIR_MAX):
        raise argparse.ArgumentTypeError(f"{what} {str(text).strip()!r} must be two whole numbers from 1 to "
                                         f"{PAIR_MAX}, e.g. 4000x3000")
    return w, h


FORCE_FILE_HELP = "replace an existing .json of another kind (a user's file is refused without it)"
EXIT_HELP = ("exit codes: 0 every node measured and within tolerance; 1 the check ran and found nodes off or "
             "unmeasured, or measured nothing; 2 bad input (one line on stderr)")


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
    size = positive_length(hi=1.0)

    p = sub.add_parser("tags", help="printable AprilTag sheets, one tag per node (PDF + PNG + id map)")
    p.add_argument("design", help="design.json")
    p.add_argument("--size", type=size, help=f"black-square side, e.g. 40mm; {LENGTH_HELP} (default: recommended "
                   "from --distance)")
    p.add_argument("--distance", type=positive_length(hi=1000.0), default="3m",
                   help=f"working distance for the size advice (default 3m; {LENGTH_HELP})")
    p.add_argument("--resolution", type=pixel_pair, default="4000x3000",
                   help="photo resolution WxH in pixels for the size advice (default 4000x3000)")
    p.add_argument("--hfov", type=angle_arg(0.0, math.radians(170.0), lo_open=True), default="69deg",
                   help="camera horizontal field of view (default 69deg, a phone main camera; bare number = deg)")
    p.add_argument("--out", default="tags.pdf", help="output PDF (default tags.pdf); PNG pages and the .json id map go next to it")
    p.add_argument("--force", action="store_true", help=FORCE_FILE_HELP)
    p.set_defaults(func=_tags)

    p = sub.add_parser("board", help="printable ChArUco calibration board (PDF + PNG + spec .json)")
    p.add_argument("--out", default="board.pdf")
    p.add_argument("--squares", type=lambda t: pixel_pair(t, "squares"), default="7x5",
                   help="squares across x down (default 7x5)")
    p.add_argument("--square", type=size, default="35mm", help=f"square side (default 35mm; {LENGTH_HELP})")
    p.add_argument("--marker", type=size, default="26mm", help=f"marker side (default 26mm; {LENGTH_HELP})")
    p.add_argument("--force", action="store_true", help=FORCE_FILE_HELP)
    p.set_defaults(func=_board)

    p = sub.add_parser("calibrate", help="camera.json from photos of the ChArUco board")
    p.add_argument("photos", nargs="+", help="photos of the board, or a folder of them")
    p.add_argument("--board", help="board .json written by `egg deploy board` (default: the default board)")
    p.add_argument("--square", type=size, help=f"measured square side of the printed board, e.g. 34.8mm "
                   f"(overrides the spec; {LENGTH_HELP})")
    p.add_argument("--max-rms", type=number_arg(0.0, lo_open=True, kind="RMS in px"), default=1.0,
                   help="refuse calibrations above this RMS in px (default 1.0)")
    p.add_argument("--out", default="camera.json", help="camera.json to write (default camera.json)")
    p.add_argument("--force", action="store_true", help=FORCE_FILE_HELP)
    p.set_defaults(func=_calibrate)

    for name in ("check", "watch"):
        p = sub.add_parser(name, help="measure the deployed grid from photos and write the report" if name == "check"
                           else "live check: camera frames keep updating the report", epilog=EXIT_HELP)
        if name == "check":
            p.add_argument("photos", nargs="+", help="site photos, or a folder of them")
        else:
            p.add_argument("--camera", dest="source", default="0",
                           help="camera device index N or stream URL, or a folder that photos are copied into "
                                "(followed as they arrive; default 0)")
            p.add_argument("--every", type=count_arg(1, 10_000, "--every"),
                           help="search every N-th frame (default 5 for a camera, 1 for a folder)")
            p.add_argument("--window", type=count_arg(1, 100, "--window"), default=8,
                           help="frames kept for the reconstruction (default 8)")
            p.add_argument("--max-frames", type=count_arg(1, None, "--max-frames"), help="stop after this many frames")
            p.add_argument("--idle", type=number_arg(0, 86400, kind="--idle"), default=0.0,
                           help="a folder: stop when no new photo arrived for this many seconds (default 0: once "
                                "the photos there are read)")
            p.add_argument("--poll", type=number_arg(0.05, 60, kind="--poll"), default=0.5,
                           help="a folder: look for new photos every this many seconds (default 0.5)")
        p.add_argument("--design", required=True, help="design.json")
        p.add_argument("--target", metavar="SIM_JSON", help="sim.json (default: the design surface points)")
        p.add_argument("--camera" if name == "check" else "--calibration", dest="calibration", metavar="CAMERA_JSON",
                       help="camera.json from `egg deploy calibrate` (default: a nominal 69 deg phone camera "
                            "without distortion; approximate results, said in the report)")
        p.add_argument("--tag-size", type=size, required=True,
                       help=f"printed black-square side, e.g. 40mm; {LENGTH_HELP}")
        p.add_argument("--tag-offset", type=length_arg(-1.0, 1.0),
                       help=f"distance tag centre -> node along the tag normal; {LENGTH_HELP} "
                            "(default: half the design's lamella thickness)")
        p.add_argument("--tolerance", type=positive_length(hi=10.0), default=f"{tol.deploy_node * 1000:g}mm",
                       help=f"allowed node deviation (default {tol.deploy_node * 1000:g}mm; {LENGTH_HELP})")
        p.add_argument("--tag-map", help="tag id map .json from `egg deploy tags` (default: tag id = connection id)")
        p.add_argument("--detector", default="opencv", choices=("opencv", "pupil", "auto"),
                       help="corner backend (default opencv with edge-refit corners; pupil needs pupil-apriltags)")
        if name == "check":
            p.add_argument("--min-views", type=count_arg(1, 100, "--min-views"), default=1,
                           help="photos needed per node (default 1: a node seen in only one of several photos is "
                                "measured from that view, flagged, and kept only if it is known to +-2 mm from it; "
                                "2 rejects it)")
        p.add_argument("--rigid", action="store_true",
                       help="register on the supports without the global scale factor (default: rigid + scale "
                            "when >= 4 supports are measured)")
        p.add_argument("--out", default="report", help="report folder (default report/); a folder holding files "
                       "this command did not write is refused")
        p.add_argument("--force", action="store_true", help="write the report beside files the folder already holds "
                       "(nothing the command did not write is replaced or deleted)")
        p.set_defaults(func=_check if name == "check" else _watch)


def _tags(args) -> int:
    from .commands import run_tags
    from .tags import MIN_TAG_PX, recommend_tag_size, tag_pixels

    w = args.resolution[0]
    tags = run_tags(args.design, size=args.size, distance=args.distance, resolution=args.resolution,
                    hfov=args.hfov, out=args.out, force=args.force)
    advice = recommend_tag_size(args.distance, w, args.hfov)
    px = tag_pixels(tags.tag_size, args.distance, w, args.hfov)
    print(f"tag size {tags.tag_size * 1000:.0f} mm spans {px:.0f} px at {args.distance:.1f} m on a {w} px wide photo "
          f"(need >= {MIN_TAG_PX} px; recommended >= {advice * 1000:.0f} mm)")
    if px < MIN_TAG_PX:
        print(f"warning: {tags.tag_size * 1000:.0f} mm tags are too small at {args.distance:.1f} m; print >= "
              f"{advice * 1000:.0f} mm or photograph from closer", file=sys.stderr)
    print(f"wrote {args.out}, its PNG pages and the id map for {len(tags.tags)} nodes")
    return 0


def _board(args) -> int:
    from .commands import run_board

    run_board(squares=args.squares, square=args.square, marker=args.marker, out=args.out, force=args.force)
    print(f"wrote {args.out}, its PNG and the board spec")
    return 0


def _calibrate(args) -> int:
    from .commands import run_calibrate

    cam = run_calibrate(args.photos, board=args.board, square=args.square, max_rms_px=args.max_rms, out=args.out,
                        force=args.force)
    for n in cam.extra.get("notes", []):
        print(f"note: {n}", file=sys.stderr)
    print(f"wrote {args.out}: fx={cam.K[0, 0]:.1f} fy={cam.K[1, 1]:.1f} px, RMS {cam.rms_px:.3f} px "
          f"from {cam.views} photos")
    return 0


def _summary(report) -> str:
    s = report.summary
    return (f"{s['ok']} ok, {s['off']} off, {s['borderline']} borderline, {s['uncertain']} uncertain, "
            f"{s['unmeasured']} not measured")


def _no_camera(args) -> None:
    if args.calibration is None:
        print("warning: no camera calibration given; assuming a 69 deg phone camera without distortion, so the "
              "results are only approximate - run `egg deploy board` and `egg deploy calibrate PHOTOS... "
              "--out camera.json` and check again", file=sys.stderr)


def _check(args) -> int:
    from egg.progress import stderr_progress

    from .commands import run_check

    report = run_check(args.design, args.photos, camera=args.calibration, sim=args.target, tag_map=args.tag_map,
                       tag_size=args.tag_size, tolerance=args.tolerance, tag_offset=args.tag_offset,
                       detector=args.detector, min_views=args.min_views, rigid=args.rigid, out=args.out,
                       force=args.force, progress=stderr_progress())
    _no_camera(args)
    for w in report.warnings:
        if not w.startswith("No camera calibration"):  # said above
            print(f"WARNING: {w}", file=sys.stderr)
    for ph in report.photos:
        if ph["note"]:
            print(f"photo {ph['name']}: {ph['note']}", file=sys.stderr)
    for note in report.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {args.out}/report.json: {_summary(report)}")
    for a in report.actions[:10]:
        print(f"  {a['text']}")
    return _exit_code(report, "check")


def _exit_code(report, step: str) -> int:
    """0 when every node is measured and within tolerance, else 1 with the reason on stderr."""
    from .report import unmeasured_advice

    if report.all_good:
        return 0
    s = report.summary
    why = unmeasured_advice(s) if report.measured == 0 else [
        f"{s['off']} node(s) off, {s['borderline']} borderline, {s['uncertain']} uncertain, "
        f"{s['unmeasured']} not measured"]
    print(f"egg deploy {step}: check failed: {why[0]}", file=sys.stderr)
    return 1


def _watch(args) -> int:
    from .commands import run_watch

    def show(report, k):
        if k == 1:
            _no_camera(args)
        held = [w for w in report.warnings if w.startswith("No pushes yet")]
        print(f"update {k}: {_summary(report)}; {(held or list(report.notes[:1]) or [''])[0]}", flush=True)

    report = run_watch(args.design, source=args.source, camera=args.calibration, sim=args.target,
                       tag_map=args.tag_map, tag_size=args.tag_size, tolerance=args.tolerance,
                       tag_offset=args.tag_offset, detector=args.detector, rigid=args.rigid, every=args.every,
                       window=args.window, max_frames=args.max_frames, idle=args.idle, poll=args.poll,
                       out=args.out, force=args.force,
                       on_update=show)
    if report is None:
        print("egg deploy watch: check failed: no frame or photo showed at least 4 known tags; point the camera at "
              "the grid",
              file=sys.stderr)
        return 1
    print(f"wrote {args.out}/report.json: {_summary(report)}")
    return _exit_code(report, "watch")


__all__ = ["register"]
