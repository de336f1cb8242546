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
    """Write a JSON document atomically (:func:`json_text`, trailing newline)."""
    return write_atomic(path, json_text(document) + "\n")


def json_text(document: Any, levels: int = 2) -> str:
    """A document as JSON text: the document and its fields indented by 2 as
    ``json.dumps(indent=2)`` writes them, down to ``levels`` deep (the items of the document's
    lists: a member, a connection), each of those and each list of numbers (or of lists of
    numbers, such as a point) on one line. The values are the same; the lines are written by
    json's C encoder, which ``indent`` turns off (the layout of 20 + 20 members on 50k
    vertices: 0.06 s instead of 0.25 s)."""
    return _json_text(document, "\n", levels)


_LEAF = json.JSONEncoder(separators=(", ", ": ")).encode
_SCALARS = {int, float, str, bool, type(None)}


def _flat(items) -> bool:
    """Whether ``items`` holds only scalars, or only lists of scalars."""
    kinds = {type(x) for x in items}
    if kinds <= _SCALARS:
        return True
    return kinds <= {list, tuple} and all({type(y) for y in x} <= _SCALARS for x in items)


def _json_text(value: Any, pad: str, levels: int) -> str:
    inner = pad + "  "
    if levels <= 0:
        return _LEAF(value)
    if isinstance(value, dict) and value:
        return "{" + ",".join(f"{inner}{_LEAF(_key(k))}: {_json_text(v, inner, levels - 1)}"
                              for k, v in value.items()) + pad + "}"
    if isinstance(value, (list, tuple)) and value and not _flat(value):
        return "[" + ",".join(inner + _json_text(v, inner, levels - 1) for v in value) + pad + "]"
    return _LEAF(value)


def _key(key) -> str:
    """An object key as json writes it (True -> "true", None -> "null", 1 -> "1")."""
    return key if isinstance(key, str) else _LEAF(key).strip('"')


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
