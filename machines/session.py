"""One job on one GRBL controller, from the shell or a script: connect, check, stream, resume, frame.

This is what ``egg machine stream|status|frame`` call. ``port`` may be a URL for
:func:`machines.link.open_port` or an open pyserial-compatible object (e.g. a
:class:`machines.sim_link.SimSerial`).
"""

from __future__ import annotations

from pathlib import Path

from egg.contracts import journal as journal_mod
from egg.errors import EggError

from . import program as program_mod
from .link import Link, open_port
from .link import check_settings as settings_problems
from .stream import Streamer, StreamOptions, StreamResult
from .timing import program_time


def connect(port, baud: int = 115200, wake_s: float = 2.0) -> Link:
    """Open (if a URL) and wake the controller; ``link.info`` holds banner, version and buffer sizes."""
    if isinstance(port, str):
        port = open_port(port, baud=baud)
    link = Link(port)
    link.wake(wait_s=wake_s)
    return link


def prepare(link: Link, program: program_mod.Program, allow_alarm: bool = False, check: bool = True) -> dict:
    """Refuse to start on a locked controller or with unsafe settings; returns the settings.

    ``check=False`` (``--no-settings-check``) is for controllers that do not answer ``$$``: the
    sender then cannot verify laser mode and power range, and says so on stderr."""
    st = link.status()
    if st.base_state == "Alarm" and not allow_alarm:
        raise EggError("the controller is in alarm (locked): home it with `egg machine status --port URL --home` "
                       "or unlock with --unlock after checking the head position")
    if st.base_state not in ("Idle", "Alarm"):
        raise EggError(f"the controller is busy (state {st.state}): wait until it is idle, or stop it "
                       "(reset) before starting a job")
    if not check:
        import sys

        print("egg machine: warning: settings not checked (--no-settings-check): make sure laser mode ($32=1) is on "
              "and $30 matches the file's S range", file=sys.stderr)
        return {}
    settings = link.settings()
    problems = settings_problems(settings, program.max_s, program.s_max)
    if problems:
        raise EggError("; ".join(problems))
    return settings


def estimate(program: program_mod.Program, settings: dict | None, planner_blocks: int) -> list[float]:
    """Planner-ideal completion time (s) of every program line on a controller with ``settings``."""
    return program_time(program, settings, planner_blocks)[1]


def stream(link: Link, program: program_mod.Program, options: StreamOptions = StreamOptions(), resume: bool = False,
           progress=None, control=None, with_estimate: bool = True,
           observer=None, check_settings: bool = True) -> tuple[StreamResult, Streamer]:
    """Check the controller and stream ``program``; with ``resume``, start from the journal's path boundary."""
    settings = prepare(link, program, check=check_settings)
    start = 0
    if resume:
        if not options.journal or not Path(options.journal).is_file():
            raise EggError(f"no journal at {options.journal}: nothing to resume; stream the job without --resume")
        rec = journal_mod.read(options.journal, sha256=program.sha256)
        if rec.state == "done":
            raise EggError(f"{options.journal}: the job already finished; stream it without --resume to run it again")
        start = rec.resume_index
    est = estimate(program, settings, link.info.planner_blocks) if with_estimate else None
    streamer = Streamer(link, program, options, start=start, progress=progress, control=control, estimate=est)
    if observer:
        observer(streamer)
    return streamer.run(), streamer


def dry_run(link: Link, program: program_mod.Program, progress=None, check_settings: bool = True) -> StreamResult:
    """Validate the job in GRBL's check mode (``$C``): parsed and answered, nothing moves."""
    prepare(link, program, check=check_settings)
    return Streamer(link, program, StreamOptions(check_mode=True), progress=progress).run()


def frame(link: Link, bounds_mm: tuple, feed_mm_min: float = 3000.0, marks_mm=()) -> StreamResult:
    """Trace the bounding box (xmin, ymin, xmax, ymax, mm) with the beam off (M5 and S0), then
    visit the registration marks ``marks_mm`` (a 2 s stop over each)."""
    from .gcode import frame as frame_gcode

    prog = program_mod.parse(frame_gcode(bounds_mm, feed_mm_min, marks_mm))
    prepare(link, prog)
    return Streamer(link, prog, StreamOptions()).run()
