"""``egg machine`` as library calls: one function per command, plain values in, the document out.

A planning script does what the command does::

    import machines
    summary = machines.run_gcode("fab/job.json", "machine/", machine="grbl-laser-1000x500")
    report = machines.run_simulate("fab/job.json", segment="0", report="sim.json")

Lengths are millimetres and speeds mm/min (the machines/ convention, names say so); the command
line converts its flags with :mod:`egg.units` before calling. ``machine`` is a profile id of
machines/data/machines.toml, a :class:`~machines.presets.MachineProfile` or None (the smallest
profile of the right kind whose bed holds the job); ``material`` an id of the process table or
None (the one each vector job names).

Where the files go: G-code and stream journals made from a fab job live in ``machine/`` beside
the fab folder (:func:`machines.jobs.machine_folder`), never inside it: ``egg fab`` owns its
folder and a re-run replaces it, which would lose the journals ``--resume`` needs. The folder is
an :class:`egg.outputs.OutputFolder` of ``egg machine``: files of earlier runs (other segments)
are kept, a folder holding a user's files is refused unless ``force``.
"""

from __future__ import annotations

import dataclasses
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

from egg.contracts import journal
from egg.contracts.fabjob import is_fab_job
from egg.errors import EggError, EggValueError
from egg.outputs import OutputFolder, is_special, safe_name, write_output

from . import gcode, jobs, preflight, presets, program, recovery, session
from .stream import StreamOptions
from .timing import program_time

#: framing at low power marks nothing: at most this share of full power (%)
FRAME_POWER_MAX_PCT = 5.0

#: the owner recorded in the machine stage's output folders
OWNER = "egg machine"


@dataclasses.dataclass(frozen=True)
class Prepared:
    """One program to run: ``key`` (safe file-name stem), the program, its file, and the segment
    (None for a G-code file given directly)."""

    key: str
    program: program.Program
    path: Path
    segment: jobs.SegmentJob | None = None


@contextmanager
def machine_output(folder: str | Path, inputs=(), force: bool = False):
    """The machine stage's output folder: an :class:`OutputFolder` of ``egg machine`` that keeps the
    files earlier runs wrote there (other segments' G-code and journals)."""
    with OutputFolder(folder, command=OWNER, inputs=inputs, force=force) as out:
        for rel in sorted(out.owned_before):
            if (out.root / rel).is_file():
                out.path(rel)
        yield out


def _write_if_changed(target: Path, text: str) -> None:
    """Write ``text`` unless ``target`` holds it already (so a journal's checksum stays valid)."""
    if is_special(target) or not target.is_file() or target.read_text() != text:
        write_output(target, text)


def prepare_programs(source: str | Path, *, segment: str | None = None, machine=None, material=None,
                     laser: str = "M4", s_max: float | None = None, out_dir: str | Path | None = None,
                     single_out: str | Path | None = None, force: bool = False,
                     warn: Callable[[str], None] | None = None, journals: bool = False) -> list[Prepared]:
    """The programs for ``source``: a G-code file as it is, or the G-code made for each selected
    segment of a fab job or vector job, written to ``single_out`` (one segment), ``out_dir``, or by
    default the machine folder (:func:`machines.jobs.machine_folder`). ``journals``: the stream
    journals beside the G-code files are this folder's files too (the stream writes them)."""
    source = Path(source)
    if jobs.is_gcode(source):
        if segment is not None:
            raise EggValueError("--segment applies to fab/job.json, not to a G-code file")
        return [Prepared(safe_name(source.stem, "job"), program.read(source), source)]
    segs = jobs.segment_jobs(source, segment)
    if single_out is not None and len(segs) != 1:
        raise EggValueError(f"{source} has {len(segs)} segments; give a folder as the output or pick one with --segment")
    texts = []
    for seg in segs:
        prof = presets.resolve_machine(machine, seg.job.bed_mm, "grbl", s_max)
        mat = presets.resolve_material(material, seg.job.material)
        if mat.warning and warn is not None:
            warn(f"{mat.id}: {mat.warning}")
        texts.append((seg, gcode.generate(seg.job, mat, prof, gcode.GcodeOptions(laser=laser))))
    out: list[Prepared] = []
    if single_out is not None:
        target = Path(single_out)
        _write_if_changed(target, texts[0][1])
        return [Prepared(segs[0].key, program.parse(texts[0][1], path=str(target)), target, segs[0])]
    folder = Path(out_dir) if out_dir is not None else jobs.machine_folder(source)
    with machine_output(folder, inputs=[source] + [s.segment.vector for s in segs if s.segment], force=force) as dest:
        for seg, text in texts:
            target = dest.path(f"{seg.key}.gcode")
            _write_if_changed(target, text)
            if journals:
                dest.path(journal.default_path(target).name)
            out.append(Prepared(seg.key, program.parse(text, path=str(target)), target, seg))
    return out


