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

from egg.contracts import vectorjob
from machines import gcode, presets, program, protocol, session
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
