"""Streaming to the simulated GRBL controller, including every fault (machines.stream, machines.session)."""

import math

import pytest
from machines_testjobs import vector_job

from egg.contracts import journal, vectorjob
from egg.errors import EggError
from machines import gcode, presets, program, recovery, session
from machines.grbl_sim import Fault, GrblSim, ideal_time
from machines.sim_link import SimSerial, SimServer
from machines.stream import SYNC_LINE, StreamOptions


@pytest.fixture(scope="module")
def prog():
    job = vectorjob.from_dict(vector_job(n_parts=2))
    text = gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"))
    return program.parse(text, path="job.gcode")


def _run(prog, faults=(), options=None, report_buffer=None, control=None, sim=None, resume=False, home=False):
    sim = sim or GrblSim(faults=faults, report_buffer=report_buffer, settings={22: 1} if home else None)
    link = session.connect(SimSerial(sim))
    if home:
        assert recovery.home(link).state == "Idle"
    res, streamer = session.stream(link, prog, options or StreamOptions(), control=control, resume=resume)
    return sim, res, streamer


def _gcode_received(sim):
    return [l for l in sim.received if not l.startswith("$")]


def _line_index_of_gcode_count(prog, n):
    """Program index of the n-th G-code line sent (1-based), for a run from the start."""
    return [i for i, l in enumerate(prog.lines) if not l.text.startswith("$")][n - 1]


def _first_program_line(sim, prog):
    """The simulator's line number (1-based, every line taken) of the program's first line."""
    return sim.received.index(prog.lines[0].text) + 1


def test_stream_delivers_every_line_in_order(prog):
    sim, res, _ = _run(prog)
    assert res.status == "done" and res.ok
    assert _gcode_received(sim) == [l.text for l in prog.lines] + [SYNC_LINE]
    assert sim.dropped == 0 and sim.max_rx <= 127
    assert not sim.laser_on and sim.state == "Idle"
    gaps = [b - a for a, b in zip(sim.status_times, sim.status_times[1:])]
    assert min(gaps) >= 0.2 - 1e-9  # at most 5 Hz
    ideal, _ = ideal_time([l.text for l in prog.lines] + [SYNC_LINE])
    assert ideal / res.elapsed_s >= 0.9


def test_error_stops_safely_and_names_the_line(prog):
    n = 25
    sim, res, _ = _run(prog, [Fault("error", line=n, code=33)])
    idx = _line_index_of_gcode_count(prog, n)
    assert res.status == "error"
    assert res.error["line"] == prog.lines[idx].source and res.error["code"] == 33
    assert "motion command target is invalid" in res.message
    assert not sim.laser_on and not sim.planner.blocks and sim.modal.spindle == 5
    assert sim.alarm == 0  # held before the reset: position kept, no ALARM:3
    executed = max(m.line for m in sim.toolpath)
    sim.advance(10.0)
    assert max(m.line for m in sim.toolpath) == executed  # buffered moves did not keep running
    assert res.last_executed_line is not None and res.last_executed_line <= res.last_acked_line


def test_error_skip_goes_on(prog):
    sim, res, _ = _run(prog, [Fault("error", line=25, code=33)], StreamOptions(on_error="skip"))
    assert res.status == "done" and len(res.skipped) == 1
    assert res.skipped[0]["line"] == prog.lines[_line_index_of_gcode_count(prog, 25)].source


def test_alarm_stops_reports_and_explains(prog):
    sim, res, _ = _run(prog, [Fault("alarm", line=40, code=1)])
    assert res.status == "alarm" and res.alarm == 1
    assert "$H" in res.message and "hard limit" in res.message
    assert not sim.laser_on and sim.state == "Alarm" and not sim.planner.blocks


def test_banner_mid_job_means_controller_reset(prog):
    sim, res, _ = _run(prog, [Fault("reset", line=50)])
    assert res.status == "reset" and "reset" in res.message
    assert not sim.laser_on and sim.resets == 1


def test_lost_connection_reports_acked_and_executed(prog):
    sim, res, _ = _run(prog, [Fault("disconnect", line=60)])
    assert res.status == "lost" and not res.beam_off
    assert res.last_acked_line is not None and res.last_executed_line is not None
    assert res.last_executed_line <= res.last_acked_line
    assert f"last acknowledged line {res.last_acked_line}" in res.message


