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
    done = subprocess.run(["bash", str(build), str(out)], capture_output=True, text=True, timeout=600)
    if done.returncode != 0 or not (out / "grbl_sim.exe").is_file():
        pytest.skip(f"building the real GRBL firmware failed (see {out / 'build.log'}): {done.stderr.strip()[-200:]}")
    return out


@contextmanager
def controller(folder: Path, eeprom: Path | None = None, strict: bool = False):
    """The firmware on the master side of a pseudo-terminal; yields the terminal's path. Each call
    boots a fresh controller (position 0, G92 cleared), like a board that resets when the port
    opens; ``eeprom`` is the folder keeping its EEPROM.DAT (settings, G54) across boots (default: a
    fresh one). ``strict``: the variant that drops RX overflow as the chip does."""
    import tty

    master, slave = os.openpty()
    run = eeprom
    if run is None:  # the firmware keeps its EEPROM.DAT in its working folder: a fresh one per test
        run = folder / "run"
        shutil.rmtree(run, ignore_errors=True)
    run.mkdir(exist_ok=True)
    exe = "grbl_sim_strict.exe" if strict else "grbl_sim.exe"
    proc = subprocess.Popen([str(folder / exe), "-n", "-t", "1", "-s", "/dev/null", "-b", "/dev/null"],
                            stdin=master, stdout=master, stderr=subprocess.DEVNULL, cwd=run)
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