def run_gcode(job: str | Path, out: str | Path, *, machine=None, segment: str | None = None, laser: str = "M4",
              material=None, s_max: float | None = None, force: bool = False,
              warn: Callable[[str], None] | None = None) -> dict:
    """``egg machine gcode``: GRBL laser G-code for every selected segment of ``job`` (fab/job.json
    or a vector job). ``out``: a ``.gcode`` file (one segment; a special file such as ``/dev/null``
    or ``-`` is written into) or a folder (one ``KEY.gcode`` per segment). ``laser`` "M4" (dynamic
    power) or "M3"; ``s_max`` the controller's full power $30. Returns the summary: per file its
    segment, path, line count and planner time (s)."""
    if jobs.is_gcode(job):
        raise EggValueError(f"{job} is G-code already; give fab/job.json or a segment vector job")
    out = Path(out)
    single = is_special(out) or jobs.is_gcode(out)
    progs = prepare_programs(job, segment=segment, machine=machine, material=material, laser=laser, s_max=s_max,
                             out_dir=None if single else out, single_out=out if single else None, force=force, warn=warn)
    files = []
    for p in progs:
        prof = presets.resolve_machine(machine, p.segment.job.bed_mm, "grbl", s_max)
        seconds, _ = program_time(p.program, prof.grbl_settings(), prof.planner_blocks)
        files.append({"segment": p.key, "path": str(p.path), "lines": len(p.program.lines), "machine": prof.id,
                      "planner_time_s": round(seconds, 3)})
    return {"schema": "egg.machinegcode/1", "input": str(job), "files": files}


def run_stream(source: str | Path, port, *, segment: str | None = None, machine=None, material=None,
               laser: str = "M4", s_max: float | None = None, baud: int = 115200, wake_s: float = 2.0,
               resume: bool = False, journal_path: str | Path | None = None, on_error: str = "stop",
               check: bool = False, settings: tuple = (), check_settings: bool = True,
               gcode_dir: str | Path | None = None, force: bool = False,
               wait: Callable[[str], bool] | None = None, progress=None, control=None, observer=None,
               warn: Callable[[str], None] | None = None, unlock: bool = False, home: bool = False,
               start_line: int | None = None) -> dict:
    """``egg machine stream``: stream ``source`` (G-code, a vector job or fab/job.json) to the GRBL
    controller at ``port`` (a pyserial URL or an open port object), segment after segment.

    ``wait(prompt) -> bool`` is asked before every segment after the first (the operator pushes
    the panel through); False stops. ``settings``: (number, value) pairs written first
    (send-response). ``resume``: continue from the journals: with several segments the finished ones
    are skipped, the interrupted one resumes at its path boundary, later ones start at their first
    line (one program alone must have a journal that is not finished). ``check``: GRBL check
    mode, nothing moves. ``home``/``unlock``: ``$H``/``$X`` on the same connection first (a board
    that resets when the port opens relocks on every connection). ``start_line``: start at that
    file line (1-based) with the modal state rebuilt (one program only). Returns ``{"ok", "segments": [{key, gcode, journal, status, message,
    last_acked_line, last_executed_line, resume_index, elapsed_s}]}``; it stops at the first
    segment that does not finish.
    """
    if on_error not in ("stop", "skip"):
        raise EggValueError(f"on_error must be stop or skip, not {on_error!r}")
    progs = prepare_programs(source, segment=segment, machine=machine, material=material, laser=laser, s_max=s_max,
                             out_dir=gcode_dir, force=force, warn=warn, journals=journal_path is None and not check)
    if journal_path is not None and len(progs) != 1:
        raise EggValueError(f"--journal names one journal but {source} has {len(progs)} segments; pick one with "
                            "--segment or leave the journals at their default place")
    if start_line is not None and (len(progs) != 1 or resume):
        raise EggValueError("--start-line applies to one G-code program without --resume; pick one with --segment")
    link = session.connect(port, baud=baud, wake_s=wake_s)
    results = []
    try:
        _recover(link, home=home, unlock=unlock)
        for key, value in settings:
            link.write_setting(int(key), float(value))
        streamed = False
        for prep in progs:
            jpath = Path(journal_path) if journal_path is not None else journal.default_path(prep.path)
            resume_this = resume
            if resume and len(progs) > 1 and not check:
                # resuming a job of several segments: the finished ones are skipped, the interrupted one
                # resumes from its journal, the ones never started run from their first line
                if not jpath.is_file():
                    resume_this = False
                elif journal.read(jpath, sha256=prep.program.sha256).state == "done":
                    results.append({"key": prep.key, "gcode": str(prep.path), "journal": str(jpath), "status": "done",
                                    "message": f"{prep.key}: already done (its journal says so), skipped", "ok": True})
                    continue
            if streamed and wait is not None and not wait(f"Segment {prep.key} next: push the panel through and "
                                                          "re-align it, then press Enter (Ctrl-C stops) "):
                results.append({"key": prep.key, "status": "not started", "message": "stopped by the operator"})
                break
            streamed = True
            opts = StreamOptions(on_error=on_error, journal=str(jpath), port_name=str(port))
            if check:
                res = session.dry_run(link, prep.program, progress=progress, check_settings=check_settings)
            else:
                res, _ = session.stream(link, prep.program, opts, resume=resume_this, observer=observer, progress=progress,
                                        control=control, check_settings=check_settings, start_line=start_line,
                                        warn=warn or session.warn)
            results.append({"key": prep.key, "gcode": str(prep.path), "journal": None if check else str(jpath),
                            "status": res.status, "message": res.message, "ok": res.ok,
                            "last_acked_line": res.last_acked_line, "last_executed_line": res.last_executed_line,
                            "resume_index": res.resume_index, "elapsed_s": round(res.elapsed_s, 3),
                            "skipped_lines": [x["line"] for x in res.skipped], "controller": res.controller})
            if not res.ok:
                break
    finally:
        link.close()
    ok = len(results) == len(progs) and all(r.get("ok") for r in results)
    return {"schema": "egg.machinestream/1", "input": str(source), "port": str(port), "ok": ok, "segments": results}