@pytest.mark.parametrize("report_buffer", [False, True])
def test_executed_estimate_is_conservative(prog, report_buffer):
    sim, res, _ = _run(prog, [Fault("disconnect", line=70)], report_buffer=report_buffer)
    # the simulator numbers every line it takes from 1, the sender's $I, $$, $G, $# included
    off = _first_program_line(sim, prog)
    ran = max(m.line for m in sim.toolpath if m.t_end <= sim.status_times[-1] and m.end != m.start)
    assert sim.received[off - 1:off + 1] == [prog.lines[0].text, prog.lines[1].text]
    assert 0 < res.last_executed_index + off <= ran
    if report_buffer:  # with Bf: the count is exact up to the moves that ended since the last report
        assert ran - (res.last_executed_index + off) <= 16


@pytest.mark.parametrize("report_buffer", [False, True])
@pytest.mark.parametrize("fault", [Fault("error", line=45, code=33), Fault("alarm", line=45, code=1), Fault("reset", line=45)])
def test_executed_estimate_after_a_stop_never_runs_ahead(prog, fault, report_buffer):
    fault = Fault(fault.kind, line=fault.line, code=fault.code)
    sim, res, _ = _run(prog, [fault], report_buffer=report_buffer)
    assert res.status in ("error", "alarm", "reset")
    ran = max(m.line for m in sim.toolpath if m.end != m.start)
    assert res.last_executed_index + _first_program_line(sim, prog) <= ran  # flushed moves are not counted as executed
    assert res.resume_index <= res.last_executed_index + 1


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_watchdog_stops_a_frozen_controller_at_a_random_line_and_resume_cuts_once(prog, tmp_path, seed):
    """The steppers stop while GRBL still says Run and answers every ``?`` (the 30 s silence timeout
    never fires), at a line drawn with ``seed``: two status reports at one position while Run (the
    job has no dwell) trip the watchdog, which resets at once: the beam is off within one status
    poll after the first still report. Unlocked, --resume makes every cut exactly once."""
    import random

    n = random.Random(seed).randrange(25, len(prog.lines) - 20)
    fault = Fault("freeze", line=n)
    jpath = tmp_path / "job.gcode.journal.json"
    opts = StreamOptions(journal=str(jpath))
    sim = GrblSim(faults=[fault])
    sim, res, streamer = _run(prog, options=opts, sim=sim)
    assert res.status == "stalled" and "has not moved" in res.message
    assert not sim.laser_on and not sim.planner.blocks
    assert streamer.watchdog_s == pytest.approx(0.15)  # the job has no dwell
    polls = [t for t in sim.status_times if fault.fired_s < t <= sim.reset_times[0]]
    assert len(polls) <= 2, polls  # the first report after the freeze, then the one that shows it still
    assert sim.reset_times[0] - fault.fired_s <= 2 * 0.22 + 0.05
    assert "the controller is in Alarm (locked)" in res.message and "ALARM:3" in res.message  # reset while "moving"
    link = session.connect(SimSerial(sim))
    assert recovery.unlock(link).state == "Idle"
    res2, _ = session.stream(link, prog, opts, resume=True)
    assert res2.status == "done", res2.message
    want = sum(math.dist(l.start[:2], l.end[:2]) for l in prog.lines if l.beam)
    assert _cut_length(sim.toolpath) == pytest.approx(want, abs=1e-6)
    assert all(_on_program(m, prog) for m in sim.toolpath if m.beam)


def _on_program(move, prog, tol=1e-6) -> bool:
    """An executed cut lies on one of the program's cutting lines."""
    return any(math.dist(move.start[:2], move.end[:2]) <= tol or
               (_seg_distance(move.start, l.start, l.end) <= tol and _seg_distance(move.end, l.start, l.end) <= tol)
               for l in prog.lines if l.beam)


def _seg_distance(p, a, b) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    L2 = ax * ax + ay * ay
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / L2))
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


