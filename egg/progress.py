"""Progress reporting for long steps: a callback the library calls, the CLI prints.

Library code takes ``progress: Progress | None`` and calls ``progress(step, done, total)``; it
never prints. :func:`stderr_progress` is the command line's reporter.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Optional

Progress = Callable[[str, int, int], None]

#: streams on which a progress line is still open (no newline yet)
_open_lines: set = set()


def report(progress: Optional[Progress], step: str, done: int = 1, total: int = 1) -> None:
    """Call ``progress`` if there is one."""
    if progress is not None:
        progress(step, done, total)


def is_terminal(stream) -> bool:
    """True when ``stream`` is an open terminal (bars and prompts), False for a file, a pipe or a
    closed stream (logs, CI)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def stderr_progress(stream=None) -> Progress:
    """The command line's reporter on ``stream`` (default: the current ``sys.stderr``).

    On a terminal it draws one updating bar per step; when the stream is not a terminal (a log
    file, a pipe, CI) it writes one line per finished step, with the time it ended at.
    """
    stream = sys.stderr if stream is None else stream
    start = time.perf_counter()
    bars = is_terminal(stream)
    state = {"step": None}

    def _bar(step: str, done: int, total: int) -> None:
        elapsed = time.perf_counter() - start
        if state["step"] not in (None, step):
            stream.write("\n")
        state["step"] = step
        width = 24
        filled = int(width * min(done, total) / max(total, 1))
        bar = "#" * filled + "." * (width - filled)
        stream.write(f"\r[{elapsed:6.1f}s] {step:<34} [{bar}] {done}/{total}")
        _open_lines.add(stream)
        if done >= total:
            stream.write("\n")
            _open_lines.discard(stream)
            state["step"] = None
        stream.flush()

    def _line(step: str, done: int, total: int) -> None:
        if done >= total:
            stream.write(f"[{time.perf_counter() - start:6.1f}s] {step}: done" + (f" ({total})" if total > 1 else "")
                         + "\n")
            stream.flush()

    return _bar if bars else _line


def end_lines() -> None:
    """End any open progress line, so that a message printed next starts on its own line."""
    for stream in list(_open_lines):
        stream.write("\n")
        stream.flush()
    _open_lines.clear()