def run_frame(source: str | Path, port, *, segment: str | None = None, machine=None, material=None,
              feed_mm_min: float = 3000.0, marks: bool = False, baud: int = 115200, wake_s: float = 2.0,
              gcode_dir: str | Path | None = None, force: bool = False, announce: Callable[[str], None] | None = None,
              power_pct: float = 0.0) -> dict:
    """``egg machine frame``: trace each selected segment's bounding box with the beam off, or at
    ``power_pct`` % of full power (at most FRAME_POWER_MAX_PCT, constant M3: a visible dot on diode
    lasers without a pointer), then (with ``marks``) stop over its registration marks, beam off.
    ``feed_mm_min`` the framing feed."""
    if not feed_mm_min > 0:
        raise EggValueError(f"framing feed {feed_mm_min:g} mm/min must be positive")
    if not 0.0 <= power_pct <= FRAME_POWER_MAX_PCT:
        raise EggValueError(f"framing power {power_pct:g} % is out of range; give 0..{FRAME_POWER_MAX_PCT:g} % "
                            "(it must mark nothing)")
    progs = prepare_programs(source, segment=segment, machine=machine, material=material, out_dir=gcode_dir, force=force)
    link = session.connect(port, baud=baud, wake_s=wake_s)
    results = []
    try:
        for prep in progs:
            b = prep.program.bounds()
            pts = prep.segment.job.align_marks_mm if (marks and prep.segment is not None) else ()
            if announce:
                announce(f"framing {prep.key}: x {b[0]:.1f}..{b[2]:.1f} mm, y {b[1]:.1f}..{b[3]:.1f} mm, "
                         + (f"at {power_pct:g} % power" if power_pct else "beam off")
                         + (f", then {len(pts)} registration marks" if pts else ""))
            res = session.frame(link, b, feed_mm_min=feed_mm_min, marks_mm=pts, power=power_pct / 100.0)
            results.append({"key": prep.key, "bounds_mm": list(b), "status": res.status, "message": res.message,
                            "ok": res.ok})
            if not res.ok:
                break
    finally:
        link.close()
    return {"ok": len(results) == len(progs) and all(r["ok"] for r in results), "segments": results}


