"""machines: the hardware layer. Laser G-code, GRBL streaming, Trotec-style job spooling, a GRBL simulator.

It knows nothing of geometry beyond polylines in millimetres (the ``egg.vectorjob/1`` document that
fab/ writes per pass-through segment). Units carried in names: ``feed_mm_min``, ``bed_mm``.

    presets    -> material process presets and machine profiles (frozen dataclasses from TOML)
    vectorjob  -> read egg.vectorjob/1 documents and the segments of fab/job.json
    ordering   -> travel-minimising path order (nearest neighbour + 2-opt, reversal)
    gcode      -> GRBL 1.1 laser-mode G-code from a vector job
    program    -> a G-code program as sent: clean lines, modal state, path boundaries, resume
    planner    -> GRBL's look-ahead planner (junction deviation, trapezoids): time estimates
    grbl_sim   -> a GRBL 1.1 controller simulator (RX buffer, planner queue, faults)
    sim_link   -> the simulator behind a pyserial-compatible object or a local TCP socket
    protocol   -> GRBL replies: classification, status reports, error and alarm texts
    link       -> opening a port, wake-up, banner, $I, settings check, send-response
    stream     -> character-counting streaming with faults, hold/resume/abort, check mode
    journal    -> the on-disk journal for --resume
    trotec     -> colour-mapped job folders (SVG + PDF + ticket) for Trotec-style lasers
    spool      -> the queue folder spooler that waits for the operator between segments
    render     -> PNG drawing of a toolpath
    camera     -> cameras for the deployment check: OpenCV VideoCapture and a mock replaying images
"""
