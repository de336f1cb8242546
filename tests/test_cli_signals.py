"""Signals in the middle of a command (issue 11): Ctrl-C and SIGTERM end ``egg`` with one line
and exit 130 / 143, and leave no half-written file (writes are atomic)."""

import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest

EGG = [str(Path(sys.executable).parent / "egg")]


def _as_at_a_terminal():
    """Ctrl-C as a terminal delivers it: a job started in the background by a shell (as CI may
    start this suite) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_layout_leaves_nothing_half_written(tmp_path, sig, code):
    proc = subprocess.Popen(EGG + ["layout", "example:pavilion", "--members", "30", "30", "--out", "design.json",
                                   "--pictures", "pics"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_as_at_a_terminal)
    # stderr is not a terminal, so each finished step is one line: signal once the distance maps
    # are done (the members and the writing are still to come; a signal at a fork itself is
    # tests/test_parallel.py's case)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "distance map, family 1" in line:
            break
    children = psutil.Process(proc.pid).children(recursive=True)  # forked for a step (egg.parallel), if any
    proc.send_signal(sig)
    _, rest = proc.communicate(timeout=60)
    err = "".join(seen) + rest
    assert proc.returncode == code, err
    assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]  # none outlives it
    lines = err.strip().splitlines()
    assert "Traceback" not in err and "files already written are complete" in lines[-1]
    leftovers = [p.name for p in tmp_path.rglob("*") if p.is_file() and p.name.endswith(".tmp")]
    assert leftovers == [] and not (tmp_path / "design.json").exists()