def _recover(link, *, home: bool = False, unlock: bool = False):
    """Home or unlock on ``link`` as asked (homing unlocks too); the state after, or None."""
    state = None
    if home:
        state = recovery.home(link)
        if state.locked:
            raise EggError(f"homing failed: {state.describe()}")
    elif unlock:
        state = recovery.unlock(link)
    return state


def _state_doc(link, state) -> dict:
    info = link.info
    st = state.status
    return {"banner": info.banner, "version": info.version, "rx_buffer": info.rx_buffer,
            "planner_blocks": info.planner_blocks, "state": state.state,
            "position_mm": list(st.position) if st is not None and st.position is not None else None,
            "alarm": state.alarm, "controller": state.describe(), "homed": link.homed}


def run_status(port, *, baud: int = 115200, wake_s: float = 2.0, settings: tuple = (), unlock: bool = False,
               home: bool = False) -> dict:
    """``egg machine status``: connect, optionally home ($H) or unlock ($X) and write settings, then
    report banner, buffers, state (``controller``: what it is in, the alarm explained), position
    (mm), work offset and the laser settings. ``ok`` is False when laser mode is off or the
    controller is in Alarm (locked)."""
    link = session.connect(port, baud=baud, wake_s=wake_s)
    try:
        _recover(link, home=home, unlock=unlock)
        for key, value in settings:
            link.write_setting(int(key), float(value))
        state = recovery.query(link)
        values = link.settings()
        setup = preflight.read_setup(link, values)
        doc = _state_doc(link, state)
    finally:
        link.close()
    doc.update({"settings": values, **setup.to_dict(),
                "ok": int(values.get(32, 0)) == 1 and not state.locked})
    return doc


def run_recover(port, action: str, *, baud: int = 115200, wake_s: float = 2.0) -> dict:
    """``egg machine reset|unlock|home``: a confirmed soft reset (banner waited for, sent again
    within a bound), ``$X`` or ``$H`` on the controller at ``port``; returns the state after it
    (``controller`` says exactly what it is in) and ``ok`` = not locked and not moving."""
    if action not in ("reset", "unlock", "home"):
        raise EggValueError(f"action must be reset, unlock or home, not {action!r}")
    link = session.connect(port, baud=baud, wake_s=wake_s, reset=action == "reset")
    try:
        state = (recovery.home(link) if action == "home" else recovery.unlock(link) if action == "unlock"
                 else recovery.query(link))
        doc = _state_doc(link, state)
    finally:
        link.close()
    doc.update({"action": action, "ok": state.state == "Idle"})
    return doc


def run_console(port=None, *, baud: int = 115200, wake_s: float = 2.0, list_ports: bool = False,
                jog_mm: tuple | None = None, jog_feed_mm_min: float = 1000.0, set_zero: str | None = None,
                reset: bool = False, unlock: bool = False, home: bool = False, keys=None, on_stop=None) -> dict:
    """``egg machine console``: the technician's chores through the same safe link, in this order:
    ``list_ports`` (no port needed), a confirmed ``reset``, ``home`` or ``unlock``, a jog by
    ``jog_mm`` = (dx, dy) mm at ``jog_feed_mm_min`` (beam off), hold-to-jog with the arrow keys
    from ``keys`` (a ``next_key(timeout)`` of a terminal, :func:`machines.console.key_jog`, until
    ``quit``; ``on_stop(state)`` after each jog), ``set_zero`` on those axes (e.g. "XY": the head's
    position becomes G54's work zero). Returns what was done, the state after it
    (``controller``), the position and the work offset (mm)."""
    from . import console

    doc: dict = {}
    if list_ports:
        doc["ports"] = console.list_ports()
    if port is None:
        if jog_mm or set_zero or reset or unlock or home or keys:
            raise EggValueError("give --port for the controller to act on")
        return {**doc, "ok": True}
    link = session.connect(port, baud=baud, wake_s=wake_s, reset=reset)
    try:
        _recover(link, home=home, unlock=unlock)
        if jog_mm:
            console.jog(link, jog_mm[0], jog_mm[1], jog_feed_mm_min)
            doc["jog_mm"] = list(jog_mm)
        if keys is not None:
            console.key_jog(link, keys, feed_mm_min=jog_feed_mm_min, on_stop=on_stop)
        if set_zero:
            doc["set_zero"] = set_zero
        setup = preflight.read_setup(link, {})
        wco = console.set_zero(link, set_zero) if set_zero else setup.work_offset
        state = recovery.query(link)
        doc.update(_state_doc(link, state))
    finally:
        link.close()
    doc.update({"work_offset_mm": list(wco), "ok": state.state == "Idle"})
    return doc


