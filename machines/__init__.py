"""machines: the hardware layer. Laser G-code, GRBL streaming, Trotec-style job spooling, a GRBL simulator.

It knows nothing of geometry beyond polylines in millimetres (the ``egg.vectorjob/1`` document that
fab/ writes per pass-through segment, read through :mod:`egg.contracts.vectorjob`). Units carried in
names: ``feed_mm_min``, ``bed_mm``.

The commands as library calls (:mod:`machines.commands`; imported on first use)::

    run_gcode, run_stream, run_simulate, run_spool, run_frame, run_status, run_recover, run_console

    commands   -> one function per `egg machine` command (plain values in, the document out)
    jobs       -> what a command is given: fab/job.json, a vector job or G-code; segment selection
    presets    -> the process table and machine profiles (frozen dataclasses from TOML)
    timing     -> a job's run time from the planner model, fast (fab's laser-time estimates)
    ordering   -> travel-minimising path order (nearest neighbour + 2-opt, reversal)
    gcode      -> GRBL 1.1 laser G-code from a vector job (safe in any sender: S0 on every travel)
    program    -> a G-code program as sent: clean lines, modal state, path boundaries, resume
    planner    -> GRBL's look-ahead planner (junction deviation, trapezoids) and its timeline
    grbl_sim   -> a GRBL 1.1 controller simulator (RX buffer, planner queue, faults)
    sim_link   -> the simulator behind a pyserial-compatible object or a local TCP socket
    protocol   -> GRBL replies: classification, status reports, error and alarm texts
    link       -> opening a port, wake-up, banner, $I, settings check, send-response
    recovery   -> confirmed reset (banner, retries), unlock, home; what the controller is in
    preflight  -> extent vs travel and soft limits, $G modal state, $# offsets, laser settings
    console    -> the technician's chores: port listing, jog, set-zero, override bytes
    stream     -> character-counting streaming with faults, hold/resume/abort, check mode
    session    -> one job on one controller: connect, check, stream, resume, frame
    simulate   -> the report of a job streamed into the simulator
    trotec     -> colour-mapped job folders (SVG + PDF + ticket) for Trotec-style lasers
    spool      -> the queue folder spooler that waits for the operator between segments
    render     -> PNG drawing of a toolpath
    camera     -> cameras for the deployment check: OpenCV VideoCapture and a mock replaying images

The stream journal is the contract :mod:`egg.contracts.journal` (``egg.streamjournal/1``).
"""

_COMMANDS = ("run_gcode", "run_stream", "run_simulate", "run_spool", "run_frame", "run_status", "run_recover", "run_console")
__all__ = list(_COMMANDS)


def __getattr__(name):  # PEP 562: the commands load numpy and friends, so only when asked for
    if name in _COMMANDS:
        from . import commands

        return getattr(commands, name)
    raise AttributeError(f"module 'machines' has no attribute {name!r}")
