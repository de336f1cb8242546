"""Independent pieces of work on two cores: :func:`start` and :func:`both`.

The layout has steps that need nothing of each other: reading the surface file while the layout
code is imported, the boundary geodesics (the edge-flip solver: the quad's sides and, in a
child of that child, its diagonals) while the geodesic tracer is built, the distance maps of
family 0 and family 1 beside what lies inside the quad (offsets, holes, curvature fits), and
the members of the two families. :func:`start` runs work in a forked child process, which
inherits the surface and every solver already built (copy-on-write), while this process goes
on; the child sends its result back through a pipe (pickled) and ends. :func:`both` runs one
piece here and the other in such a child.

The child is used only where it can help and is safe: on Linux (``os.fork``; macOS forks
badly once system frameworks are loaded, Windows has no fork), with more than one core available
to this process, outside a worker process of a pool (:mod:`egg.evaluation` already runs one
candidate per core), in a process with one thread (a fork copies only the calling thread, and a
lock another thread holds would never be released in the child) and unless ``EGG_WORKERS=1``
is set. Otherwise both run here, one after the other: the results are the same either way, as
the same code computes them.

Ctrl-C and SIGTERM are held while a child is forked (a signal taken inside ``os.fork()``'s own
handlers would be lost) and taken as soon as it is; children not yet waited for are ended when
this process exits.

An exception of the child's work is raised here as if it had run here. A child that dies
without a result (killed, out of memory) costs nothing but time: its work is then done here.
"""

from __future__ import annotations

import atexit
import os
import pickle
import signal
import sys
from typing import Callable, TypeVar

A = TypeVar("A")
B = TypeVar("B")

#: set ``EGG_WORKERS=1`` to run everything in one process
ENV = "EGG_WORKERS"


def available() -> bool:
    """Whether :func:`both` forks (module docstring)."""
    if not sys.platform.startswith("linux") or os.environ.get(ENV, "").strip() == "1":
        return False
    import multiprocessing
    import threading

    if multiprocessing.parent_process() is not None or threading.active_count() > 1:
        return False  # a pool's worker, or threads that might hold a lock the child would wait for
    return len(os.sched_getaffinity(0)) > 1


class Pending:
    """Work started by :func:`start`: :meth:`result` waits for it and returns (or raises) what it
    gave."""

    def __init__(self, work: Callable[[], B], fork: bool = True):
        self.work, self.pid, self.pipe = work, None, None
        if not (fork and available()):
            return
        read, write = os.pipe()
        # Ctrl-C and SIGTERM wait until the child is forked and known: one taken inside the
        # fork's own handlers (logging's, threading's) would be printed and lost, not raised
        held = signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
        try:
            pid = os.fork()
            if pid == 0:  # the child: compute, send, and end without running this process's exit code
                signal.pthread_sigmask(signal.SIG_SETMASK, held)
                os.close(read)
                _send(write, work)
            _children.add(pid)
            os.close(write)
            self.pid, self.pipe = pid, os.fdopen(read, "rb")
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)

    def result(self) -> B:
        if self.pid is None:
            return self.work()
        try:
            data = self.pipe.read()
        except BaseException:  # interrupted while waiting: the child's work is not wanted
            self.cancel()
            raise
        self.pipe.close()
        os.waitpid(self.pid, 0)
        _children.discard(self.pid)
        self.pid = -1
        try:
            ok, value = pickle.loads(data)
        except Exception:  # noqa: BLE001 - the child died before it sent a whole result
            return self.work()
        if not ok:
            raise value
        return value

    def cancel(self) -> None:
        """End the child, if it still runs (its result is not wanted)."""
        if self.pid not in (None, -1):
            _end(self.pid)
            self.pipe.close()
            self.pid = -1


#: the signals held while a child is forked
HELD = {signal.SIGINT, signal.SIGTERM}
#: children forked and not yet waited for, ended at exit whatever way this process ends
_children: set[int] = set()


def _end(pid: int) -> None:
    """Kill child ``pid`` and wait for it."""
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except (ProcessLookupError, ChildProcessError):  # already gone
        pass
    _children.discard(pid)


@atexit.register
def _end_children() -> None:
    """No child outlives this process: one still running at exit (an exception, or a signal
    taken just after its fork, ended the command before its result was read) is ended."""
    for pid in list(_children):
        _end(pid)


def _send(fd: int, work: Callable) -> None:
    """In the child: run ``work``, pickle (True, result) or (False, exception) into ``fd``, and
    end the process."""
    status = 0
    try:
        try:
            message = (True, work())
        except BaseException as exc:  # noqa: BLE001 - sent to the parent, raised there
            message = (False, exc)
        with os.fdopen(fd, "wb") as pipe:
            pickle.dump(message, pipe, protocol=pickle.HIGHEST_PROTOCOL)
    except BaseException:  # noqa: BLE001 - nothing may escape into the parent's code
        status = 1
    finally:
        os._exit(status)


def start(work: Callable[[], B], fork: bool = True) -> Pending:
    """Start ``work()`` in a forked child where :func:`available` and ``fork`` (else it runs at
    :meth:`Pending.result`), so that this process can go on meanwhile."""
    return Pending(work, fork)


def both(here: Callable[[], A], there: Callable[[], B]) -> tuple[A, B]:
    """``(here(), there())``, with ``there`` in a forked child while ``here`` runs in this
    process where :func:`available`, else one after the other."""
    pending = start(there)
    try:
        mine = here()
    except BaseException:
        pending.cancel()
        raise
    return mine, pending.result()