def test_hold_and_resume(prog):
    events = {"hold": 2.0, "resume": 4.0}
    sims = {}

    def control():
        t = sims["sim"].t
        for k, at in list(events.items()):
            if t >= at:
                del events[k]
                return k
        return None

    sims["sim"] = GrblSim()
    sim, res, _ = _run(prog, control=control, sim=sims["sim"])
    assert res.status == "done" and not events
    ideal, _ = ideal_time([l.text for l in prog.lines] + [SYNC_LINE])
    assert res.elapsed_s >= ideal + 1.9  # about 2 s held
    assert _gcode_received(sim) == [l.text for l in prog.lines] + [SYNC_LINE]


def test_abort_is_hold_then_reset(prog):
    sims = {"sim": GrblSim()}
    sent = {"done": False}

    def control():
        if sims["sim"].t > 3.0 and not sent["done"]:
            sent["done"] = True
            return "abort"
        return None

    sim, res, _ = _run(prog, control=control, sim=sims["sim"])
    assert res.status == "aborted"
    assert not sim.laser_on and not sim.planner.blocks and sim.alarm == 0 and sim.state == "Idle"
    n = len(sim.toolpath)
    sim.advance(10.0)
    assert len(sim.toolpath) == n


def _cut_length(moves) -> float:
    return sum(math.dist(m.start[:2], m.end[:2]) for m in moves if m.beam)


@pytest.mark.parametrize("fault", [Fault("error", line=80, code=33), Fault("disconnect", line=80)])
def test_resume_runs_every_cut_exactly_once(prog, tmp_path, fault):
    """A stop mid-job, then --resume on the same controller (it kept its position: held and reset
    after an error; or it ran on to the end of its buffer while the link was down): every cut of
    the program is made, none twice -- the cut length over both runs is the program's, exactly."""
    jpath = tmp_path / "job.gcode.journal.json"
    opts = StreamOptions(journal=str(jpath))
    sim = GrblSim(faults=[Fault(fault.kind, line=fault.line, code=fault.code)])
    _, res1, _ = _run(prog, options=opts, sim=sim)
    assert res1.status == ("error" if fault.kind == "error" else "lost")
    rec = journal.read(jpath, sha256=prog.sha256)
    assert rec.resume_index == rec.last_executed_index + 1 and rec.last_sent_index >= rec.last_acked_index
    assert rec.machine_position_mm is not None and rec.work_offset_mm == (0.0, 0.0, 0.0) and not rec.homed
    if fault.kind == "disconnect":  # the controller goes on with what it has, then the cable is back
        sim.run_until_idle()
        sim.disconnected = False
        assert sim.position != rec.machine_position_mm
    _, res2, _ = _run(prog, options=opts, sim=sim, resume=True)
    assert res2.status == "done" and journal.read(jpath).state == "done"
    want = sum(math.dist(l.start[:2], l.end[:2]) for l in prog.lines if l.beam)
    assert _cut_length(sim.toolpath) == pytest.approx(want, abs=1e-6)
    resumed = sim.received[sim.received.index("$I", 1):]
    first_cut = next(t for t in resumed if t.startswith("G1"))
    assert "F" in first_cut and "S" in first_cut  # feed and power restored on the first cut


def test_resume_refuses_an_unknown_head_position(prog, tmp_path):
    """The issue's case: the link is lost, the board resets (position 0, not homed): refused before
    anything moves; a job run homed resumes once the controller is homed again."""
    jpath = tmp_path / "job.gcode.journal.json"
    opts = StreamOptions(journal=str(jpath))
    _, res1, _ = _run(prog, [Fault("disconnect", line=80)], opts, home=True)
    rec = journal.read(jpath, sha256=prog.sha256)
    assert res1.status == "lost" and rec.homed and "G21" in rec.modal.split()
    fresh = GrblSim()
    with pytest.raises(EggError, match="refusing to resume .*not homed on this link: stream with --home"):
        _run(prog, (), opts, resume=True, sim=fresh)
    assert not [line for line in fresh.received if not line.startswith("$")]
    unhomed = journal.JournalRecord(**{**rec.__dict__, "homed": False})
    journal.write(jpath, unhomed)
    with pytest.raises(EggError, match="did not run homed, so positions cannot be matched"):
        _run(prog, (), opts, resume=True, sim=GrblSim(settings={22: 1}), home=True)
    journal.write(jpath, rec)
    sim2, res2, _ = _run(prog, (), opts, resume=True, home=True)
    assert res2.status == "done"
    got = _gcode_received(sim2)
    b = rec.resume_index
    m = prog.lines[b - 1].modal
    k = next(i for i, t in enumerate(got) if t.startswith(prog.lines[b].text))
    assert f"{m.spindle}S0" in got[:k] and k <= 7  # the modal state first, the beam off
    x, y, _ = prog.lines[b].start
    assert prog.lines[b].modal.motion == 0 or f"G0X{x:.4f}Y{y:.4f}" in got[:k]  # then to where line b begins
    with pytest.raises(EggError, match="already finished"):
        _run(prog, (), opts, resume=True, home=True)


