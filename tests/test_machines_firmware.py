"""A generated job streamed to REAL GRBL 1.1h firmware (grbl-sim, compiled from the unchanged
gnea/grbl sources) over a pseudo-terminal, as a sender sees a USB board (issue 11).

The firmware runs with laser mode OFF ($32=0, its default), the case the generated G-code must be
safe for: every line must get ``ok``, and no status report taken during a travel may show the
spindle (beam) at a non-zero S. GRBL's own parser (gvalidate) must accept the file. The sources
are found through ``EGG_GRBL_SIM_DIR`` (a grbl-sim folder with ``build.sh``); without them, or
without gcc and make, the test is skipped and says why.
"""

import math
import os
import shutil
import subprocess
from contextlib import contextmanager
from pathlib import Path

import pytest

from egg.contracts import journal, vectorjob
from egg.errors import EggError
from machines import gcode, presets, program, protocol, recovery, session
from machines.link import STATUS_INTERVAL_S
from machines.stream import StreamOptions

GRBL_SIM_DIR = Path(os.environ.get("EGG_GRBL_SIM_DIR", "/work/shared/grbl-sim"))


@pytest.fixture(scope="module")
def firmware(tmp_path_factory):
    pty = pytest.importorskip("pty", reason="needs pseudo-terminals (POSIX) to connect to the firmware")
    del pty
    build = GRBL_SIM_DIR / "build.sh"
    if not build.is_file():
        pytest.skip(f"real GRBL firmware sources not found ({build}); set EGG_GRBL_SIM_DIR to a grbl-sim folder with build.sh")
    missing = [tool for tool in ("bash", "gcc", "make") if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"cannot build the real GRBL firmware: {', '.join(missing)} not installed")
    out = tmp_path_factory.mktemp("grbl")
    try:
        build_firmware(build, out)
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"building the real GRBL firmware failed (see {out / 'build.log'}): {(exc.stderr or '').strip()[-200:]}")
    return out


#: what :func:`serialise_harness` changes in a grbl-sim build (a marker, so it is applied once)
HARNESS_MARK = "egg: serial rings ordered"


def build_firmware(build: Path, out: Path) -> Path:
    """``build.sh OUT`` (grbl-sim from the unchanged GRBL sources), then :func:`serialise_harness`."""
    subprocess.run(["bash", str(build), str(out)], capture_output=True, text=True, timeout=600, check=True)
    serialise_harness(out)
    return out


def serialise_harness(out: Path) -> None:
    """Close a race of the grbl-sim harness in its serial rings (GRBL sources untouched).

    grbl-sim runs GRBL's serial interrupt handlers on a second OS thread, concurrently with the
    firmware's main loop. GRBL's ``serial.c`` writes a byte into a ring and then advances the
    head; on the AVR nothing can run between the two (an ISR is atomic to the main loop), but
    gcc -O3 on x86 emits the head store *before* the byte store (``objdump -d serial.o``: in
    ``interrupt_SERIAL_RX`` and ``serial_write``). The reader on the other thread can then take
    the slot before the byte arrives and gets the byte of 129 bytes earlier: a line the sender
    sent correctly reaches the parser garbled (``error:1``/``2``/``20``, or a silently wrong
    coordinate) with no RX overflow, and a reply loses a character (a lost ``ok``, then "no reply
    for 10 s"). Measured before this fix: 1 garbled line in 40 fault cases on the strict build.
    Fix: ``serial.c`` compiled at ``-O0`` (stores in source order; x86 keeps store order), and
    the harness's UART sends while the TX ring holds bytes instead of reading ``UDRIE0``, a
    register bit the two threads read-modify-write (a lost set leaves the reply in the ring)."""
    g = out / "src" / "grbl"
    for name in ("grbl-sim", "grbl-sim-strict"):
        mk = g / name / "Makefile"
        text = mk.read_text()
        if HARNESS_MARK in text:
            continue
        rule = "\t$(COMPILE) -include serial_hooks.h -c $< -o $@"
        se = g / name / "serial.c"
        uart = se.read_text()
        drain = "void simulate_write_interrupt(){\n  while (UCSR0B & (1<<UDRIE0)){"
        assert rule in text and drain in uart, f"unexpected grbl-sim sources in {g / name}"
        mk.write_text(text.replace(rule, f"\t$(COMPILE) -O0 -include serial_hooks.h -c $< -o $@  # {HARNESS_MARK}"))
        se.write_text(uart.replace(drain, f"/* {HARNESS_MARK} */\nextern volatile uint8_t serial_tx_buffer_head, "
                                          "serial_tx_buffer_tail;\nvoid simulate_write_interrupt(){\n"
                                          "  while (serial_tx_buffer_tail != serial_tx_buffer_head){"))
    run = {"shell": True, "capture_output": True, "text": True, "timeout": 600, "check": True}
    subprocess.run("rm -f ../serial.o serial.o grbl_sim.exe && make main", cwd=g / "grbl-sim", **run)
    subprocess.run("rm -f serial.o grbl_sim_strict.exe && make main EXTRA=-DSTRICT_RX SIM_EXE_NAME=grbl_sim_strict.exe",
                   cwd=g / "grbl-sim-strict", **run)
    for exe in ("grbl-sim/grbl_sim.exe", "grbl-sim-strict/grbl_sim_strict.exe"):
        shutil.copy(g / exe, out)


