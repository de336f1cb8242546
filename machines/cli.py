"""``egg machine``: G-code, streaming, status, framing, Trotec spooling and the simulator.

A thin layer (the vpype pattern): each action parses flags and calls the library in machines/.
Heavy imports happen inside the handlers so ``egg --help`` stays fast.
"""

from __future__ import annotations

import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("machine", help="laser links: G-code, GRBL streaming, Trotec job spooling, a GRBL simulator")
    sub = p.add_subparsers(dest="machine_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    def common_job(q):
        q.add_argument("input", help="fab/job.json, a segment vector job (.json) or a G-code file")
        q.add_argument("--segment", help="which segment of fab/job.json: N (0-based overall) or PANEL:INDEX; default all")
        q.add_argument("--machine", default="auto",
                       help="machine profile id (machines/data/machines.toml); default auto: the smallest GRBL bed that fits")
        q.add_argument("--material", help="material preset id; default: the one the vector job names")
        q.add_argument("--m3", action="store_true", help="constant power M3 instead of dynamic M4")
        q.add_argument("--s-max", type=float, help="S of full power (the controller's $30); default from the profile")

    def port_args(q):
        q.add_argument("--port", required=True, help="serial URL: /dev/ttyUSB0, socket://HOST:PORT, rfc2217://..., loop://")
        q.add_argument("--baud", type=int, default=115200, help="baud rate (default 115200)")
        q.add_argument("--wake", type=float, default=2.0, help="seconds to wait for the banner after wake-up (default 2)")

    g = sub.add_parser("gcode", help="write GRBL laser G-code, one .gcode per segment")
    common_job(g)
    g.add_argument("--out", required=True, help="output .gcode file (one segment) or folder")
    g.set_defaults(func=_gcode)

    s = sub.add_parser("stream", help="stream G-code to a GRBL controller (character counting, faults, journal)")
    common_job(s)
    port_args(s)
    s.add_argument("--resume", action="store_true", help="continue an interrupted job from its journal")
    s.add_argument("--journal", help="journal file (default FILE.journal.json next to the G-code)")
    s.add_argument("--on-error", choices=("stop", "skip"), default="stop", help="on error:N stop safely (default) or skip the line")
    s.add_argument("--check", action="store_true", help="dry run in GRBL check mode ($C): nothing moves")
    s.add_argument("--yes", action="store_true", help="do not wait for the operator between segments")
    s.add_argument("--gcode-dir", help="where G-code made from a fab job goes (default: gcode/ beside job.json)")
    s.add_argument("--no-settings-check", action="store_true",
                   help="for controllers that do not answer $$: skip the laser-mode and $30 check (warns)")
    s.add_argument("--set", action="append", default=[], metavar="N=V",
                   help="write setting $N=V before the job (send-response), e.g. --set 32=1 for laser mode")
    s.set_defaults(func=_stream)

    st = sub.add_parser("status", help="connect, report banner, buffers, state and settings check")
    port_args(st)
    st.add_argument("--set", action="append", default=[], metavar="N=V", help="write setting $N=V (send-response)")
    st.add_argument("--unlock", action="store_true", help="clear an alarm lock ($X)")
    st.add_argument("--home", action="store_true", help="run the homing cycle ($H)")
    st.set_defaults(func=_status)

    f = sub.add_parser("frame", help="trace the job's bounding box with the beam off")
    common_job(f)
    port_args(f)
    f.add_argument("--feed", type=float, default=3000.0, help="framing feed in mm/min (default 3000)")
    f.add_argument("--marks", action="store_true", help="then stop 2 s over each registration mark of the segment")
    f.set_defaults(func=_frame)

    sp = sub.add_parser("spool", help="write Trotec-style job folders and place them in a queue folder, in order")
    sp.add_argument("input", help="fab/job.json or a segment vector job")
    sp.add_argument("--queue", required=True, help="the job software's queue folder")
    sp.add_argument("--jobs", help="where the job folders are written (default: trotec/ beside the input)")
    sp.add_argument("--machine", default="auto", help="Trotec machine profile id (default auto: the smallest bed that fits)")
    sp.add_argument("--material", help="material preset id; default: the one the vector job names")
    sp.add_argument("--yes", action="store_true", help="do not wait for the operator between segments")
    sp.set_defaults(func=_spool)

    sm = sub.add_parser("simulate", help="run a job on the GRBL simulator (report, PNG) or serve it on a TCP port")
    sm.add_argument("input", nargs="?", help="G-code, vector job or fab/job.json (omit with --serve)")
    sm.add_argument("--segment", help="segment of fab/job.json (default: the first)")
    sm.add_argument("--machine", default="auto", help="machine profile id (default auto: the smallest GRBL bed that fits);"
                    " the simulator takes its bed, speeds and acceleration")
    sm.add_argument("--material", help="material preset id")
    sm.add_argument("--m3", action="store_true")
    sm.add_argument("--s-max", type=float)
    sm.add_argument("--png", help="draw the executed toolpath to this PNG")
    sm.add_argument("--report", help="write the simulation report (JSON) here")
    sm.add_argument("--fault", action="append", default=[], metavar="KIND@LINE[:CODE]",
                    help="inject error@N:CODE, alarm@N:CODE, reset@N or disconnect@N (N = G-code line count)")
    sm.add_argument("--buffer-report", action="store_true", help="the simulator reports Bf: in status ($10=3)")
    sm.add_argument("--serve", type=int, metavar="PORT", help="serve the simulator on socket://127.0.0.1:PORT (0 = any)")
    sm.add_argument("--time-scale", type=float, default=1.0, help="with --serve: run the machine this many times faster")
    sm.add_argument("--duration", type=float, help="with --serve: stop after this many seconds")
    sm.set_defaults(func=_simulate)


# ---------------------------------------------------------------------- helpers
def _programs(args, out_dir: Path | None = None, single_out: Path | None = None):
    """[(key, Program, path)] for the input: G-code directly, vector jobs and fab jobs via generate."""
    from egg.errors import EggValueError
    from egg.files import write_atomic

    from . import gcode, presets, program, vectorjob

    path = Path(args.input)
    if path.suffix.lower() in (".gcode", ".nc", ".ngc", ".gc", ".txt"):
        if getattr(args, "segment", None):
            raise EggValueError("--segment applies to fab/job.json, not to a G-code file")
        return [(path.stem, program.read(path), path, None)]
    if not path.is_file():
        from egg.errors import EggFileError
        raise EggFileError(f"{path}: no such file; give fab/job.json, a vector job or a .gcode file")
    opts = gcode.GcodeOptions(laser="M3" if args.m3 else "M4")
    if vectorjob.is_fab_job(path):
        segs = vectorjob.select_segments(vectorjob.fab_segments(path), args.segment)
        jobs = [(s.key, vectorjob.read(s.vector)) for s in segs]
        out_dir = out_dir or path.parent / "gcode"
    else:
        jobs = [(path.stem, vectorjob.read(path))]
        out_dir = out_dir or path.parent
    if single_out is not None and len(jobs) != 1:
        raise EggValueError(f"the input has {len(jobs)} segments; give --out a folder or pick one with --segment")
    out = []
    for key, job in jobs:
        machine = presets.machine_for_bed(job.bed_mm) if args.machine == "auto" else presets.machine(args.machine)
        if args.s_max:
            import dataclasses
            machine = dataclasses.replace(machine, s_max=args.s_max)
        material = presets.material(args.material or job.material)
        if material.warning:
            print(f"egg machine: warning: {material.id}: {material.warning}", file=sys.stderr)
        text = gcode.generate(job, material, machine, opts)
        target = single_out if single_out is not None else out_dir / f"{key}.gcode"
        if not target.is_file() or target.read_text() != text:
            write_atomic(target, text)
        out.append((key, program.parse(text, path=str(target)), target, job))
    return out


def _progress_printer(streamer_ref):
    def show(step, done, total):
        s = streamer_ref.get("s")
        eta = f" ETA {int(s.eta_s // 60)}:{int(s.eta_s % 60):02d}" if s is not None and s.eta_s is not None else ""
        state = f" {s.status.state}" if s is not None and s.status is not None else ""
        width = 24
        bar = "#" * int(width * done / max(total, 1))
        sys.stderr.write(f"\r{step} [{bar:<{width}}] {done}/{total}{eta}{state}   ")
        sys.stderr.flush()
    return show


def _print_result(res) -> int:
    print(res.message)
    if res.status not in ("done", "checked"):
        print(f"  last acknowledged line {res.last_acked_line}, last executed line {res.last_executed_line}, "
              f"resume from program line index {res.resume_index}", file=sys.stderr)
    return 0 if res.ok else 1


# ---------------------------------------------------------------------- handlers
def _gcode(args) -> int:
    out = Path(args.out)
    single = out.suffix.lower() in (".gcode", ".nc", ".ngc")
    if Path(args.input).suffix.lower() in (".gcode", ".nc", ".ngc", ".gc"):
        from egg.errors import EggValueError
        raise EggValueError(f"{args.input} is G-code already; give fab/job.json or a segment vector job")
    for _, _, p, _ in _programs(args, out_dir=None if single else out, single_out=out if single else None):
        print(p)
    return 0


def _stream(args) -> int:
    from . import journal, session
    from .stream import StreamOptions

    progs = _programs(args, out_dir=Path(args.gcode_dir) if args.gcode_dir else None)
    link = session.connect(args.port, baud=args.baud, wake_s=args.wake)
    ref = {}
    rc = 0
    try:
        _apply_settings(link, args.set)
        for k, (key, prog, path, _) in enumerate(progs):
            if k > 0 and not args.yes:
                input(f"Segment {key} next: push the panel through and re-align it, then press Enter (Ctrl-C stops) ")
            opts = StreamOptions(on_error=args.on_error, journal=args.journal if (args.journal and len(progs) == 1)
                                 else str(journal.default_path(path)), port_name=args.port)
            show = _progress_printer(ref)
            with _ctrl_c_aborts() as control:
                if args.check:
                    res = session.dry_run(link, prog, progress=show, check_settings=not args.no_settings_check)
                else:
                    res, _ = session.stream(link, prog, opts, resume=args.resume, observer=lambda s: ref.__setitem__("s", s),
                                            progress=show, control=control, check_settings=not args.no_settings_check)
            sys.stderr.write("\n")
            rc = _print_result(res)
            if rc:
                break
    finally:
        link.close()
    return rc


def _apply_settings(link, items) -> None:
    from egg.errors import EggValueError

    for item in items:
        try:
            key, value = item.lstrip("$").split("=", 1)
            key, value = int(key), float(value)
        except ValueError:
            raise EggValueError(f"--set {item!r}: write it as N=V, e.g. --set 32=1") from None
        link.write_setting(key, value)
        print(f"set ${key}={value:g}")


class _ctrl_c_aborts:
    """While streaming: Ctrl-C aborts (feed hold, then soft reset) instead of killing the sender, and on a
    terminal the operator may type ``h`` (hold), ``r`` (resume) or ``a`` (abort) followed by Enter."""

    KEYS = {"h": "hold", "hold": "hold", "r": "resume", "resume": "resume", "a": "abort", "abort": "abort"}

    def __enter__(self):
        import signal

        self.flag = False
        try:
            self.old = signal.signal(signal.SIGINT, self._on_int)
        except ValueError:  # not in the main thread (tests): no keyboard control
            self.old = None
        try:
            self.tty = sys.stdin is not None and sys.stdin.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        if self.tty:
            sys.stderr.write("keys: h Enter = feed hold, r Enter = resume, a Enter or Ctrl-C = abort\n")
        return self.control if self.old is not None else None

    def _on_int(self, signum, frame):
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


def _status(args) -> int:
    from . import session

    link = session.connect(args.port, baud=args.baud, wake_s=args.wake)
    try:
        info = link.info
        print(f"controller: {info.banner or 'no banner seen'} (version {info.version}), RX buffer {info.rx_buffer} bytes, "
              f"planner {info.planner_blocks} blocks")
        if args.unlock:
            print("unlock ($X):", link.command("$X")[0])
        if args.home:
            print("home ($H):", link.command("$H", timeout=120.0)[0])
        _apply_settings(link, args.set)
        st = link.status()
        print(f"state: {st.state}, position {st.position}")
        settings = link.settings()
        print(f"laser mode $32={settings.get(32, 0):g}, full power $30={settings.get(30, 0):g}, "
              f"max rate $110={settings.get(110, 0):g} mm/min, accel $120={settings.get(120, 0):g} mm/s^2")
        if int(settings.get(32, 0)) != 1:
            print("WARNING: laser mode is off; enable it with --set 32=1 before any laser job")
            return 1
    finally:
        link.close()
    return 0


def _frame(args) -> int:
    from . import session

    progs = _programs(args)
    link = session.connect(args.port, baud=args.baud, wake_s=args.wake)
    try:
        for key, prog, _, job in progs:
            b = prog.bounds()
            marks = job.align_marks_mm if (args.marks and job is not None) else ()
            print(f"framing {key}: x {b[0]:.1f}..{b[2]:.1f} mm, y {b[1]:.1f}..{b[3]:.1f} mm, beam off"
                  + (f", then {len(marks)} registration marks" if marks else ""))
            res = session.frame(link, b, feed_mm_min=args.feed, marks_mm=marks)
            if _print_result(res):
                return 1
    finally:
        link.close()
    return 0


def _spool(args) -> int:
    from egg.progress import stderr_progress

    from . import presets, trotec, vectorjob
    from .spool import spool

    path = Path(args.input)
    if vectorjob.is_fab_job(path):
        segs = vectorjob.fab_segments(path)
    else:
        job = vectorjob.read(path)
        segs = [vectorjob.Segment(panel="0", index=0, feed_offset_mm=0.0, vector=path, window_mm=(0, 0, 0, 0))]
    jobs_dir = Path(args.jobs) if args.jobs else path.parent / "trotec"
    folders, prev = [], {}
    for seg in segs:
        job = vectorjob.read(seg.vector)
        machine = presets.machine_for_bed(job.bed_mm, "trotec") if args.machine == "auto" else presets.machine(args.machine)
        material = presets.material(args.material or job.material)
        count = sum(1 for s in segs if (s.sheet, s.panel) == (seg.sheet, seg.panel))
        info = trotec.SegmentInfo(panel=seg.panel, index=seg.index, count=count, feed_offset_mm=seg.feed_offset_mm,
                                  previous_offset_mm=prev.get((seg.sheet, seg.panel)), push_mm=seg.push_mm,
                                  kind=seg.sheet)
        prev[(seg.sheet, seg.panel)] = seg.feed_offset_mm
        folders.append(trotec.write_job(job, material, machine, jobs_dir / seg.key, info))

    def wait(prompt: str) -> bool:
        print(prompt)
        try:
            return input("Press Enter when ready for the next job (q stops): ").strip().lower() != "q"
        except EOFError:
            return False

    done = spool(folders, args.queue, wait=None if args.yes else wait, progress=stderr_progress())
    print(f"{len(done)} of {len(folders)} jobs placed in {args.queue}")
    return 0 if len(done) == len(folders) else 1


def _parse_fault(text: str):
    from egg.errors import EggValueError

    from .grbl_sim import Fault

    try:
        kind, rest = text.split("@", 1)
        line, _, code = rest.partition(":")
        if kind not in ("error", "alarm", "reset", "disconnect"):
            raise ValueError
        return Fault(kind, line=int(line), code=int(code) if code else 0)
    except ValueError:
        raise EggValueError(f"--fault {text!r}: write KIND@LINE[:CODE] with KIND error, alarm, reset or disconnect, "
                            "e.g. error@120:22") from None


def _simulate(args) -> int:
    from egg.errors import EggValueError

    from .grbl_sim import GrblSim

    faults = [_parse_fault(f) for f in args.fault]
    if args.serve is not None:
        import time

        from .sim_link import SimServer

        server = SimServer(GrblSim(faults=faults, report_buffer=args.buffer_report or None), port=args.serve,
                           time_scale=args.time_scale).start()
        print(server.url, flush=True)
        try:
            end = time.monotonic() + (args.duration if args.duration else 1e12)
            while time.monotonic() < end:
                time.sleep(0.1)
        except KeyboardInterrupt:
            pass
        finally:
            server.stop()
        return 0
    if not args.input:
        raise EggValueError("give a job to simulate, or --serve PORT to serve the simulator")
    if args.segment is None and Path(args.input).suffix == ".json":
        from .vectorjob import is_fab_job
        if is_fab_job(args.input):
            args.segment = "0"
    key, prog, _, job = _programs(args)[0]
    from . import presets
    from .simulate import machine_settings, simulate

    if args.machine != "auto":
        machine = presets.machine(args.machine)
    elif job is not None:
        machine = presets.machine_for_bed(job.bed_mm)
    else:
        machine = presets.machine("grbl-laser")
    rep = simulate(prog, faults=faults, png=args.png, report=args.report, report_buffer=args.buffer_report,
                   title=key, settings=machine_settings(machine))
    for k, v in rep.items():
        if k != "moves":
            print(f"{k}: {v}")
    return 0 if rep["status"] == "done" else 1
