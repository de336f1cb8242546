"""Deployment assist: measure a deployed grid from photos of AprilTags at its connection nodes.

One module per concept:

    tags           -> printable AprilTag 36h11 sheets (true scale), id map, size recommendation
    board          -> printable ChArUco calibration board (a different dictionary)
    calibration    -> camera.json from photos of the board (K, dist, image size, RMS error)
    camera_model   -> camera.json reading/writing and the pinhole + Brown-Conrady projection
    detection      -> AprilTag corners in photos (OpenCV ArucoDetector or pupil-apriltags)
    targets        -> target nodes, normals, supports and neighbours from design.json / sim.json
    reconstruction -> multi-view bundle adjustment (and a single-photo quick mode)
    registration   -> rigid registration of measured nodes to the target on the supports
    comparison     -> deviations, verdicts, bumps in the wrong direction, the crew's actions
    report         -> report.json (egg.deploy/1), annotated photos, deviation map, HTML page
    check          -> the whole pipeline: photos + design + camera -> report
    watch          -> live check from a camera
    render         -> the synthetic photo renderer used by tests and benchmarks
    synthetic      -> small synthetic designs and viewpoints for tests and benchmarks
"""
