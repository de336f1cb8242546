"""``egg machine``: G-code, streaming, status, framing, Trotec spooling and the simulator.

A thin layer (the vpype pattern): each action parses its flags (lengths and speeds through
:mod:`egg.units`), calls one function of :mod:`machines.commands` and prints. Heavy imports happen
inside the handlers so ``egg --help`` stays fast.
"""

from __future__ import annotations

import sys

from egg.progress import is_terminal
from egg.units import FEED_HELP, LENGTH_HELP, count_arg, feed_arg, length_arg, number_arg

#: mm/min per (metre per second)
_MM_MIN_PER_M_S = 60000.0




def register(subparsers) -> None:
    p = subparsers.add_parser("machine", help="laser links: G-code, GRBL streaming, Trotec job spooling, a GRBL simulator")
    sub = p.add_subparsers(dest="machine_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    def common_job(q, out_help="where G-code made from a fab job or vector job goes (default: machine/ beside the fab folder)"):
        q.add_argument("input", help="fab/job.json, a segment vector job (.json) or a G-code file")
        q.add_argument("--segment", help="which segment of fab/job.json: N (0-based overall) or PANEL:INDEX; default all")
        q.add_argument("--machine", default="auto",
                       help="machine profile id (machines/data/machines.toml); default auto: the smallest GRBL bed that fits")
        q.add_argument("--material", help="material id of the process table; default: the one the vector job names")
        q.add_argument("--m3", action="store_true", help="constant power M3 instead of dynamic M4")
        q.add_argument("--s-max", type=number_arg(0.0, 1e6, lo_open=True, kind="s-max"),
                       help="S of full power (the controller's $30); default from the profile")
        q.add_argument("--gcode-dir", help=out_help)
        q.add_argument("--force", action="store_true", help="write into an output folder that holds other files (beside them)")

    def lock_args(q):
        q.add_argument("--unlock", action="store_true", help="clear an alarm lock ($X) first, on the same connection")
        q.add_argument("--home", action="store_true", help="run the homing cycle ($H) first, on the same connection")

    def port_args(q):
        q.add_argument("--port", required=True, help="serial URL: /dev/ttyUSB0, socket://HOST:PORT, rfc2217://..., loop://")
        q.add_argument("--baud", type=count_arg(50, 4_000_000, kind="baud"), default=115200, help="baud rate (default 115200)")
        q.add_argument("--wake", type=number_arg(0.0, 60.0, kind="wake (s)"), default=2.0,
                       help="seconds to wait for the banner after wake-up (default 2)")

    g = sub.add_parser("gcode", help="write GRBL laser G-code, one .gcode per segment")
    common_job(g)
    g.add_argument("--out", required=True, help="output .gcode file (one segment; - for standard output) or folder")
    g.set_defaults(func=_gcode)

    s = sub.add_parser("stream", help="stream G-code to a GRBL controller (character counting, faults, journal)")
    common_job(s)
    port_args(s)
    s.add_argument("--resume", action="store_true", help="continue an interrupted job from its journal")
    s.add_argument("--journal", help="journal file (default FILE.journal.json next to the G-code)")
    s.add_argument("--on-error", choices=("stop", "skip"), default="stop", help="on error:N stop safely (default) or skip the line")
    s.add_argument("--check", action="store_true", help="dry run in GRBL check mode ($C): nothing moves")
    s.add_argument("--yes", action="store_true", help="do not wait for the operator between segments")
    s.add_argument("--no-settings-check", action="store_true",
                   help="for controllers that do not answer $$: skip the laser-mode and $30 check (warns)")
    s.add_argument("--set", action="append", default=[], metavar="N=V",
                   help="write setting $N=V before the job (send-response), e.g. --set 32=1 for laser mode")
    s.add_argument("--start-line", type=count_arg(1, None, kind="line"), metavar="N",
                   help="start at line N of the G-code file (1-based) with the modal state rebuilt, beam off to its start")
    lock_args(s)
    s.set_defaults(func=_stream)

    st = sub.add_parser("status", help="connect, report banner, buffers, state, offsets and settings check")
    port_args(st)
    st.add_argument("--set", action="append", default=[], metavar="N=V", help="write setting $N=V (send-response)")
    lock_args(st)
    st.set_defaults(func=_status)

    for action, text in (("reset", "soft reset (0x18) confirmed by the banner, sent again if GRBL discarded it; "
                                   "says what the controller is in"),
                         ("unlock", "clear the alarm lock ($X) after checking the head position"),
                         ("home", "run the homing cycle ($H) and report the state after it")):
        r = sub.add_parser(action, help=text)
        port_args(r)
        r.set_defaults(func=_recover, action=action)

    f = sub.add_parser("frame", help="trace the job's bounding box with the beam off")
    common_job(f)
    port_args(f)
    f.add_argument("--feed", type=feed_arg(), default=3000.0, help=f"framing feed, {FEED_HELP} (default 3000)")
    f.add_argument("--marks", action="store_true", help="then stop 2 s over each registration mark of the segment")
    f.add_argument("--power", type=number_arg(0.0, 5.0, kind="framing power (%)"), default=0.0, metavar="PCT",
                   help="trace the box at PCT %% of full power (M3, at most 5 %%) for diode lasers without a pointer")
    f.set_defaults(func=_frame)

    c = sub.add_parser("console", help="technician's chores: list ports, reset/unlock/home, jog, set the work zero")
    c.add_argument("--port", help="serial URL (not needed for --list-ports)")
    c.add_argument("--baud", type=count_arg(50, 4_000_000, kind="baud"), default=115200, help="baud rate (default 115200)")
    c.add_argument("--wake", type=number_arg(0.0, 60.0, kind="wake (s)"), default=2.0, help="seconds to wait for the banner")
    c.add_argument("--list-ports", action="store_true", help="list this computer's serial ports")
    c.add_argument("--reset", action="store_true", help="confirmed soft reset first")
    lock_args(c)
    c.add_argument("--jog", nargs=2, type=length_arg(), metavar=("DX", "DY"), help=f"jog the head by DX DY, beam off ({LENGTH_HELP})")
    c.add_argument("--keys", action="store_true", help="hold-to-jog with the arrow keys on this terminal (q quits)")
    c.add_argument("--jog-feed", type=feed_arg(), default=1000.0, help=f"jog feed, {FEED_HELP} (default 1000)")
    c.add_argument("--set-zero", metavar="AXES", help="make the head's position the work zero (G54) on AXES, e.g. XY")
    c.set_defaults(func=_console)

    sp = sub.add_parser("spool", help="write Trotec-style job folders and place them in a queue folder, in order")
    sp.add_argument("input", help="fab/job.json or a segment vector job")
    sp.add_argument("--queue", required=True, help="the job software's queue folder")
    sp.add_argument("--jobs", help="where the job folders are written (default: machine/trotec/ beside the fab folder)")
    sp.add_argument("--machine", default="auto", help="Trotec machine profile id (default auto: the smallest bed that fits)")
    sp.add_argument("--material", help="material id of the process table; default: the one the vector job names")
    sp.add_argument("--yes", action="store_true", help="do not wait for the operator between segments")
    sp.add_argument("--force", action="store_true", help="write into a jobs folder that holds other files (beside them)")
    sp.set_defaults(func=_spool)

    sm = sub.add_parser("simulate", help="run a job on the GRBL simulator (report, PNG) or serve it on a TCP port")
    sm.add_argument("input", nargs="?", help="G-code, vector job or fab/job.json (omit with --serve)")
    sm.add_argument("--segment", help="segment of fab/job.json (default: the first)")
    sm.add_argument("--machine", default="auto", help="machine profile id (default auto: the smallest GRBL bed that fits);"
                    " the simulator takes its bed, speeds and acceleration")
    sm.add_argument("--material", help="material id of the process table")
    sm.add_argument("--m3", action="store_true", help="constant power M3 instead of dynamic M4")
    sm.add_argument("--s-max", type=number_arg(0.0, 1e6, lo_open=True, kind="s-max"), help="S of full power ($30)")
    sm.add_argument("--gcode-dir", help="where the G-code made from a job goes (default: machine/ beside the fab folder)")
    sm.add_argument("--force", action="store_true", help="write into an output folder that holds other files")
    sm.add_argument("--png", help="draw the executed toolpath to this PNG")
    sm.add_argument("--report", help="write the simulation report (JSON) here (a special file such as /dev/null is written into)")
    sm.add_argument("--fault", action="append", default=[], metavar="KIND@LINE[:CODE]",
                    help="inject error@N:CODE, alarm@N:CODE, reset@N, disconnect@N or freeze@N (N = G-code line count)")
    sm.add_argument("--buffer-report", action="store_true", help="the simulator reports Bf: in status ($10=3)")
    sm.add_argument("--serve", type=count_arg(0, 65535, kind="port"), metavar="PORT",
                    help="serve the simulator on socket://127.0.0.1:PORT (0 = any)")
    sm.add_argument("--time-scale", type=number_arg(0.0, 1e4, lo_open=True, kind="time scale"), default=1.0,
                    help="with --serve: run the machine this many times faster")
    sm.add_argument("--duration", type=number_arg(0.0, None, lo_open=True, kind="duration (s)"),
                    help="with --serve: stop after this many seconds")
    sm.set_defaults(func=_simulate)


# ---------------------------------------------------------------------- helpers
def _warn(text: str) -> None:
    print(f"egg machine: warning: {text}", file=sys.stderr)


def _machine(args):
    return None if args.machine == "auto" else args.machine


def _settings(items) -> tuple:
    from egg.errors import EggValueError

    out = []
    for item in items:
        try:
            key, value = item.lstrip("$").split("=", 1)
            out.append((int(key), float(value)))
        except ValueError:
            raise EggValueError(f"--set {item!r}: write it as N=V, e.g. --set 32=1") from None
    return tuple(out)


def _progress_printer(streamer_ref):
    """A progress bar with ETA and state on a terminal; one line per segment otherwise (a log)."""
    seen = set()

    def show(step, done, total):
        if not is_terminal(sys.stderr):
            if streamer_ref.get("s") not in seen:
                seen.add(streamer_ref.get("s"))
                sys.stderr.write(f"{step}: {total} lines\n")
            return
        s = streamer_ref.get("s")
        eta = f" ETA {int(s.eta_s // 60)}:{int(s.eta_s % 60):02d}" if s is not None and s.eta_s is not None else ""
        state = f" {s.status.state}" if s is not None and s.status is not None else ""
        width = 24
        bar = "#" * int(width * done / max(total, 1))
        sys.stderr.write(f"\r{step} [{bar:<{width}}] {done}/{total}{eta}{state}   ")
        sys.stderr.flush()
    return show


def _print_segments(doc) -> int:
    for seg in doc["segments"]:
        print(seg["message"])
        if seg.get("status") not in ("done", "checked", "not started") and "resume_index" in seg:
            print(f"  last acknowledged line {seg['last_acked_line']}, last executed line {seg['last_executed_line']}, "
                  f"resume from program line index {seg['resume_index']}", file=sys.stderr)
    return 0 if doc["ok"] else 1


def _operator(state: dict):
    """Wait for the operator at the terminal between segments; a closed standard input stops the job
    (``state["closed"]`` is set) instead of raising EOFError at the prompt."""
    def wait(prompt: str) -> bool:
        if is_terminal(sys.stderr):
            sys.stderr.write("\n")
        try:
            input(prompt)
        except EOFError:
            state["closed"] = True
            return False
        return True
    return wait


# ---------------------------------------------------------------------- handlers
def _gcode(args) -> int:
    from .commands import run_gcode

    doc = run_gcode(args.input, args.out, machine=_machine(args), segment=args.segment, laser="M3" if args.m3 else "M4",
                    material=args.material, s_max=args.s_max, force=args.force, warn=_warn)
    if args.out != "-":
        for f in doc["files"]:
            print(f["path"])
    return 0


def _stream(args) -> int:
    from .commands import run_stream

    ref, state = {}, {}
    with _ctrl_c_aborts() as control:
        doc = run_stream(args.input, args.port, segment=args.segment, machine=_machine(args), material=args.material,
                         laser="M3" if args.m3 else "M4", s_max=args.s_max, baud=args.baud, wake_s=args.wake,
                         resume=args.resume, journal_path=args.journal, on_error=args.on_error, check=args.check,
                         settings=_settings(args.set), check_settings=not args.no_settings_check,
                         gcode_dir=args.gcode_dir, force=args.force, wait=None if args.yes else _operator(state),
                         progress=_progress_printer(ref), control=control, observer=lambda s: ref.__setitem__("s", s),
                         warn=_warn, unlock=args.unlock, home=args.home, start_line=args.start_line)
    if is_terminal(sys.stderr):
        sys.stderr.write("\n")
    for key, value in _settings(args.set):
        print(f"set ${key}={value:g}")
    rc = _print_segments(doc)
    if state.get("closed"):
        from egg.errors import EggError

        nxt = next(seg["key"] for seg in doc["segments"] if seg["status"] == "not started")
        raise EggError(f"standard input is closed, so nobody confirmed the next segment: stopped before {nxt} (the "
                       "segments done are in their journals); run from a terminal, or pass --yes to go on without waiting")
    return rc


class _ctrl_c_aborts:
    """While streaming: Ctrl-C aborts (feed hold, then soft reset) instead of killing the sender, and on a
    terminal the operator may type ``h`` (hold), ``r`` (resume) or ``a`` (abort) followed by Enter."""

    KEYS = {"h": "hold", "hold": "hold", "r": "resume", "resume": "resume", "a": "abort", "abort": "abort",
            "f+": "feed+10", "f-": "feed-10", "f0": "feed-reset", "p+": "power+10", "p-": "power-10", "p0": "power-reset"}

    def __enter__(self):
        import signal

        self.flag = False
        try:
            self.old = signal.signal(signal.SIGINT, self.on_interrupt)
        except ValueError:  # not in the main thread (tests): no keyboard control
            self.old = None
        self.tty = is_terminal(sys.stdin)
        if self.tty:
            sys.stderr.write("keys: h Enter = feed hold, r Enter = resume, a Enter or Ctrl-C = abort; f+ f- f0 = feed "
                             "override +10 % -10 % 100 %, p+ p- p0 = laser power override\n")
        return self.control if self.old is not None else None

    def on_interrupt(self, signum, frame):
        self.flag = True

    def control(self):
        if self.flag:
            self.flag = False
            return "abort"
        if self.tty:
            import select

            try:
                ready, _, _ = select.select([sys.stdin], [], [], 0)
            except (OSError, ValueError):  # e.g. Windows consoles: keys unavailable, Ctrl-C still works
                self.tty = False
                return None
            if ready:
                return self.KEYS.get(sys.stdin.readline().strip().lower())
        return None

    def __exit__(self, *exc):
        import signal

        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)