def test_resume_accepts_an_edit_after_the_resume_point(prog, tmp_path):
    """error:N on a line, the line fixed in the file, --resume: the journal's prefix checksum still
    matches (the advice after error:N works); an edit before the resume point is refused."""
    jpath = tmp_path / "job.gcode.journal.json"
    opts = StreamOptions(journal=str(jpath))
    sim = GrblSim(faults=[Fault("error", line=60, code=20)])
    _, res1, _ = _run(prog, options=opts, sim=sim)
    assert res1.status == "error" and "an edit after the resume point keeps the journal" in res1.message
    rec = journal.read(jpath)
    bad = res1.error["line"]
    text = "\n".join(l.text for l in prog.lines)
    lines = text.splitlines()
    k = next(i for i, l in enumerate(prog.lines) if l.source == bad)
    assert k >= rec.resume_index
    edited = program.parse("\n".join(lines[:k] + ["G4P0"] + lines[k + 1:]))  # the bad line replaced
    assert edited.sha256 != prog.sha256
    kept = jpath.read_text()
    _, res2, _ = _run(edited, options=opts, sim=sim, resume=True)
    assert res2.status == "done"
    jpath.write_text(kept)
    before = program.parse("\n".join(["G4P0"] + lines))
    with pytest.raises(EggError, match="lines before the resume point .* changed"):
        _run(before, options=opts, sim=GrblSim(), resume=True)


def test_resume_refuses_another_program(prog, tmp_path):
    jpath = tmp_path / "j.json"
    _run(prog, [Fault("disconnect", line=30)], StreamOptions(journal=str(jpath)))
    other = program.parse("G21G90\nG0X1Y1\n")
    with pytest.raises(EggError, match="different version"):
        _run(other, (), StreamOptions(journal=str(jpath)), resume=True)


def test_check_mode_dry_run(prog):
    sim = GrblSim(faults=[Fault("error", line=30, code=20)])
    link = session.connect(SimSerial(sim))
    res = session.dry_run(link, prog)
    assert res.status == "checked" and len(res.skipped) == 1 and not res.ok
    assert not sim.toolpath  # nothing moved
    assert sim.state == "Idle" and not sim.check  # left check mode (which resets)


def test_settings_are_checked_before_streaming(prog):
    for settings, match in (({32: 0}, r"\$32"), ({30: 255}, r"\$30=255")):
        link = session.connect(SimSerial(GrblSim(settings=settings)))
        with pytest.raises(EggError, match=match):
            session.stream(link, prog)


def test_locked_controller_is_refused(prog):
    link = session.connect(SimSerial(GrblSim(settings={22: 1})))
    with pytest.raises(EggError, match=r"Alarm \(locked\).*homing is enabled \(\$22=1\)"):
        session.stream(link, prog)


def test_rx_buffer_size_comes_from_dollar_i(prog):
    sim = GrblSim(rx_size=1024, planner_blocks=32)
    link = session.connect(SimSerial(sim))
    assert (link.info.rx_buffer, link.info.planner_blocks) == (1024, 32)
    res, _ = session.stream(link, prog)
    assert res.status == "done" and sim.dropped == 0 and sim.max_rx > 127


def test_framing_keeps_the_beam_off(prog):
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    bounds = prog.bounds()
    res = session.frame(link, bounds)
    assert res.status == "done"
    assert sim.toolpath and not any(m.beam for m in sim.toolpath)
    trace = sim.toolpath[1:]  # after the travel from the origin to the first corner
    xs = [c for m in trace for c in (m.start[0], m.end[0])]
    ys = [c for m in trace for c in (m.start[1], m.end[1])]
    assert (min(xs), min(ys), max(xs), max(ys)) == pytest.approx(bounds)