def run_spool(source: str | Path, queue: str | Path, *, jobs_dir: str | Path | None = None, machine=None,
              material=None, wait: Callable[[str], bool] | None = None, progress=None, force: bool = False) -> dict:
    """``egg machine spool``: write one Trotec-style job folder per segment (colour-mapped SVG + PDF,
    ticket, operator steps; :mod:`machines.trotec`) into ``jobs_dir`` (default ``trotec/`` in the
    machine folder), then place them into the job software's ``queue`` folder one at a time,
    asking ``wait(prompt) -> bool`` between them. Returns what was placed."""
    from . import trotec
    from .spool import SCHEMA, spool

    segs = jobs.segment_jobs(source)
    # the default trotec/ lies inside the machine folder, which is one output folder with one manifest
    folder, prefix = (Path(jobs_dir), "") if jobs_dir is not None else (jobs.machine_folder(source), "trotec/")
    folders, prev = [], {}
    with machine_output(folder, inputs=[source], force=force) as dest:
        for seg in segs:
            ref = seg.segment
            prof = presets.resolve_machine(machine, seg.job.bed_mm, "trotec")
            mat = presets.resolve_material(material, seg.job.material)
            sheet, panel = (ref.sheet, ref.panel) if ref else ("panel", "0")
            count = sum(1 for s in segs if s.segment is None or (s.segment.sheet, s.segment.panel) == (sheet, panel))
            info = trotec.SegmentInfo(panel=panel, index=ref.index if ref else 0, count=count,
                                      feed_offset_mm=ref.feed_offset_mm if ref else 0.0,
                                      previous_offset_mm=prev.get((sheet, panel)), push_mm=ref.push_mm if ref else None,
                                      kind=sheet)
            prev[(sheet, panel)] = info.feed_offset_mm
            for name, data in trotec.job_files(seg.job, mat, prof, info).items():
                dest.write(f"{prefix}{seg.key}/{name}", data)
            folders.append(dest.root / f"{prefix}{seg.key}")
    placed = spool(folders, queue, wait=wait, progress=progress)
    return {"schema": SCHEMA, "queue": str(queue), "jobs": [str(f) for f in folders],
            "placed": [p.name for p in placed], "ok": len(placed) == len(folders)}


def run_simulate(source: str | Path, *, segment: str | None = None, machine=None, material=None, laser: str = "M4",
                 s_max: float | None = None, png: str | Path | None = None, report: str | Path | None = None,
                 faults=(), buffer_report: bool = False, gcode_dir: str | Path | None = None,
                 force: bool = False, warn: Callable[[str], None] | None = None) -> dict:
    """``egg machine simulate``: stream one segment (default the first of a fab job) through the
    real sender into the GRBL simulator; returns the report (times s, lengths mm; see
    :func:`machines.simulate.simulate`), also written to ``report`` (JSON) and drawn to ``png``.
    ``faults``: :class:`machines.grbl_sim.Fault` to inject."""
    from .simulate import simulate

    source = Path(source)
    if segment is None and not jobs.is_gcode(source) and is_fab_job(source):
        segment = "0"
    progs = prepare_programs(source, segment=segment, machine=machine, material=material, laser=laser, s_max=s_max,
                             out_dir=gcode_dir, force=force, warn=warn)
    if len(progs) != 1:
        raise EggError(f"{source}: simulate runs one segment; pick one with --segment")
    prep = progs[0]
    bed = prep.segment.job.bed_mm if prep.segment is not None else None
    if bed is None and machine in (None, "auto"):
        # a G-code file has no bed: the machine its header names (our files), else the generic profile
        known = {key for key, m in presets.machines().items() if m.kind == "grbl"}
        machine = prep.program.machine if prep.program.machine in known else "grbl-laser"
        if prep.program.machine and prep.program.machine not in known and warn is not None:
            warn(f"{source.name} names machine {prep.program.machine!r}, which is not in the machine table; "
                 "simulating on grbl-laser (pass --machine)")
    prof = presets.resolve_machine(machine, bed or (0.0, 0.0), "grbl", s_max)
    return simulate(prep.program, faults=faults, png=png, report=report, report_buffer=buffer_report, title=prep.key,
                    settings=prof.grbl_settings(), rx_size=prof.rx_buffer or 128, planner_blocks=prof.planner_blocks or 15,
                    machine=prof.id)