class _TerminalKeys:
    """Key presses from this terminal without Enter (cbreak mode, restored on exit): arrow keys as
    ``up``/``down``/``left``/``right`` (with auto-repeat while held), ``q`` as ``quit``."""

    def __init__(self, wanted: bool):
        self.wanted, self.saved = wanted, None

    def __enter__(self):
        if not self.wanted:
            return self
        if not is_terminal(sys.stdin):
            from egg.errors import EggValueError

            raise EggValueError("--keys needs a terminal on standard input (it reads the arrow keys); use --jog DX DY")
        import termios
        import tty

        self.saved = termios.tcgetattr(sys.stdin.fileno())
        tty.setcbreak(sys.stdin.fileno())
        sys.stderr.write("hold an arrow key to jog, q to quit\n")
        return self

    def next_key(self, timeout):
        import os
        import select

        from .console import ARROWS

        fd = sys.stdin.fileno()
        if not select.select([fd], [], [], timeout)[0]:
            return None
        data = os.read(fd, 1)
        if data == b"\x1b":  # an escape sequence: the rest follows at once
            while select.select([fd], [], [], 0.01)[0] and len(data) < 3:
                data += os.read(fd, 1)
        text = data.decode(errors="replace")
        return "quit" if text in ("q", "Q", "\x04") else ARROWS.get(text, text)

    def __exit__(self, *exc):
        if self.saved is not None:
            import termios

            termios.tcsetattr(sys.stdin.fileno(), termios.TCSADRAIN, self.saved)


