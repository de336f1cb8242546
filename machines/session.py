"""One job on one GRBL controller, from the shell or a script: connect, check, stream, resume, frame.

This is what ``egg machine stream|status|frame`` call. ``port`` may be a URL for
:func:`machines.link.open_port` or an open pyserial-compatible object (e.g. a
:class:`machines.sim_link.SimSerial`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from egg.contracts import journal as journal_mod
from egg.errors import EggError, EggValueError
from egg.tolerances import tol

from . import preflight, recovery
from . import program as program_mod
from .link import Link, open_port
from .stream import Streamer, StreamOptions, StreamResult
from .timing import program_time


def connect(port, baud: int = 115200, wake_s: float = 2.0, reset: bool = False) -> Link:
    """Open (if a URL) and wake the controller; ``link.info`` holds banner, version and buffer sizes.

    ``reset``: send a confirmed soft reset first (:func:`machines.recovery.reset`), for a controller
    halted after a limit alarm, which answers nothing else."""
    if isinstance(port, str):
        port = open_port(port, baud=baud)
    link = Link(port)
    if reset:
        try:
            recovery.reset(link)
        except BaseException:
            link.close()
            raise
    link.wake(wait_s=wake_s)
    return link


def warn(text: str) -> None:
    print(f"egg machine: warning: {text}", file=sys.stderr)


def prepare(link: Link, program: program_mod.Program, allow_alarm: bool = False, check: bool = True,
            warn=warn) -> preflight.ControllerSetup:
    """Refuse to start on a locked or busy controller, with unsafe settings, or with a job that does
    not fit the machine or would be read differently (:mod:`machines.preflight`); returns the setup.

    ``check=False`` (``--no-settings-check``) is for controllers that do not answer ``$$``: the
    sender then cannot verify laser mode, power range and extent, and says so through ``warn``."""
    state = recovery.query(link)
    if state.locked and not allow_alarm:
        raise EggError(f"{state.describe()}; then stream again (or pass --home / --unlock to the stream)")
    if state.state.split(":")[0] not in ("Idle", "Alarm"):
        raise EggError(f"the controller is busy (state {state.state}): wait until it is idle, or stop it "
                       "(`egg machine reset --port URL`) before starting a job")
    if not check:
        warn("settings not checked (--no-settings-check): make sure laser mode ($32=1) is on, $30 matches the "
             "file's S range and the job fits the machine's travel")
        return preflight.ControllerSetup()
    setup = preflight.read_setup(link, link.settings())
    problems = preflight.problems(program, setup)
    if problems:
        raise EggError("; ".join(problems))
    for note in preflight.notes(setup):
        warn(note)
    return setup


def estimate(program: program_mod.Program, settings: dict | None, planner_blocks: int) -> list[float]:
    """Planner-ideal completion time (s) of every program line on a controller with ``settings``."""
    return program_time(program, settings, planner_blocks)[1]


def resume_start(link: Link, program: program_mod.Program, journal_path, setup: preflight.ControllerSetup,
                 warn=warn) -> tuple[int, tuple | None]:
    """Where to resume from the journal: (program index, work position the head stopped at on that
    line or None), after checking that the head is where the journal says; raises (nothing has
    moved) when it cannot be trusted:

    - the lines before the resume point must be those that ran (``prefix_sha256``; a file edited
      only after the resume point is fine, with a warning);
    - the work offset (WCO) must be the one the job ran with;
    - the position: after a lost link, an idle controller standing at the end of a line it was
      sent after the last one known to have run (it went on alone) resumes after that line; one still
      where the job stopped (a feed hold and reset keep the position) resumes there, finishing a
      line cut short; a job that ran homed also resumes on a controller homed on this link (from
      the last line known to have run). Otherwise (a board that reset and was not homed) the
      position is unknown: refused."""
    if not journal_path or not Path(journal_path).is_file():
        raise EggError(f"no journal at {journal_path}: nothing to resume; stream the job without --resume")
    rec = journal_mod.read(journal_path)
    if rec.state == "done":
        raise EggError(f"{journal_path}: the job already finished; stream it without --resume to run it again")
    start = rec.resume_index
    if rec.sha256 != program.sha256:
        if not rec.prefix_sha256 or start > len(program.lines) or program.prefix_sha256(start) != rec.prefix_sha256:
            raise EggError(f"{journal_path}: the journal belongs to a different version of {rec.program}: the lines "
                           f"before the resume point (file line {rec.last_executed_line}) changed; restore them, or "
                           "stream the job from the start (--start-line N starts at a chosen line)")
        warn(f"{rec.program} changed after the resume point; resuming with the edited lines")
    if not setup.settings:
        warn("resuming without the position check (--no-settings-check): make sure the head is where the job stopped")
        return start, None
    state = recovery.query(link)
    mpos = state.status.mpos if state.status is not None else None
    wco = setup.work_offset
    problems = []
    if rec.work_offset_mm is not None and _far(wco, rec.work_offset_mm):
        problems.append(f"the work offset is now {_xyz(wco)} mm but the job ran with {_xyz(rec.work_offset_mm)} mm "
                        "(a reset clears G92): restore it (G10 L2 P1 X.. Y.. or G92) before resuming")
    elif mpos is not None:
        here = tuple(m - w for m, w in zip(mpos, wco))
        if state.state == "Idle" and rec.state == "lost":  # no confirmed stop: it may have run on
            last = min(rec.last_sent_index, len(program.lines) - 1)
            for j in range(last, rec.last_executed_index, -1):
                line = program.lines[j]
                if line.motion and not _far(here, line.end):
                    return j + 1, None  # it ran on to the end of line j after the link was lost
        if rec.machine_position_mm is not None and not _far(mpos, rec.machine_position_mm):
            return _stopped_on(program, start, rec.last_sent_index, here, _on_line_mm(setup.settings))
    if not problems:
        if rec.homed and link.homed:
            return start, None
        where = _xyz(mpos) if mpos else "unknown"
        was = _xyz(rec.machine_position_mm) if rec.machine_position_mm else "not recorded"
        problems.append(f"the machine position is {where} mm but the job stopped at {was} mm and "
                        + ("this controller was not homed on this link: stream with --home --resume"
                           if rec.homed else "the job did not run homed, so positions cannot be matched: restart "
                           "the job from its first line, or home before every run (--home)"))
    raise EggError("refusing to resume (nothing moved): " + "; ".join(problems))


def _on_line_mm(settings: dict) -> float:
    """How far (mm) a head stopped on a line may lie off it: ``tol.machine_on_line``, but at least
    1.5 steps of the coarsest of X and Y (``$100``/``$101`` steps/mm): a reset mid-move stops the
    Bresenham stepping up to a step off the straight line (seen on GRBL 1.1h: 0.002 mm off at
    250 steps/mm, where 0.002 mm alone missed the line and the resume went back to its start)."""
    steps = [settings[k] for k in (100, 101) if settings.get(k, 0) > 0]
    return max(tol.machine_on_line, 1.5 / min(steps)) if steps else tol.machine_on_line


def _stopped_on(program: program_mod.Program, start: int, last_sent: int, here: tuple,
                on_line_mm: float = tol.machine_on_line) -> tuple[int, tuple | None]:
    """(line to resume at, where on it the head stands): the first straight move from ``start`` on
    (status reports lag the motion, so the head may be a line or two further) that the head at
    ``here`` (work mm) lies on within ``on_line_mm``; at its very end the next line starts there."""
    for j in range(start, min(last_sent, len(program.lines) - 1) + 1):
        if program.stop_on(j, here, on_line_mm):
            end = program.lines[j].end
            if max(abs(x - y) for x, y in zip(here, end)) <= on_line_mm:
                return j + 1, None
            return j, here
    return start, None


def _far(a, b) -> bool:
    return max(abs(x - y) for x, y in zip(a, b)) > tol.machine_position


def _xyz(p) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def stream(link: Link, program: program_mod.Program, options: StreamOptions = StreamOptions(), resume: bool = False,
           progress=None, control=None, with_estimate: bool = True,
           observer=None, check_settings: bool = True, start_line: int | None = None,
           warn=warn) -> tuple[StreamResult, Streamer]:
    """Check the controller and stream ``program``; with ``resume``, start from the journal's path
    boundary once :func:`resume_start` trusts the head's position; with ``start_line`` (a file line,
    1-based), start there with the modal state rebuilt (:meth:`machines.program.Program.resume_lines`)."""
    setup = prepare(link, program, check=check_settings, warn=warn)
    start, at = 0, None
    if resume and start_line is not None:
        raise EggValueError("--resume and --start-line exclude each other: the journal gives the resume point")
    if resume:
        start, at = resume_start(link, program, options.journal, setup, warn=warn)
    elif start_line is not None:
        start = program.index_of_line(start_line)
    est = estimate(program, setup.settings, link.info.planner_blocks) if with_estimate else None
    streamer = Streamer(link, program, options, start=start, progress=progress, control=control, estimate=est,
                        setup=setup, at=at)
    if observer:
        observer(streamer)
    return streamer.run(), streamer


def dry_run(link: Link, program: program_mod.Program, progress=None, check_settings: bool = True) -> StreamResult:
    """Validate the job in GRBL's check mode (``$C``): parsed and answered, nothing moves."""
    setup = prepare(link, program, check=check_settings)
    return Streamer(link, program, StreamOptions(check_mode=True), progress=progress, setup=setup).run()


def frame(link: Link, bounds_mm: tuple, feed_mm_min: float = 3000.0, marks_mm=(), power: float = 0.0) -> StreamResult:
    """Trace the bounding box (xmin, ymin, xmax, ymax, mm) with the beam off (M5 and S0), or at
    the share ``power`` of the controller's full power $30 (constant M3), then visit the
    registration marks ``marks_mm`` (a 2 s stop over each, beam off)."""
    from .gcode import frame as frame_gcode

    s_full = link.settings().get(30, 1000.0) if power > 0 else 0.0
    prog = program_mod.parse(frame_gcode(bounds_mm, feed_mm_min, marks_mm, power_s=power * s_full))
    setup = prepare(link, prog)
    return Streamer(link, prog, StreamOptions(), setup=setup).run()
