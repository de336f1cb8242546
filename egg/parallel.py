"""Independent pieces of work on two cores: :func:`start`, :func:`steps` and :func:`both`.

The layout has steps that need nothing of each other: reading the surface file while the layout
code is imported, the boundary geodesics (the edge-flip solver) while the geodesic tracer is
built, the patch's diagonals, holes and curvature while the distance maps are shot, and the
distance maps and members of family 0 and family 1. :func:`start` runs work in a forked child
process, which inherits the surface and every solver already built (copy-on-write), while this
process goes on; the child sends its result back through a pipe (pickled) and ends.
:func:`steps` does the same for a generator, whose results are sent one by one as they are
computed (the quad first, which the distance maps need, then what only the check needs).
:func:`both` runs one piece here and the other in such a child.

The child is used only where it can help and is safe: on Linux (``os.fork``; macOS forks
badly once system frameworks are loaded, Windows has no fork), with more than one core available
to this process, outside a worker process of a pool (:mod:`egg.evaluation` already runs one
candidate per core), in a process with one thread (a fork copies only the calling thread, and a
lock another thread holds would never be released in the child) and unless ``EGG_WORKERS=1``
is set. Otherwise both run here, one after the other: the results are the same either way, as
the same code computes them.

Open: a Ctrl-C or SIGTERM that arrives during ``os.fork()`` itself is taken inside the fork's
own handlers (logging's) and lost; the command then runs on.

An exception of the child's work is raised here as if it had run here. A child that dies
before it sent a result (killed, out of memory) costs nothing but time: its work is then done
here (a generator from its start, skipping the results already received).
"""

from __future__ import annotations

import os
import pickle
import sys
from typing import Callable, Iterator, TypeVar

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
    """Work started by :func:`start` or :func:`steps`: :meth:`next` waits for its next result and
    returns (or raises) it, :meth:`result` for work with one result."""

    def __init__(self, steps: Callable[[], Iterator], fork: bool = True):
        self.steps, self.taken, self.here = steps, 0, None
        self.pid, self.pipe = None, None
        if not (fork and available()):
            return
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, and end without running this process's exit code
            os.close(read)
            _send(write, steps)
        os.close(write)
        self.pid, self.pipe = pid, os.fdopen(read, "rb")

    def next(self):
        """The next result, in the order the work yields them."""
        if self.pid in (None, -1):
            return self._next_here()
        try:
            ok, value = pickle.load(self.pipe)
        except Exception:  # noqa: BLE001 - the child died before it sent a whole result: done here
            self.cancel()
            return self._next_here()
        except BaseException:  # interrupted while waiting: the child's work is not wanted
            self.cancel()
            raise
        self.taken += 1
        if not ok:
            self.cancel()
            raise value
        return value

    def result(self):
        """The one result of work started by :func:`start`."""
        value = self.next()
        self.cancel()
        return value

    def _next_here(self):
        if self.here is None:  # from the start, past what the child has already sent
            self.here = iter(self.steps())
            for _ in range(self.taken):
                next(self.here)
        self.taken += 1
        return next(self.here)

    def cancel(self) -> None:
        """End the child, if it still runs (its further results are not wanted)."""
        if self.pid not in (None, -1):
            try:
                os.kill(self.pid, 9)
            except ProcessLookupError:
                pass
            os.waitpid(self.pid, 0)
            self.pipe.close()
            self.pid = -1


def _send(fd: int, steps: Callable[[], Iterator]) -> None:
    """In the child: pickle (True, result) into ``fd`` for each result of ``steps()`` as it
    comes, or (False, exception) where it fails, and end the process."""
    status = 0
    try:
        with os.fdopen(fd, "wb") as pipe:
            try:
                for value in steps():
                    pickle.dump((True, value), pipe, protocol=pickle.HIGHEST_PROTOCOL)
                    pipe.flush()
            except BaseException as exc:  # noqa: BLE001 - sent to the parent, raised there
                pickle.dump((False, exc), pipe, protocol=pickle.HIGHEST_PROTOCOL)
    except BaseException:  # noqa: BLE001 - nothing may escape into the parent's code
        status = 1
    finally:
        os._exit(status)


def _once(work: Callable[[], B]) -> Iterator[B]:
    yield work()


def start(work: Callable[[], B]) -> Pending:
    """Start ``work()`` in a forked child where :func:`available` (else it runs at
    :meth:`Pending.result`), so that this process can go on meanwhile."""
    return Pending(lambda: _once(work))


def steps(work: Callable[[], Iterator], fork: bool = True) -> Pending:
    """Start the generator ``work()`` in a forked child where :func:`available` and ``fork``
    (else it runs here, a step at each :meth:`Pending.next`): each result it yields is sent as
    soon as it is computed, so this process can use the first while the child computes the
    next. Call :meth:`Pending.cancel` when done (or on an error) to end the child."""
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