def _status(args) -> int:
    from .commands import run_status

    doc = run_status(args.port, baud=args.baud, wake_s=args.wake, settings=_settings(args.set), unlock=args.unlock,
                     home=args.home)
    _print_controller(doc)
    for key, value in _settings(args.set):
        print(f"set ${key}={value:g}")
    values = doc["settings"]
    print(f"work offset {doc['system']} + G92: {doc['work_offset_mm']} mm; modal {doc['modal']}")
    print(f"laser mode $32={values.get(32, 0):g}, full power $30={values.get(30, 0):g}, "
          f"max rate $110={values.get(110, 0):g} mm/min, accel $120={values.get(120, 0):g} mm/s^2, "
          f"travel $130={values.get(130, 0):g} x $131={values.get(131, 0):g} mm, soft limits $20={values.get(20, 0):g}")
    if int(values.get(32, 0)) != 1:
        print("WARNING: laser mode is off; enable it with --set 32=1 before any laser job")
    return 0 if doc["ok"] else 1


def _print_controller(doc) -> None:
    print(f"controller: {doc['banner'] or 'no banner seen'} (version {doc['version']}), RX buffer {doc['rx_buffer']} "
          f"bytes, planner {doc['planner_blocks']} blocks")
    print(f"state: {doc['controller']}")


