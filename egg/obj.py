"""A fast reader for the plain Wavefront OBJ files scanners and modellers write.

The common case, one block of ``v x y z`` lines and one block of ``f a b c`` lines (1-based
vertex ids, no texture or normal ids), is parsed by numpy in a few passes over the bytes, with
no Python work per line. Anything else (``vt``/``vn``, ``a/b/c`` ids, polygons, negative ids,
groups, interleaved blocks, vertex colours) returns None so the caller falls back to trimesh,
which reads it into the same arrays.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

#: lines allowed outside the two blocks (besides blank ones)
_OTHER_LINE = re.compile(rb"^[ \t]*(?:#|s[ \t]|s$|o[ \t]|mtllib[ \t]|usemtl[ \t])", re.M)


def read_plain(raw: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """``(vertices (n, 3) float64, faces (m, 3) int64, 0-based)`` of a plain OBJ file's bytes,
    in the file's own units, or None when the file is not plain (see the module docstring)."""
    blocks = []
    for key in (b"v", b"f"):
        block = _block(raw, key)
        if block is None:
            return None
        blocks.append(block)
    (v0, v1), (f0, f1) = blocks
    rest = raw[:min(v0, f0)] + b"\n" + raw[min(v1, f1):max(v0, f0)] + b"\n" + raw[max(v1, f1):]
    if not _only_other_lines(rest):
        return None
    vertices = _numbers(raw[v0:v1], b"v", np.float64)
    faces = _numbers(raw[f0:f1], b"f", np.int64)
    if vertices is None or faces is None or faces.min() < 1:
        return None
    return vertices, faces - 1


def _block(raw: bytes, key: bytes) -> tuple[int, int] | None:
    """Byte range ``[start, end)`` from the first to the end of the last line starting with
    ``key`` and a blank, or None when there is none."""
    head = key + b" "
    start = 0 if raw.startswith(head) else raw.find(b"\n" + head) + 1
    if start == 0 and not raw.startswith(head):
        return None
    last = raw.rfind(b"\n" + head) + 1
    last = max(last, start)
    end = raw.find(b"\n", last)
    return start, len(raw) if end < 0 else end


def _numbers(block: bytes, key: bytes, dtype) -> np.ndarray | None:
    """The block's lines ``key a b c`` as an ``(lines, 3)`` array, or None unless every line of
    the block is exactly that."""
    lines = block.count(b"\n") + 1 - block.endswith(b"\n")
    if block.count(key) != lines or (dtype is np.int64 and b"/" in block):
        return None
    with warnings.catch_warnings():  # numpy warns where text it cannot read begins: that is a None
        warnings.simplefilter("ignore", DeprecationWarning)
        values = np.fromstring(block.replace(key, b" "), dtype=dtype, sep=" ")
    if values.size != 3 * lines:
        return None
    return values.reshape(lines, 3)


def _only_other_lines(rest: bytes) -> bool:
    """True when every non-blank line of ``rest`` is a comment, ``s``, ``mtllib``, ``usemtl`` or
    the single ``o`` line of a one-object file."""
    lines = [line for line in rest.splitlines() if line.strip()]
    others = _OTHER_LINE.findall(rest)
    return len(others) == len(lines) and sum(line.lstrip().startswith(b"o") for line in lines) <= 1
