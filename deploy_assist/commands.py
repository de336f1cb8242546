"""The ``egg deploy`` commands as library calls (the vpype pattern): plain values in SI units
(paths, metres, radians), each returning the document it writes. ``deploy_assist/cli.py`` only
parses the flags, calls one of these and prints.

    run_tags       design.json -> tag sheets (PDF + PNG) + tags.json     -> TagMap    (egg.tags/1)
    run_board      -> calibration board (PDF + PNG) + board.json         -> BoardSpec (egg.board/1)
    run_calibrate  photos of the board -> camera.json                    -> CameraModel (egg.camera/1)
    run_check      photos + design (+ sim, camera, tag map) -> report/   -> Report    (egg.deploy/1)
    run_watch      a camera's frames -> report/, rewritten as they come  -> Report or None

Heavy imports (OpenCV, scipy, matplotlib) happen inside the functions, so importing the package
stays fast.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable

from egg.contracts import camera as camera_contract
from egg.contracts import design as design_contract
from egg.contracts import tags as tags_contract
from egg.contracts.camera import NOMINAL_HFOV, CameraModel
from egg.contracts.report import Report
from egg.contracts.tags import BoardSpec, TagMap
from egg.errors import EggFileError, EggValueError
from egg.outputs import OutputFolder, check_output, write_output_json
from egg.progress import Progress
from egg.tolerances import tol
from machines.camera import IMAGE_SUFFIXES


def photo_paths(photos: str | Path | Iterable[str | Path]) -> list[Path]:
    """The photo files of ``photos``: paths, a folder standing for the images in it (sorted by
    name). A path that does not exist and is not named like an image (a missing folder), a folder
    without images, or no photo at all is a one-line error; a missing image file is kept (the check
    lists it with a note)."""
    items = [photos] if isinstance(photos, (str, Path)) else list(photos)
    out: list[Path] = []
    for p in map(Path, items):
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.suffix.lower() in IMAGE_SUFFIXES and q.is_file())
            if not found:
                raise EggFileError(f"{p}: the folder holds no photos ({', '.join(IMAGE_SUFFIXES)}); "
                                   "give the folder with the site photos")
            out += found
        elif not p.exists() and p.suffix.lower() not in IMAGE_SUFFIXES:
            raise EggFileError(f"{p}: no such folder or photo; give the photos or the folder holding them")
        else:
            out.append(p)
    if not out:
        raise EggValueError("no photos given; pass the site photos or the folder holding them")
    return out


def run_check(design: str | Path, photos: str | Path | Iterable[str | Path], *, camera: str | Path | None = None,
              sim: str | Path | None = None, tag_map: str | Path | None = None, tag_size: float,
              tolerance: float = tol.deploy_node, tag_offset: float | None = None, detector: str = "opencv",
              min_views: int = 1, rigid: bool = False, out: str | Path | None = None, force: bool = False,
              progress: Progress | None = None) -> Report:
    """Measure the deployed grid from ``photos`` and compare it with the target.

    ``design``: design.json; ``photos``: image paths and/or folders of images; ``camera``:
    camera.json (None: a nominal 69 deg phone camera, noted in the report); ``sim``: sim.json
    whose simulated nodes become the target (default: the design's connection points);
    ``tag_map``: tags.json from :func:`run_tags` (default tag id = connection id).
    ``tag_size``: the printed black square's side, m; ``tolerance``: allowed node deviation, m;
    ``tag_offset``: tag centre to node along the tag normal, m (default half the lamella
    thickness); ``detector``: "opencv", "pupil" or "auto"; ``min_views``: photos needed per node;
    ``rigid``: register without the global scale factor. ``out``: the report folder to write
    (report.json, deviation_map.png, index.html, photos/), owned as an
    :class:`egg.outputs.OutputFolder`: a folder holding other files is refused unless ``force``
    (which writes beside them and deletes nothing it did not write); None writes nothing.
    Every input is read and checked before anything is written.
    Returns the ``egg.deploy/1`` report (:class:`egg.contracts.report.Report`); its ``all_good``
    is what the command's exit code 0 means.
    """
    from .check import camera_for_photos, check, read_photo, unique_name
    from .detection import TagDetector
    from .report import to_report, write_report
    from .targets import load_target

    _check_lengths(tag_size=tag_size, tolerance=tolerance)
    target = load_target(design, sim, tag_map)
    cam = camera_contract.read(camera) if camera is not None else None
    detect = TagDetector(detector)
    paths = photo_paths(photos)
    images = [read_photo(p) for p in paths]
    taken: set[str] = set()
    for ph, p in zip(images, paths):  # two a.jpg from two folders stay apart: site2/a.jpg
        ph.name = unique_name(p, taken)
    camera_for_photos(images, cam)  # a calibration that does not fit the photos: refused before any work

    def run():
        return check(images, target, cam, tag_size=tag_size, tag_offset=tag_offset, tolerance=tolerance,
                     detector=detect, min_views=min_views, scale=not rigid, progress=progress)

    if out is None:
        return to_report(run())
    inputs = [design, sim, camera, tag_map, *paths]
    with OutputFolder(out, command="egg deploy check", inputs=[p for p in inputs if p is not None],
                      force=force) as folder:
        return write_report(run(), folder)


def run_watch(design: str | Path, *, source: str | int = 0, camera: str | Path | None = None,
              sim: str | Path | None = None, tag_map: str | Path | None = None, tag_size: float,
              tolerance: float = tol.deploy_node, tag_offset: float | None = None, detector: str = "opencv",
              rigid: bool = False, every: int | None = None, window: int = 8, max_frames: int | None = None,
              idle: float = 0.0, poll: float = 0.5, out: str | Path = "report", force: bool = False,
              on_update: Callable[[Report, int], None] | None = None) -> Report | None:
    """Live check: frames of ``source`` (a device index or a stream URL), or the photos arriving
    in ``source`` when it is a folder, keep rewriting the report folder ``out`` (owned as in
    :func:`run_check`). A camera: every ``every``-th frame is searched (default 5), ``window``
    distinct views are kept. A folder: it is polled every ``poll`` s, a photo is taken once it is
    completely copied, every photo is kept and searched once, and following stops when nothing new
    arrived for ``idle`` s (0: once the photos there are read). No push before the registration is
    sound (:func:`deploy_assist.watch.hold_pushes`). Lengths in m, the other arguments as
    :func:`run_check`. ``on_update(report, k)`` is called after each rewrite. Returns the last
    report, or None when no frame or photo showed enough tags."""
    from machines.camera import OpenCVCamera

    from .detection import TagDetector
    from .targets import load_target
    from .watch import follow, watch

    _check_lengths(tag_size=tag_size, tolerance=tolerance)
    target = load_target(design, sim, tag_map)
    cam_model = camera_contract.read(camera) if camera is not None else None
    if Path(str(source)).is_dir():
        return follow(source, target, cam_model, out, tag_size=tag_size, tag_offset=tag_offset, tolerance=tolerance,
                      poll=poll, idle=idle, detector=TagDetector(detector), on_update=on_update, scale=not rigid,
                      force=force)
    stream = OpenCVCamera(int(source) if str(source).isdigit() else source)
    try:
        return watch(stream, target, cam_model, out, tag_size=tag_size, tag_offset=tag_offset, tolerance=tolerance,
                     window=window, every=every or 5, max_frames=max_frames,
                     detector=TagDetector(detector), on_update=on_update, scale=not rigid, force=force)
    finally:
        stream.close()


def run_tags(design: str | Path, *, size: float | None = None, distance: float = 3.0,
             resolution: tuple[int, int] = (4000, 3000), hfov: float = NOMINAL_HFOV,
             out: str | Path = "tags.pdf", force: bool = False) -> TagMap:
    """Printable tag sheets for the design's nodes: ``out`` (PDF), one PNG per page beside it and
    the id map ``<stem>.json``. ``size``: the black square's side in m (None: the smallest that
    spans 40 px at ``distance`` m on a photo of ``resolution`` (w, h) px with the horizontal field
    of view ``hfov`` rad). An existing ``<stem>.json`` that is not a tag map is replaced only with
    ``force``. Returns the tag map (``egg.tags/1``)."""
    from .tags import recommend_tag_size, write_tag_sheets

    chosen = size if size is not None else recommend_tag_size(distance, resolution[0], hfov)
    check_output(Path(out).with_suffix(".json"), tags_contract.SCHEMA, force)
    return write_tag_sheets(design_contract.read(design), chosen, out, force=force)[0]


def run_board(*, squares: tuple[int, int] = (7, 5), square: float = 0.035, marker: float = 0.026,
              out: str | Path = "board.pdf", force: bool = False) -> BoardSpec:
    """A printable ChArUco board of ``squares`` (across, down) with ``square`` and ``marker``
    sides in m: ``out`` (PDF), a PNG and ``<stem>.json``. Returns its spec (``egg.board/1``)."""
    from .board import write_board_pages

    spec = tags_contract.board_from_dict({"squares_x": squares[0], "squares_y": squares[1], "square": square,
                                          "marker": marker}, "the board")
    check_output(Path(out).with_suffix(".json"), tags_contract.BOARD_SCHEMA, force)
    write_board_pages(spec, out, force=force)
    return spec


def run_calibrate(photos: str | Path | Iterable[str | Path], *, board: str | Path | None = None,
                  square: float | None = None, max_rms_px: float = 1.0, out: str | Path = "camera.json",
                  force: bool = False) -> CameraModel:
    """Calibrate the camera from photos of the board and write ``out`` (camera.json). ``board``:
    board.json from :func:`run_board` (default: the default board); ``square``: the printed
    square's measured side in m (rescales the spec); ``max_rms_px``: refuse a calibration above
    this reprojection RMS (px). Photos that could not be used are listed in ``notes``. An existing
    ``out`` that is not a camera.json is replaced only with ``force``.
    Returns the camera (``egg.camera/1``)."""
    import dataclasses

    import cv2

    from .calibration import calibrate

    check_output(out, camera_contract.SCHEMA, force)
    spec = tags_contract.read_board(board) if board is not None else BoardSpec()
    if square is not None:
        _check_lengths(square=square)
        spec = dataclasses.replace(spec, square=square, marker=spec.marker * square / spec.square)
    images = [(p.name, cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)) for p in photo_paths(photos)]
    cam, notes = calibrate(images, spec, max_rms_px=max_rms_px)
    cam = dataclasses.replace(cam, extra={**cam.extra, "notes": notes}) if notes else cam
    write_output_json(out, cam.to_dict(), force=force)
    return cam


def _check_lengths(**lengths: float) -> None:
    """Refuse lengths that are not positive and finite, naming the flag."""
    for name, value in lengths.items():
        if not (isinstance(value, (int, float)) and value > 0 and value != float("inf")):
            flag = "--" + name.replace("_", "-")
            raise EggValueError(f"{name.replace('_', ' ')} {value!r} must be a positive length; "
                                f"give e.g. {flag} {'40mm' if 'size' in name else '10mm'}")