def _console(args) -> int:
    from .commands import run_console

    jog = tuple(v * 1000.0 for v in args.jog) if args.jog else None  # length_arg gives metres
    with _TerminalKeys(args.keys) as keys:
        doc = run_console(args.port, baud=args.baud, wake_s=args.wake, list_ports=args.list_ports, jog_mm=jog,
                          jog_feed_mm_min=args.jog_feed, set_zero=args.set_zero, reset=args.reset, unlock=args.unlock,
                          home=args.home, keys=keys.next_key if args.keys else None,
                          on_stop=lambda st: print(f"{st.describe()}", file=sys.stderr))
    for p in doc.get("ports", []):
        print(f"{p['device']}\t{p['description']}\t{p['hwid']}")
    if "ports" in doc and not doc["ports"]:
        print("no serial ports found")
    if "controller" in doc:
        _print_controller(doc)
        print(f"work offset {doc['work_offset_mm']} mm")
    return 0 if doc["ok"] else 1


def _recover(args) -> int:
    from .commands import run_recover

    doc = run_recover(args.port, args.action, baud=args.baud, wake_s=args.wake)
    _print_controller(doc)
    return 0 if doc["ok"] else 1


def _frame(args) -> int:
    from .commands import run_frame

    doc = run_frame(args.input, args.port, segment=args.segment, machine=_machine(args), material=args.material,
                    feed_mm_min=args.feed, marks=args.marks, baud=args.baud, wake_s=args.wake,
                    gcode_dir=args.gcode_dir, force=args.force, announce=print, power_pct=args.power)
    for seg in doc["segments"]:
        print(seg["message"])
    return 0 if doc["ok"] else 1


