"""Deployment assist: measure a deployed grid from photos of AprilTags at its connection nodes.

The commands as library calls (plain values in SI units, each returning its document)::

    run_check(design, photos, *, camera=None, sim=None, tag_map=None, tag_size, tolerance, out=None, ...) -> Report
    run_watch(design, *, source, camera, ..., out) -> Report | None
    run_tags(design, *, size, distance, resolution, hfov, out) -> TagMap
    run_board(*, squares, square, marker, out) -> BoardSpec
    run_calibrate(photos, *, board, square, max_rms_px, out) -> CameraModel

One module per concept:

    commands       -> the run_* functions above (what `egg deploy ...` calls)
    tags           -> printable AprilTag sheets (true scale), id map, size recommendation
    board          -> printable ChArUco calibration board (a different dictionary)
    calibration    -> the camera's intrinsics from photos of the board
    camera_model   -> the pinhole + Brown-Conrady projection (camera.json: egg.contracts.camera)
    detection      -> AprilTag corners in photos (OpenCV ArucoDetector or pupil-apriltags)
    targets        -> target nodes, normals, supports and neighbours from design.json / sim.json
    reconstruction -> multi-view bundle adjustment (and a single-photo quick mode)
    registration   -> registration of measured nodes to the target on the supports
    comparison     -> deviations, verdicts, bumps in the wrong direction, the crew's actions
    check          -> the whole pipeline on photos in memory: photos + target + camera -> result
    report         -> the report folder: report.json (egg.contracts.report), photos, map, HTML
    watch          -> live check from a camera
    render         -> the synthetic photo renderer used by tests and benchmarks
    synthetic      -> tags on a design, a phone camera and viewpoints for synthetic site photos

The documents: egg.contracts.camera (egg.camera/1), egg.contracts.report (egg.deploy/1),
egg.contracts.tags (egg.tags/1, egg.board/1 and the tag family table).
"""

__all__ = ["run_board", "run_calibrate", "run_check", "run_tags", "run_watch"]


def __getattr__(name):  # PEP 562: `egg --help` and `egg layout` import deploy_assist.cli, not the commands
    if name in __all__:
        from . import commands

        return getattr(commands, name)
    raise AttributeError(f"module 'deploy_assist' has no attribute {name!r}")