@contextmanager
def controller(folder: Path, eeprom: Path | None = None, strict: bool = False, steps: Path | None = None):
    """The firmware on the master side of a pseudo-terminal; yields the terminal's path. Each call
    boots a fresh controller (position 0, G92 cleared), like a board that resets when the port
    opens; ``eeprom`` is the folder keeping its EEPROM.DAT (settings, G54) across boots (default: a
    fresh one). ``strict``: the variant that drops RX overflow as the chip does (each drop logged
    as an ``RXDROP`` line in ``run/drops.log``). ``steps``: the firmware's own step log (grbl-sim
    ``-s``), one ``# block number N`` header per planner block it executed and the step counters
    where each ended (see :func:`executed_blocks`)."""
    import tty

    master, slave = os.openpty()
    run = eeprom
    if run is None:  # the firmware keeps its EEPROM.DAT in its working folder: a fresh one per test
        run = folder / "run"
        shutil.rmtree(run, ignore_errors=True)
    run.mkdir(exist_ok=True)
    exe = "grbl_sim_strict.exe" if strict else "grbl_sim.exe"
    log = ["-s", str(steps), "-r", str(SAMPLE_S)] if steps is not None else ["-s", "/dev/null"]
    proc = subprocess.Popen([str(folder / exe), "-n", "-t", "1", *log, "-b", "/dev/null"],
                            stdin=master, stdout=master, stderr=subprocess.DEVNULL, cwd=run,
                            env={**os.environ, "GRBL_DROP_LOG": str(run / "drops.log")})
    os.close(master)
    tty.setraw(slave)
    try:
        yield os.ttyname(slave)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        os.close(slave)


def _square(x, y, s=4.0):
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s], [x, y]]


def _job():
    """Three small engraved squares far apart: long travels between short cuts."""
    return vectorjob.from_dict({"schema": "egg.vectorjob/1", "units": "mm", "name": "firmware", "bed": [400, 400],
                                "material": "poplar-plywood-3mm",
                                "layers": [{"name": "ENGRAVE", "process": "engrave",
                                            "paths": [_square(10, 10), _square(250, 10), _square(250, 250)]}]})


