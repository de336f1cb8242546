"""egg.parallel: work in a forked child gives what it would give here, its errors are raised
here, a child that dies has its work redone here, and a layout on two cores is the layout in
one process, field for field.

The forking cases run in a fresh interpreter, as a command does: this test process may hold
threads of other tests (dask's offload thread, say), where egg.parallel rightly does not fork.
"""

import json
import os
import subprocess
import sys
import textwrap
import threading
import time

import psutil
import pytest

from egg import parallel

two_cores = pytest.mark.skipif(not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
                               reason="needs Linux and two cores")


def _fresh(code: str, **env) -> str:
    """Standard output of ``code`` run in a fresh interpreter (failing the test if it fails)."""
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


@two_cores
def test_the_child_computes_in_another_process():
    out = _fresh("""
        import os
        import numpy as np
        from egg import parallel
        assert parallel.available()
        here, there = parallel.both(os.getpid, os.getpid)
        assert here == os.getpid() and there != here
        assert parallel.start(lambda: np.arange(5) ** 2).result().tolist() == [0, 1, 4, 9, 16]
        assert parallel.start(os.getpid, fork=False).result() == os.getpid()
        print("ok")
    """)
    assert out.strip() == "ok"


@two_cores
def test_an_error_of_the_child_is_raised_here():
    out = _fresh("""
        import os
        from egg import parallel
        from egg.errors import InfeasiblePatchError
        parent = os.getpid()
        def fails():
            assert os.getpid() != parent
            raise InfeasiblePatchError("no member of family 1 fits; try another --alpha")
        try:
            parallel.both(lambda: 1, fails)
        except InfeasiblePatchError as exc:
            print(exc)
    """)
    assert out.strip() == "no member of family 1 fits; try another --alpha"


@two_cores
def test_a_child_that_dies_has_its_work_done_here():
    out = _fresh("""
        import os
        from egg import parallel
        parent = os.getpid()
        def dies_unless_here():
            if os.getpid() != parent:
                os.kill(os.getpid(), 9)
            return "done here"
        print(parallel.both(lambda: 0, dies_unless_here))
    """)
    assert out.strip() == "(0, 'done here')"


def test_one_process_with_egg_workers_1(monkeypatch):
    monkeypatch.setenv(parallel.ENV, "1")
    assert not parallel.available()
    assert parallel.both(os.getpid, os.getpid) == (os.getpid(), os.getpid())


def test_one_process_where_other_threads_run():
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not parallel.available()
        assert parallel.both(os.getpid, os.getpid) == (os.getpid(), os.getpid())
    finally:
        stop.set()
        other.join()


@two_cores
def test_a_layout_on_two_cores_is_the_layout_in_one_process(tmp_path):
    """The whole command, forking and not: the same design.json, field for field."""
    docs = {}
    for workers in ("2", "1"):
        out = tmp_path / f"design-{workers}.json"
        done = subprocess.run([sys.executable, "-m", "egg.cli", "layout", "example:saddle", "--members", "6", "6",
                               "--out", str(out)], capture_output=True, text=True, timeout=300,
                              env={**os.environ, parallel.ENV: workers})
        assert done.returncode == 0, done.stderr[-2000:]
        docs[workers] = json.loads(out.read_text())
    assert docs["2"] == docs["1"]


@two_cores
def test_ctrl_c_while_forking_is_raised_and_ends_the_child():
    """A Ctrl-C that arrives while the child is being forked (here: sent by a fork handler) is
    raised as KeyboardInterrupt, not taken inside the fork's own handlers and lost (as it was,
    2 of 24 times, when signalled at the fork), and the child does not outlive the process."""
    out = _fresh("""
        import os, signal, time
        import psutil
        from egg import parallel
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a background job inherits it ignored
        os.register_at_fork(before=lambda: os.kill(os.getpid(), signal.SIGINT))
        try:
            parallel.both(lambda: time.sleep(0.5), lambda: time.sleep(60))
            print("not interrupted")
        except KeyboardInterrupt:
            print("interrupted")
        print(" ".join(str(c.pid) for c in psutil.Process().children()))
    """)
    said, children = (out.splitlines() + [""])[:2]
    assert said == "interrupted"
    pids = [int(p) for p in children.split()]
    assert pids  # the child was forked ...
    deadline = time.monotonic() + 10
    while any(psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE for p in pids):
        assert time.monotonic() < deadline, "a forked child outlived its process"
        time.sleep(0.05)  # ... and is gone with it
