"""Atomic file output: write to a temporary file in the same folder, then rename.

A reader never sees a half-written document, and a failed run leaves the old file in place.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_atomic(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual permissions
    try:
        with os.fdopen(fd, mode) as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(path: str | os.PathLike, document: Any) -> Path:
    """Write a JSON document atomically (2-space indent, trailing newline)."""
    return write_atomic(path, json.dumps(document, indent=2) + "\n")


def read_json(path: str | os.PathLike) -> Any:
    """Read a JSON document, turning a missing or malformed file into a one-line EggFileError."""
    from .errors import EggFileError

    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such file; check the path")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise EggFileError(f"{path}: not valid JSON ({exc}); regenerate the file") from None