def _on(pos, line, tol=0.05):
    (ax, ay, _), (bx, by, _) = line.start, line.end
    dx, dy = bx - ax, by - ay
    t = 0.0 if dx == dy == 0 else max(0.0, min(1.0, ((pos[0] - ax) * dx + (pos[1] - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(pos[0] - ax - t * dx, pos[1] - ay - t * dy) < tol


def test_generated_job_on_real_grbl_without_laser_mode_issue11(firmware, tmp_path):
    job = _job()
    text = gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser"))
    path = tmp_path / "job.gcode"
    path.write_text(text)
    checked = subprocess.run([str(firmware / "gvalidate.exe")], input=text, capture_output=True, text=True, timeout=60,
                             cwd=tmp_path)
    assert checked.returncode == 0, checked.stdout[-300:]  # GRBL's own parser accepts every line
    prog = program.parse(text, path=str(path))
    with controller(firmware) as port:
        link = session.connect(port, wake_s=1.0)
        try:
            for key, value in {110: 12000, 111: 12000, 120: 2000, 121: 2000, 32: 0}.items():
                link.write_setting(key, value)  # fast axes; laser mode stays OFF
            statuses = []
            read = link.read_lines

            def recording(timeout=0.01):
                lines = read(timeout)
                statuses.extend(protocol.parse_status(x) for x in lines if protocol.kind(x) == "status")
                return lines

            link.read_lines = recording
            res, _ = session.stream(link, prog, StreamOptions(), check_settings=False)
        finally:
            link.close()
    assert res.status == "done", res.message
    assert res.acked == len(prog.lines) + 1 and not res.skipped  # every line got ok (and the final G4 P0)
    travels = [line for line in prog.lines if line.motion and line.modal.motion == 0]
    cuts = [line for line in prog.lines if line.motion and line.modal.motion == 1]
    moving = [s for s in statuses if s.base_state == "Run" and s.position is not None]
    on_travel = [s for s in moving if any(_on(s.position, t) for t in travels) and not any(_on(s.position, c) for c in cuts)]
    assert len(on_travel) >= 3  # the 5 Hz polls did catch the head on its travels
    assert all(s.s == 0 for s in on_travel), [(s.position, s.s) for s in on_travel if s.s]
    assert any(s.s and s.s > 0 for s in moving)  # and the beam did fire on the cuts


FAST = {110: 12000, 111: 12000, 120: 2000, 121: 2000}


def _configure(firmware, eeprom, settings):
    """Boot once and write ``settings`` into the EEPROM kept in ``eeprom``."""
    with controller(firmware, eeprom) as port:
        link = session.connect(port, wake_s=1.0)
        try:
            for key, value in settings.items():
                link.write_setting(key, value)
        finally:
            link.close()


def _write_job(tmp_path, paths, name="job.gcode"):
    job = vectorjob.from_dict({"schema": "egg.vectorjob/1", "units": "mm", "name": "firmware", "bed": [400, 400],
                               "material": "poplar-plywood-3mm",
                               "layers": [{"name": "ENGRAVE", "process": "engrave", "paths": paths}]})
    path = tmp_path / name
    path.write_text(gcode.generate(job, presets.material(job.material), presets.machine("grbl-laser")))
    return path


def _cli(capsys, *args):
    from egg.cli import main

    rc = main(["machine", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out + out.err


def test_alarm_reset_is_confirmed_and_explained_on_real_grbl(firmware, tmp_path, capsys):
    """Soft limits on ($20=1, homing $22=1): the board boots locked and `status` exits 1 saying why;
    a job outside the travel is refused by the pre-flight with GRBL's own reason; streamed without
    the check, the firmware raises ALARM:2, halts and discards the first reset -- the sender sends
    it again, waits for the banner and reports the controller locked by ALARM:2, beam off; after
    that it answers again (`status` does not say "no reply"), and `unlock` brings it to Idle."""
    eeprom = tmp_path / "eeprom"
    _configure(firmware, eeprom, {**FAST, 32: 1, 22: 1, 20: 1})
    path = _write_job(tmp_path, [_square(10, 10), _square(60, 10)])
    with controller(firmware, eeprom) as port:
        rc, out = _cli(capsys, "status", "--port", port, "--wake", "1")
        assert rc == 1 and "Alarm (locked)" in out and "homing is enabled ($22=1)" in out
        rc, out = _cli(capsys, "stream", path, "--port", port, "--wake", "1", "--yes")
        assert rc == 2 and "Alarm (locked)" in out
        rc, out = _cli(capsys, "stream", path, "--port", port, "--wake", "1", "--yes", "--unlock")
        assert rc == 2 and "soft limits are on ($20=1)" in out and "ALARM:2" in out  # refused: nothing moved
        link = session.connect(port, wake_s=1.0)
        try:
            assert recovery.unlock(link).state == "Idle"
            resets = []
            write = link.write
            link.write = lambda data: (resets.append(data) if data == b"\x18" else None, write(data))[1]
            res, _ = session.stream(link, program.read(path), StreamOptions(), check_settings=False)
            assert res.status == "alarm" and res.alarm == 2 and res.beam_off
            assert "Alarm (locked)" in res.controller and "ALARM:2" in res.controller
            assert len(resets) >= 2  # the firmware threw the first reset away while raising the alarm
            st = link.status()
            assert st.base_state == "Alarm" and st.s == 0 and not link.halted
        finally:
            link.close()
        rc, out = _cli(capsys, "status", "--port", port, "--wake", "1")
        assert rc == 1 and "ALARM" not in out.split("state:")[0] and "Alarm (locked)" in out
        rc, out = _cli(capsys, "unlock", "--port", port, "--wake", "1")
        assert rc == 0 and "the controller is Idle" in out
        rc, out = _cli(capsys, "reset", "--port", port, "--wake", "1")
        assert rc == 0 and "the controller is Idle" in out  # GRBL locks at power-up only, not on a reset


def test_failed_homing_is_reported_on_real_grbl(firmware, tmp_path, capsys):
    """grbl-sim reads every limit switch as pressed: homing cannot pull off and the firmware raises
    ALARM:8 and resets itself; `egg machine home` waits for that and says so (exit 1)."""
    eeprom = tmp_path / "eeprom"
    _configure(firmware, eeprom, {**FAST, 22: 1})
    with controller(firmware, eeprom) as port:
        rc, out = _cli(capsys, "home", "--port", port, "--wake", "1")
    assert rc == 1 and "Alarm (locked)" in out and "ALARM:8" in out and "pull off" in out, out


def test_stream_unlocks_and_fits_the_job_with_a_work_offset_on_real_grbl(firmware, tmp_path, capsys):
    """A board that relocks at every connection: `stream --unlock` unlocks on the same connection;
    with the work zero set where the job lies inside the soft limits (G10 L2 P1), the pre-flight
    lets it run and every line gets ok."""
    eeprom = tmp_path / "eeprom"
    _configure(firmware, eeprom, {**FAST, 32: 1, 22: 1, 20: 1})
    path = _write_job(tmp_path, [_square(10, 10), _square(60, 10)])
    with controller(firmware, eeprom) as port:
        link = session.connect(port, wake_s=1.0)
        try:
            recovery.unlock(link)
            assert link.command("G10L2P1X-190Y-190")[0] == "ok"  # G54 in EEPROM: machine -190 is work 0
            assert "[G54:-190.000,-190.000,0.000]" in link.command("$#")[1]
        finally:
            link.close()
    with controller(firmware, eeprom) as port:  # a new boot: locked again, G54 kept
        rc, out = _cli(capsys, "stream", path, "--port", port, "--wake", "1", "--yes", "--unlock")
        assert rc == 0, out
        assert f"{len(program.read(path).lines)} lines streamed" in out


def test_error_skip_names_the_line_and_fails_on_real_grbl(firmware, tmp_path, capsys):
    path = _write_job(tmp_path, [_square(10, 10), _square(30, 10)])
    lines = path.read_text().splitlines()
    bad = next(i for i, l in enumerate(lines) if l.startswith("G1")) + 2
    lines[bad - 1] += " Q5"  # error:20, unsupported word: GRBL raises no alarm and goes on
    path.write_text("\n".join(lines) + "\n")
    _configure(firmware, tmp_path / "eeprom", {**FAST, 32: 1})
    with controller(firmware, tmp_path / "eeprom") as port:
        rc, out = _cli(capsys, "stream", path, "--port", port, "--wake", "1", "--yes", "--on-error", "skip")
    assert rc == 1 and f"skipped (not run): line {bad} (" in out and "error:20" in out


def test_resume_after_an_error_and_a_fix_on_real_grbl(firmware, tmp_path):
    """error:N stops the job (hold, confirmed reset: Idle, position kept); the line is fixed in the
    file (after the resume point, so the journal still fits) and --resume on the same controller
    continues from where the head stopped; a freshly booted controller (position 0, not homed) is
    refused before anything moves."""
    path = _write_job(tmp_path, [_square(10 + 22 * k, 10, 18) for k in range(8)])  # 174 mm: within $130=200
    lines = path.read_text().splitlines()
    cuts = [i for i, l in enumerate(lines) if l.startswith("G1")]
    bad = cuts[30]  # in the 7th square: parsed once the planner (15 blocks) and RX buffer ran well ahead
    good = lines[bad]
    lines[bad] = good + " Q5"
    path.write_text("\n".join(lines) + "\n")
    jpath = tmp_path / "job.journal.json"
    _configure(firmware, tmp_path / "eeprom", {**FAST, 32: 1})
    with controller(firmware, tmp_path / "eeprom") as port:
        link = session.connect(port, wake_s=1.0)
        try:
            res, _ = session.stream(link, program.read(path), StreamOptions(journal=str(jpath)))
        finally:
            link.close()
        assert res.status == "error" and res.error["code"] == 20 and res.error["line"] == bad + 1
        assert "the controller is Idle" in res.message  # the reset was confirmed
        rec = journal.read(jpath)
        assert rec.machine_position_mm is not None and rec.machine_position_mm[:2] != (0.0, 0.0)
        kept = jpath.read_text()
        lines[bad] = good
        path.write_text("\n".join(lines) + "\n")
        link = session.connect(port, wake_s=1.0)
        try:
            res2, streamer = session.stream(link, program.read(path), StreamOptions(journal=str(jpath)), resume=True)
        finally:
            link.close()
    assert res2.status == "done", res2.message
    assert journal.read(jpath).state == "done"
    # it went on from where the head stood (held, then reset: the position is kept), beam off on the way
    prog = program.read(path)
    first = streamer.entries[:8]
    travel = next((t for t, src, _ in first if src is None and t.startswith("G0")), None)
    stood = tuple(rec.machine_position_mm)
    start = streamer.start_index
    assert start >= rec.resume_index and prog.lines[start].source <= bad + 1
    if travel is not None:
        assert travel == f"G0X{stood[0]:.4f}Y{stood[1]:.4f}" or travel == "G0X{:.4f}Y{:.4f}".format(*prog.lines[start].start[:2])
    with controller(firmware, tmp_path / "eeprom") as port:
        jpath.write_text(kept)  # the journal of the stop again, on a controller that booted afresh
        link = session.connect(port, wake_s=1.0)
        try:
            with pytest.raises(EggError, match="refusing to resume .*did not run homed"):
                session.stream(link, program.read(path), StreamOptions(journal=str(jpath)), resume=True)
            assert link.status().mpos == (0.0, 0.0, 0.0)
        finally:
            link.close()


def test_console_jog_set_zero_and_overrides_on_real_grbl(firmware, tmp_path, capsys):
    """The technician's chores through the same link: a jog moves the head (beam off) and set-zero
    makes that the work zero (WCO = the position); a feed override key during a stream reaches the
    firmware (its status reports show Ov:90)."""
    _configure(firmware, tmp_path / "eeprom", {**FAST, 32: 1})
    path = _write_job(tmp_path, [_square(10, 10, 30), _square(50, 10, 30)])
    with controller(firmware, tmp_path / "eeprom") as port:
        rc, out = _cli(capsys, "console", "--port", port, "--wake", "1", "--jog", "10", "5", "--jog-feed", "3000",
                       "--set-zero", "XY")
        assert rc == 0, out
        assert "machine position 10.000, 5.000, 0.000 mm" in out and "work offset [10.0, 5.0, 0.0] mm" in out
        link = session.connect(port, wake_s=1.0)
        try:
            asked = []

            def control():
                if not asked:
                    asked.append(1)
                    return "feed-10"
                return None

            res, _ = session.stream(link, program.read(path), StreamOptions(), control=control)
            assert res.status == "done", res.message
            assert any("Ov:90,100,100" in line for line in link.log)
        finally:
            link.close()


# ---------------------------------------------------------------- randomized fault injection, then --resume
# The outside harness's check, on the real firmware: a job is streamed, a fault is injected at a line
# drawn with a fixed seed, the job is resumed, and the FIRMWARE's own record (its step log: one header
# per planner block it executed and the step counters where each ended) must show every move of the
# program run exactly once across the two runs, each ending where the program says (work offset
# included), the resume's repositioning travel aside; the beam is off by the next status report after
# the fault.

STEPS_PER_MM = 250.0  # GRBL's default $100..$102
SAMPLE_S = 0.002  # the step log's sampling interval (firmware time)


def head_track(steps: Path) -> list[tuple]:
    """Where the firmware's step counters put the head (machine mm), every ``SAMPLE_S`` while a
    block executes and at every block change, from a grbl-sim step log."""
    out = []
    for line in steps.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            out.append(tuple(int(v) / STEPS_PER_MM for v in line.split(None, 1)[1].split(",")[:3]))
    return out


def _circles(n=3, r=5.0, k=16):
    """``n`` engraved polygons of ``k`` sides: many short moves, so faults land mid-path."""
    return [[[20 + 18 * i + r * math.cos(2 * math.pi * j / k), 20 + r * math.sin(2 * math.pi * j / k)]
             for j in range(k + 1)] for i in range(n)]


def _path(prog, wco=(0.0, 0.0, 0.0)) -> list[tuple]:
    """The program's moves as machine-frame points, from the power-up position (0, 0, 0)."""
    pts = [(0.0, 0.0, 0.0)]
    for line in prog.lines:
        if line.motion:
            end = tuple(e + w for e, w in zip(line.end, wco))
            if math.dist(end, pts[-1]) > 1e-9:
                pts.append(end)
    return pts


def _param(p, a, b):
    """(distance of ``p`` from segment a-b, position along it in mm)."""
    d = [y - x for x, y in zip(a, b)]
    L = math.sqrt(sum(v * v for v in d))
    t = 0.0 if L == 0 else max(0.0, min(L, sum((pi - ai) * di for pi, ai, di in zip(p, a, d)) / L))
    return math.dist(p, [ai + t / L * di if L else ai for ai, di in zip(a, d)]), t


def assert_path_run_once(track: list, pts: list, tol=0.02) -> None:
    """The head's track (firmware samples, both runs one after the other on the same controller)
    went along the program's path once, in order, from start to end: every sample lies on a segment
    at or after the one before, never back along it (a part run twice), never jumping over path the
    head did not travel (a move skipped), and it ends at the last point."""
    j, along = 0, 0.0  # segment index, mm along it
    prev = track[0]
    cum = [0.0]
    for a, b in zip(pts, pts[1:]):
        cum.append(cum[-1] + math.dist(a, b))
    for n, p in enumerate(track):
        for k in range(j, min(j + 60, len(pts) - 1)):
            dist, t = _param(p, pts[k], pts[k + 1])
            if dist <= tol and (k > j or t >= along - tol):
                break
        else:
            raise AssertionError(f"sample {n} at {p} is off the program's path after segment {j} "
                                 f"({pts[j]} -> {pts[j + 1]}, {along:.3f} mm along)")
        travelled = cum[k] + t - cum[j] - along  # along the program's path
        assert travelled <= math.dist(prev, p) + 0.25, \
            f"sample {n}: the head went straight from {prev} to {p}, skipping {travelled:.2f} mm of the program's path"
        j, along, prev = k, t, p
    assert not _far3(track[-1], pts[-1]) and j >= len(pts) - 3, (track[-1], pts[-1], j, len(pts))


def _far3(a, b, tol=1.5 / STEPS_PER_MM):
    return max(abs(x - y) for x, y in zip(a, b)) > tol


class Timed:
    """Every line read on ``link`` and every write to it, with the link's clock: (t, "R"|"W", data);
    :meth:`mark` adds an event of the test's own (the cut)."""

    def __init__(self, link):
        self.events, self.link = [], link
        read, write = link.read_lines, link.write

        def timed_read(timeout=0.01):
            lines = read(timeout)
            self.events.extend((link.clock(), "R", x) for x in lines)
            return lines

        def timed_write(data):
            self.events.append((link.clock(), "W", data))
            return write(data)

        link.read_lines, link.write = timed_read, timed_write

    def mark(self, what):
        self.events.append((self.link.clock(), what, None))


def stop_reaction(events, fault) -> float:
    """Seconds (link clock) from the fault (the first event ``fault(kind, data)`` accepts) to the
    first stop byte the sender wrote after it (feed hold ``!`` or reset ``0x18``); raises if none."""
    t0 = next(t for t, k, d in events if fault(k, d))
    return next(t for t, k, d in events if t >= t0 and k == "W" and d in (b"!", b"\x18")) - t0


def beam_off_shown(events, fault) -> bool:
    """After the fault the firmware showed the beam off: its banner (a reset switches spindle and
    laser off first), an ``ALARM:N`` (GRBL stops the beam before it reports one), or a status
    report in ``Hold:0`` (GRBL 1.1h's DISABLE_LASER_DURING_HOLD), ``Idle`` or ``Alarm``."""
    t0 = next(t for t, k, d in events if fault(k, d))
    return any(t >= t0 and k == "R" and (protocol.kind(d) in ("banner", "alarm") or (
        protocol.kind(d) == "status" and protocol.parse_status(d).state in ("Hold:0", "Idle", "Alarm")))
        for t, k, d in events)


def laser_when_stopped(steps: Path) -> int:
    """The firmware's laser PWM value (grbl-sim's step log, 4th column: the spindle OCR register
    while its output is on, else 0) in the last sample of the first run (the samples before the
    longest pause in firmware time: the reconnection)."""
    rows = [line.split() for line in steps.read_text().splitlines() if line.strip() and not line.startswith("#")]
    times = [float(r[0]) for r in rows]
    gap = max(range(1, len(rows)), key=lambda i: times[i] - times[i - 1])
    return int(rows[gap - 1][-1])


class _Injector:
    """``control()`` for a stream: once ``at`` lines are acknowledged, do ``action(link)`` once."""

    def __init__(self, link, at, action):
        self.link, self.at, self.action, self.streamer, self.fired = link, at, action, None, False

    def observe(self, streamer):
        self.streamer = streamer

    def __call__(self):
        if not self.fired and self.streamer is not None and self.streamer.acked >= self.at:
            self.fired = True
            self.action(self.link)
        return None


def _wait_idle(link, seconds=20.0):
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        st = link.status()
        if st.base_state == "Idle":
            return st
        time.sleep(0.1)
    raise AssertionError("the controller did not come to rest")


class HostTooBusy(Exception):
    """The track check failed on a run where grbl-sim's stall rescue fired (see its patch_sim.py:
    on a loaded host the firmware's main thread is descheduled and the simulated stepper runs dry,
    stopping short of its target -- impossible on the chip): that failure says nothing about the
    sender. (A run that passes with a rescue logged still counts.)"""


def fault_case(firmware, tmp_path, kind, seed, strict=False, tries=3):
    """:func:`_fault_case`, again on a fresh controller when the host was too busy for grbl-sim."""
    for attempt in range(tries):
        try:
            return _fault_case(firmware, tmp_path / f"try{attempt}", kind, seed, strict)
        except HostTooBusy as exc:
            last = exc
    pytest.skip(f"grbl-sim lost steps {tries} times on this loaded host ({last}); the track cannot be judged")


def _fault_case(firmware, tmp_path, kind, seed, strict=False):
    """Stream a job to the real firmware, inject ``kind`` at a random line (``seed``), resume."""
    import random

    rnd = random.Random(seed)
    tmp_path.mkdir(parents=True)
    eeprom = tmp_path / "eeprom"
    soft = kind == "alarm"
    _configure(firmware, eeprom, {**FAST, 32: 1, **({22: 1, 20: 1} if soft else {})})
    good = _write_job(tmp_path, _circles())
    lines = good.read_text().splitlines()
    cuts = [i for i, l in enumerate(lines) if l.startswith("G1")]
    at = rnd.randrange(25, len(cuts) - 10)  # after the planner (15 blocks) and RX buffer have filled
    path = tmp_path / "faulty.gcode"
    if kind == "error":
        bad = lines[:cuts[at]] + [lines[cuts[at]] + " Q5"] + lines[cuts[at] + 1:]  # error:20
    elif kind == "alarm":
        bad = lines[:cuts[at]] + ["G1X300Y20"] + lines[cuts[at]:]  # outside the soft limits: ALARM:2
    else:
        bad = lines
    path.write_text("\n".join(bad) + "\n")
    jpath = tmp_path / "faulty.gcode.journal.json"
    steps1 = tmp_path / "steps.log"
    wco = (0.0, 0.0, 0.0)
    with controller(firmware, eeprom, strict=strict, steps=steps1) as port:
        link = session.connect(port, wake_s=1.0)
        try:
            if soft:
                recovery.unlock(link)
                assert link.command("G10L2P1X-190Y-190")[0] == "ok"  # the job inside the travel window
                wco = (-190.0, -190.0, 0.0)
            timed = Timed(link)

            def cut(lk):
                timed.mark("cut")
                lk.port.close()

            action = {"reset": lambda lk: lk.write(b"\x18"), "cut": cut}.get(kind)
            inject = _Injector(link, len([x for x in lines[:cuts[at]] if x and not x.startswith(";")]),
                               action or (lambda lk: None))
            # the soft-limit move must reach the firmware: the pre-flight would refuse the job
            res, _ = session.stream(link, program.read(path), StreamOptions(journal=str(jpath)), control=inject,
                                    observer=inject.observe, check_settings=not soft)
            # a reset while moving: GRBL 1.1h raises ALARM:3 at once (position may be lost), and says so
            want = {"error": ("error",), "alarm": ("alarm",), "reset": ("reset", "alarm"), "cut": ("lost",)}[kind]
            assert res.status in want, res.message
            assert kind != "alarm" or res.alarm == 2
            assert res.beam_off, res.message  # the cut link too: the port is opened again and the controller stopped
            fault = {"error": lambda k, d: k == "R" and d.startswith("error:"), "alarm": lambda k, d: k == "R" and d.startswith("ALARM:"),
                     "reset": lambda k, d: k == "W" and d == b"\x18", "cut": lambda k, d: k == "cut"}[kind]
            # the sender stops the machine before its next status poll (it does not wait for one) ...
            assert stop_reaction(timed.events, fault) <= STATUS_INTERVAL_S
            assert beam_off_shown(timed.events, fault)  # ... and the firmware shows the beam off
        finally:
            link.close()
        path.write_text(good.read_text())  # the fix: after the resume point, so the journal still fits
        link = session.connect(port, wake_s=1.0)
        try:
            if kind == "cut":
                _wait_idle(link)  # stopped by the sender once it had opened the port again
            if soft or kind == "reset":
                recovery.unlock(link)
            res2, _ = session.stream(link, program.read(path), StreamOptions(journal=str(jpath)), resume=True)
            assert res2.status == "done", res2.message
            final = _wait_idle(link).mpos  # the step log stops sampling once the planner is empty
        finally:
            link.close()
    harness = (eeprom / "drops.log").read_text() if (eeprom / "drops.log").is_file() else ""
    try:
        assert_path_run_once(head_track(steps1) + [final], _path(program.read(path), wco))
    except AssertionError:
        if "RESCUE" in harness:  # grbl-sim's stall rescue fired: its stepper may have stopped short
            raise HostTooBusy(harness.strip().splitlines()[-1]) from None
        raise
    if kind in ("error", "cut"):  # held, then reset: the firmware's own laser output was off when the head stood
        assert laser_when_stopped(steps1) == 0
    if strict:
        drops = eeprom / "drops.log"  # GRBL_DROP_LOG of the strict firmware
        assert not drops.is_file() or "RXDROP" not in drops.read_text(), drops.read_text()[:300]




@pytest.mark.parametrize("kind,seed", [("error", 1), ("alarm", 2), ("reset", 3), ("cut", 4)])
def test_fault_at_a_random_line_then_resume_runs_every_move_once_on_real_grbl(firmware, tmp_path, kind, seed):
    fault_case(firmware, tmp_path, kind, seed)


def test_fault_and_resume_on_the_strict_firmware_drops_no_byte(firmware, tmp_path):
    """The variant that drops RX overflow as the chip does: the same check, and no byte dropped."""
    fault_case(firmware, tmp_path, "error", 5, strict=True)


def test_the_track_check_catches_a_part_run_twice_and_a_skipped_move():
    """The checker itself, on made-up tracks: it must fail on a re-run and on a skip."""
    pts = [(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (10.0, 10.0, 0.0), (0.0, 10.0, 0.0)]

    def along(a, b, n=50):
        return [tuple(x + (y - x) * i / n for x, y in zip(a, b)) for i in range(n + 1)]

    good = along(pts[0], pts[1]) + along(pts[1], pts[2]) + along(pts[2], pts[3])
    assert_path_run_once(good, pts)
    twice = along(pts[0], pts[1]) + along(pts[1], (10.0, 5.0, 0.0)) + along((10.0, 2.0, 0.0), pts[2]) + along(pts[2], pts[3])
    with pytest.raises(AssertionError, match="off the program's path"):
        assert_path_run_once(twice, pts)  # back along the second move: its first part burnt twice
    skipped = along(pts[0], pts[1]) + along(pts[1], pts[3])
    with pytest.raises(AssertionError):
        assert_path_run_once(skipped, pts)  # straight across: the second and third moves not run


def test_hold_to_jog_stops_on_release_on_real_grbl(firmware, tmp_path):
    """Continuous jog while a button is held (0.6 s), jog-cancel on release: the head went the way
    asked, stopped within its deceleration distance plus one step of where it was at the release,
    and the controller is Idle with the beam off."""
    import time

    from machines import console

    _configure(firmware, tmp_path / "eeprom", {**FAST, 32: 1})
    with controller(firmware, tmp_path / "eeprom") as port:
        link = session.connect(port, wake_s=1.0)
        try:
            t0 = time.monotonic()
            seen = {}

            def held():
                if time.monotonic() - t0 < 0.6:
                    return True
                if "release" not in seen:
                    seen["release"] = link.status().mpos
                return False

            state = console.hold_to_jog(link, 1.0, 1.0, held, feed_mm_min=3000.0)
            st = link.status()
        finally:
            link.close()
    assert state.state == "Idle" and st.s == 0
    x, y, _ = st.mpos
    assert x > 5 and x == pytest.approx(y, abs=0.01)  # along the diagonal asked, about 0.6 s at 50 mm/s
    v, a = 3000.0 / 60.0, 2000.0  # mm/s; $120/$121 of FAST, mm/s^2
    rx, ry, _ = seen["release"]
    assert math.dist((x, y), (rx, ry)) <= v * v / (2 * a) + v * 0.05 + 0.2  # the status lags a poll at most


def test_arrow_key_repeats_jog_and_stop_after_the_last_repeat_on_real_grbl(firmware, tmp_path):
    """A terminal's key stream has presses and auto-repeats, no release: a tap of the right arrow
    (one increment), then, once that jog has ended, the key held: repeats every 40 ms for 0.6 s,
    then nothing; ``q`` later. The head went right only, and stopped within v^2/2a plus what it
    runs in the release time (1.5 repeat intervals) of where it was at the last repeat read;
    Idle, beam off."""
    import time

    from machines import console

    _configure(firmware, tmp_path / "eeprom", {**FAST, 32: 1})
    with controller(firmware, tmp_path / "eeprom") as port:
        link = session.connect(port, wake_s=1.0)
        try:
            events, seen = [], {}

            def next_key(timeout):
                if "tap" not in seen:
                    seen["tap"] = True
                    return "right"
                if "held" not in seen:  # once the tap's jog has ended, the key goes down again and stays down
                    if timeout is not None:
                        time.sleep(timeout)
                        return None
                    seen["held"] = time.monotonic()
                    events.extend([(0.04 * k, "right") for k in range(1, 16)] + [(1.5, "quit")])
                    return "right"
                while True:
                    now = time.monotonic() - seen["held"]
                    if events and events[0][0] <= now:
                        _, key = events.pop(0)
                        if len(events) == 1:
                            seen["last repeat"] = link.status().mpos
                        return key
                    wait = events[0][0] - now if events else 1.0
                    if timeout is not None and timeout < wait:
                        time.sleep(timeout)
                        return None
                    time.sleep(wait)

            stops = []
            state = console.key_jog(link, next_key, feed_mm_min=3000.0, on_stop=stops.append)
            st = link.status()
        finally:
            link.close()
    v, a = 3000.0 / 60.0, 2000.0  # mm/s; $120/$121 of FAST, mm/s^2
    run_on = v * v / (2 * a) + v * 1.5 * console.REPEAT_S  # deceleration + the release time's travel, mm
    assert state.state == "Idle" and st.s == 0 and len(stops) >= 2
    tap = stops[0].status.mpos[0]
    assert 0 <= tap <= run_on + 0.01  # the tap: at most a short move, stopped by the missing repeat
    x, y, _ = st.mpos
    assert x > tap + 3 and abs(y) < 1e-6  # then held: right only, on and on
    overrun = x - seen["last repeat"][0]
    assert 0 <= overrun <= run_on + v * STATUS_INTERVAL_S  # the status at the last repeat lags up to a poll