def test_time_estimate_counts_down(prog):
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    seen, ref = [], []
    res, _ = session.stream(link, prog, progress=lambda *a: seen.append((sim.t, ref[0].eta_s)), observer=ref.append)
    assert res.status == "done"
    etas = [(t, e) for t, e in seen if e is not None]
    total = etas[0][1]
    ideal, _ = ideal_time([l.text for l in prog.lines])
    assert total == pytest.approx(ideal, rel=0.02)  # the estimate is the planner's time
    assert all(b[1] <= a[1] + 1e-9 for a, b in zip(etas, etas[1:]))  # never goes up
    assert etas[-1][1] == pytest.approx(0.0, abs=1e-6)
    mid = [e + t for t, e in etas[len(etas) // 4: 3 * len(etas) // 4]]
    assert max(mid) - min(mid) < 0.1 * ideal  # elapsed + remaining stays close to the total


def test_executed_line_from_position_with_work_offset(prog):
    """Without Bf:, the executing move is found by position; WCO turns MPos into program coordinates."""
    from machines import protocol
    from machines.link import Link
    from machines.stream import Streamer

    link = Link(SimSerial(GrblSim()))
    st = Streamer(link, prog)
    motion = [i for i, l in enumerate(prog.lines) if l.motion]
    st.acked_motion = motion[:20]
    target = prog.lines[motion[12]]
    mid = [(a + b) / 2 for a, b in zip(target.start, target.end)]
    off = (100.0, 50.0, 0.0)
    mpos = ",".join(f"{m + o:.3f}" for m, o in zip(mid, off))
    st._update_executed(protocol.parse_status(f"<Run|MPos:{mpos}|FS:420,1000|WCO:100.000,50.000,0.000>"))
    assert st.executed_index == motion[11]  # the move before the one under the head


def test_framing_visits_the_registration_marks(prog):
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    marks = ((5.0, 5.0), (150.0, 8.0))
    res = session.frame(link, prog.bounds(), marks_mm=marks)
    assert res.status == "done" and not any(m.beam for m in sim.toolpath)
    ends = [tuple(round(c, 6) for c in m.end[:2]) for m in sim.toolpath]
    assert ends[-2:] == list(marks)


def test_late_boot_banner_before_any_move_restarts_cleanly(prog):
    sim, res, streamer = _run(prog, [Fault("reset", line=2)])  # resets while the header is being taken
    assert res.status == "done" and streamer.restarts == 1
    assert min(b - a for a, b in zip(sim.status_times, sim.status_times[1:])) >= 0.2 - 1e-9
    got = _gcode_received(sim)
    assert got[-(len(prog.lines) + 1):] == [l.text for l in prog.lines] + [SYNC_LINE]
    want = {(l.start[:2], l.end[:2]) for l in prog.lines if l.beam}
    assert want <= {(m.start[:2], m.end[:2]) for m in sim.toolpath if m.beam}


def test_controller_without_settings_listing(prog, capsys):
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    res, _ = session.stream(link, prog, check_settings=False)
    assert res.status == "done"
    assert "settings not checked" in capsys.readouterr().err
    assert "$$" not in sim.received


def test_start_line_rebuilds_the_modal_state_and_cuts_the_rest_once(prog):
    """--start-line N in the middle of a path: beam off to where line N begins, the modal state of
    the line before (units, distance, laser mode, air), feed and power on line N, then the rest."""
    k = next(i for i, l in enumerate(prog.lines) if l.beam and prog.lines[i - 1].beam and i > 40)
    n = prog.lines[k].source
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    res, _ = session.stream(link, prog, StreamOptions(), start_line=n)
    assert res.status == "done" and res.ok
    got = _gcode_received(sim)
    x, y, _ = prog.lines[k].start
    m = prog.lines[k - 1].modal
    assert got[:3] == ["M5S0", "G21G90", f"G0X{x:.4f}Y{y:.4f}"]
    assert got[3:6] == [f"{m.units}{m.distance}", f"{m.spindle}S0", m.coolant]
    assert got[6].startswith(prog.lines[k].text) and f"F{m.feed:g}" in got[6] and f"S{prog.lines[k].modal.s:g}" in got[6]
    want = sum(math.dist(l.start[:2], l.end[:2]) for l in prog.lines[k:] if l.beam)
    assert _cut_length(sim.toolpath) == pytest.approx(want, abs=1e-6)
    with pytest.raises(EggError, match="no G-code line at or after line"):
        session.stream(session.connect(SimSerial(GrblSim())), prog, StreamOptions(), start_line=10 ** 6)


def test_preflight_refuses_a_modal_state_the_program_does_not_set(prog):
    """The controller was left in inches (G20) and the file moves without setting units: refused;
    our generated files set G21 G90 G94 first and run."""
    bare = program.parse("M4S0\nG0X10Y10\nG1X20Y10F600S200\nM5\n")
    link = session.connect(SimSerial(GrblSim()))
    assert link.command("G20")[0] == "ok"
    with pytest.raises(EggError, match=r"inches \(G20\) and the program does not set it before its first move"):
        session.stream(link, bare)
    res, _ = session.stream(link, prog)
    assert res.status == "done"


def test_status_exits_1_on_alarm_and_explains_it(capsys):
    """`egg machine status` on a locked controller: exit 1, the state and the reason on stdout."""
    from egg.cli import main

    with SimServer(GrblSim(settings={22: 1}), time_scale=50.0) as server:
        assert main(["machine", "status", "--port", server.url, "--wake", "0.2"]) == 1
        out = capsys.readouterr().out
        assert "Alarm (locked)" in out and "--home" in out and "--unlock" in out
        assert main(["machine", "unlock", "--port", server.url, "--wake", "0.2"]) == 0
        assert "the controller is Idle" in capsys.readouterr().out


def test_framing_at_low_power_for_a_diode_laser():
    """frame --power 1: the box is traced with constant power M3 at 1 % of $30 (a visible dot),
    nothing above it, beam off at the end; more than 5 % is refused."""
    sim = GrblSim()
    link = session.connect(SimSerial(sim))
    res = session.frame(link, (10.0, 10.0, 50.0, 40.0), feed_mm_min=3000.0, power=0.01)
    assert res.status == "done"
    lit = [m for m in sim.toolpath if m.beam]
    assert lit and all(m.s == pytest.approx(10.0) for m in lit)  # 1 % of $30=1000
    assert _cut_length(lit) == pytest.approx(2 * (40.0 + 30.0))
    assert not sim.laser_on and sim.modal.spindle == 5
    import machines

    with pytest.raises(EggError, match=r"framing power 20 % is out of range"):
        machines.run_frame("x.gcode", SimSerial(GrblSim()), power_pct=20.0)


class _LateBoot(SimSerial):
    """A controller that says nothing for ``boot_s`` after the port opens (a slow bootloader, or
    grbl-sim on a loaded host: 6 s measured), then all at once: the banner, the ``ok`` of every
    wake-up line and whatever else was asked meanwhile. Input is taken all along."""

    def __init__(self, sim, boot_s):
        super().__init__(sim)
        self.boot_s = boot_s

    def read(self, size=1):
        if self.sim.t < self.boot_s:
            self._pull()
            self.sim.advance(min(self.timeout or 0.05, self.boot_s - self.sim.t))
            return b""
        return super().read(size)

    def reset_input_buffer(self):
        if self.sim.t >= self.boot_s:  # nothing was sent yet: there is nothing to flush
            super().reset_input_buffer()


def test_late_boot_replies_do_not_shift_the_character_counting(prog):
    """The wake-up's ``ok`` replies arrive after the sender gave up waiting and asked ``$I``:
    taken for ``$I``'s answer, every later ``ok`` would be counted against the wrong line and
    character counting would overfill the 128-byte RX buffer (a dropped byte: a garbled line, or
    an ``ok`` waited for forever). ``$I``'s own ``ok`` comes after its ``[VER:]``/``[OPT:]``."""
    sim = GrblSim()
    link = session.connect(_LateBoot(sim, boot_s=7.0), wake_s=1.0)
    assert link.info.options == "[OPT:V,15,128]"
    status, lines = link.command("$G")
    assert status == "ok" and any(x.startswith("[GC:") for x in lines)  # in step: $G's own ok
    res, _ = session.stream(link, prog, StreamOptions())
    assert res.status == "done", res.message
    assert sim.dropped == 0 and res.acked == len(prog.lines) + 1