def _spool(args) -> int:
    from egg.progress import stderr_progress

    from .commands import run_spool

    state = {}

    def wait(prompt: str) -> bool:
        print(prompt)
        try:
            return input("Press Enter when ready for the next job (q stops): ").strip().lower() != "q"
        except EOFError:
            state["closed"] = True
            return False

    doc = run_spool(args.input, args.queue, jobs_dir=args.jobs, machine=_machine(args), material=args.material,
                    wait=None if args.yes else wait, progress=stderr_progress(), force=args.force)
    print(f"{len(doc['placed'])} of {len(doc['jobs'])} jobs placed in {args.queue}")
    if state.get("closed"):
        from egg.errors import EggError

        raise EggError(f"standard input is closed, so nobody confirmed the next job: {len(doc['placed'])} of "
                       f"{len(doc['jobs'])} placed; run from a terminal, or pass --yes to place every job without waiting")
    return 0 if doc["ok"] else 1


def _parse_fault(text: str):
    from egg.errors import EggValueError

    from .grbl_sim import Fault

    try:
        kind, rest = text.split("@", 1)
        line, _, code = rest.partition(":")
        if kind not in ("error", "alarm", "reset", "disconnect", "freeze") or int(line) < 1 or (code and int(code) < 0):
            raise ValueError
        return Fault(kind, line=int(line), code=int(code) if code else 0)
    except ValueError:
        raise EggValueError(f"--fault {text!r}: write KIND@LINE[:CODE] with KIND error, alarm, reset, disconnect or freeze, "
                            "LINE from 1, e.g. error@120:22") from None


def _simulate(args) -> int:
    from egg.errors import EggValueError

    faults = [_parse_fault(f) for f in args.fault]
    if args.serve is not None:
        from .sim_link import serve

        serve(args.serve, faults=faults, buffer_report=args.buffer_report, time_scale=args.time_scale,
              duration_s=args.duration, ready=lambda url: print(url, flush=True))
        return 0
    if not args.input:
        raise EggValueError("give a job to simulate, or --serve PORT to serve the simulator")
    from .commands import run_simulate

    rep = run_simulate(args.input, segment=args.segment, machine=_machine(args), material=args.material,
                       laser="M3" if args.m3 else "M4", s_max=args.s_max, png=args.png, report=args.report,
                       faults=faults, buffer_report=args.buffer_report, gcode_dir=args.gcode_dir, force=args.force,
                       warn=_warn)
    for k, v in rep.items():
        if k != "moves":
            print(f"{k}: {v}")
    return 0 if rep["status"] == "done" else 1
