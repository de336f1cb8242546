"""Progress reporting for long steps: a callback the library calls, the CLI prints.

Library code takes ``progress: Progress | None`` and calls ``progress(step, done, total)``; it
never prints. :func:`stderr_progress` is the command line's reporter.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Optional

Progress = Callable[[str, int, int], None]


def report(progress: Optional[Progress], step: str, done: int = 1, total: int = 1) -> None:
    """Call ``progress`` if there is one."""
    if progress is not None:
        progress(step, done, total)


def stderr_progress(stream=sys.stderr) -> Progress:
    """A reporter that draws one updating line per step on ``stream``."""
    start = time.perf_counter()
    state = {"step": None}

    def _progress(step: str, done: int, total: int) -> None:
        elapsed = time.perf_counter() - start
        if state["step"] not in (None, step):
            stream.write("\n")
        state["step"] = step
        width = 24
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "." * (width - filled)
        stream.write(f"\r[{elapsed:6.1f}s] {step:<34} [{bar}] {done}/{total}")
        if done >= total:
            stream.write("\n")
            state["step"] = None
        stream.flush()

    return _progress
