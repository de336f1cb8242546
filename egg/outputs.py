"""Where commands write: output folders they own, single output files, and names that are safe.

The rules (docs/formats.md, "Output folders"):

- A command writes only the files it owns. :class:`OutputFolder` records them in a manifest
  (``.egg-manifest.json``) in the folder; a re-run replaces exactly those files and removes the
  ones it owned before and no longer writes. A folder holding anything else is refused with a
  one-line error, or, with ``force``, written beside it: an unowned file is never replaced or
  deleted. The inputs are never among the files replaced.
- Files get the usual ``0666 & ~umask``, folders ``0777 & ~umask``.
- :func:`write_output` writes one file atomically, but writes *into* a special file (``/dev/null``,
  a FIFO, a terminal) and to standard output for ``-``: those are never renamed over.
- :func:`safe_name` maps any name taken from a document to a plain file-name component, and
  :meth:`OutputFolder.path` refuses relative paths that would leave the folder.
"""

from __future__ import annotations

import json
import os
import re
import stat
import sys
from pathlib import Path

from .errors import EggFileError
from .files import json_text, write_atomic

MANIFEST = ".egg-manifest.json"
MANIFEST_SCHEMA = "egg.manifest/1"
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
#: longest file-name component made from a document's name
NAME_MAX = 96


def safe_name(text, fallback: str = "unnamed") -> str:
    """A file-name component made from ``text`` (a name from a document): runs of anything but
    letters, digits, ``. _ + -`` become ``_``; leading dots and separators go, so the result is
    never ``..``, a hidden file or a path."""
    name = _UNSAFE.sub("_", str(text)).strip("._-")[:NAME_MAX].rstrip("._-")
    return name or fallback


def is_special(path: Path) -> bool:
    """True for a path that must be written into, never renamed over: ``-``, a character or block
    device (``/dev/null``, a terminal), a FIFO or a socket."""
    if str(path) == "-":
        return True
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) or stat.S_ISBLK(mode) or stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


def write_output(path: str | os.PathLike, data: bytes | str, schema: str | None = None, force: bool = False) -> Path:
    """Write one output file: atomically for a regular file, into it for a special file.

    ``schema``: the file is an ``egg`` JSON document of that schema; an existing file that is not
    one (a user's own file) is refused unless ``force``. A folder is refused.
    """
    path = Path(path)
    if str(path) == "-":
        out = sys.stdout.buffer if isinstance(data, bytes) else sys.stdout
        out.write(data)
        out.flush()
        return path
    if is_special(path):
        with open(path, "wb" if isinstance(data, bytes) else "w") as handle:
            handle.write(data)
        return path
    check_output(path, schema, force)
    return write_atomic(path, data)


def check_output(path: str | os.PathLike, schema: str | None = None, force: bool = False) -> None:
    """Refuse an output file that cannot be written, before the work that makes it: a folder, an
    existing file that is not a ``schema`` document (a user's file; unless ``force``), or a place
    this process cannot create files in. ``-`` and special files are fine: they are written into."""
    path = Path(path)
    if is_special(path):
        return
    if path.is_dir():
        raise EggFileError(f"{path}: is a folder; give a file name for the output, e.g. {path / 'out.json'}")
    if path.exists() and schema is not None and not force and _schema_of(path) != schema:
        raise EggFileError(f"{path}: exists and is not an {schema} document, so it is not this command's to replace; "
                           "choose another output name or pass --force")
    _check_writable(path.parent if str(path.parent) else Path("."))


def write_output_json(path: str | os.PathLike, document: dict, force: bool = False) -> Path:
    """:func:`write_output` of a JSON document (its ``schema`` guards an existing file)."""
    return write_output(path, json_text(document) + "\n", schema=document.get("schema"), force=force)


def _schema_of(path: Path) -> str | None:
    try:
        with open(path, "rb") as handle:
            doc = json.loads(handle.read(64 << 20))
    except (OSError, ValueError):
        return None
    return doc.get("schema") if isinstance(doc, dict) else None


def _check_writable(folder: Path) -> None:
    """Refuse early (before a long job) a folder this process cannot create files in."""
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise EggFileError(f"{probe}: is not a folder, so nothing can be written under it; choose another output path")
    try:
        fd = os.open(probe / f".egg-write-test-{os.getpid()}", os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except OSError as exc:
        raise EggFileError(f"{probe}: cannot write there ({exc.strerror}); choose a writable output folder") from None
    os.close(fd)
    os.unlink(probe / f".egg-write-test-{os.getpid()}")


class OutputFolder:
    """A folder a command owns (see the module docstring). Use as a context manager::

        with OutputFolder("fab", command="egg fab", inputs=[design_path], force=False) as out:
            out.write("job.json", text)            # or out.path("panels/p0.dxf") for a writer of its own

    On leaving the block the manifest is written. After a successful run the files owned before
    and not written this time are removed; after an error nothing is removed and the manifest
    keeps every file either run wrote (a folder made for a run that failed before writing
    anything is removed again).
    """

    def __init__(self, path: str | os.PathLike, command: str, inputs=(), force: bool = False):
        self.root = Path(path)
        self.command = command
        self.force = force
        self.inputs = {Path(p).resolve() for p in inputs if p and str(p) != "-" and Path(p).exists()}
        self.written: set[str] = set()
        self.delegated: set[str] = set()
        self.owned_before: set[str] = set()
        self.delegated_before: set[str] = set()
        self.foreign: set[str] = set()
        self._open()

    # -- opening: the checks ---------------------------------------------------------------

    def _open(self) -> None:
        root = self.root
        if root.exists() and not root.is_dir():
            raise EggFileError(f"{root}: is a file, not a folder; give a new or empty folder as the output")
        if root.is_dir():
            manifest = self._read_manifest()
            if manifest is not None and manifest.get("command") != self.command and not self.force:
                raise EggFileError(f"{root}: was written by `{manifest.get('command')}`; give `{self.command}` a folder "
                                   "of its own, or pass --force to write beside those files")
            mine = bool(manifest) and manifest.get("command") == self.command
            self.owned_before = set(manifest.get("files", [])) if mine else set()
            self.delegated_before = set(manifest.get("folders", [])) if mine else set()
            present = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file() or p.is_symlink()}
            present.discard(MANIFEST)
            self.foreign = {f for f in present - self.owned_before
                            if not any(f.startswith(d + "/") for d in self.delegated_before)}
            if self.foreign and not self.force:
                example = sorted(self.foreign)[0]
                raise EggFileError(f"{root}: holds {len(self.foreign)} file(s) this command did not write (e.g. {example}); "
                                   "choose a new or empty output folder, or pass --force to write beside them")
            for rel in self.owned_before:
                if (root / rel).resolve() in self.inputs:
                    raise EggFileError(f"{root / rel}: is an input of this command and a file it would replace; "
                                       "choose another output folder")
        _check_writable(root)
        self.created = not root.exists()
        root.mkdir(parents=True, exist_ok=True)

    def _read_manifest(self) -> dict | None:
        file = self.root / MANIFEST
        if not file.is_file():
            return None
        try:
            doc = json.loads(file.read_text())
        except (OSError, ValueError):
            return None
        return doc if isinstance(doc, dict) and doc.get("schema") == MANIFEST_SCHEMA else None

    # -- writing ---------------------------------------------------------------------------

    def path(self, relative: str | os.PathLike) -> Path:
        """The path of ``relative`` inside the folder, registered as owned (its parent folders
        are made). Refused: absolute paths, ``..``, hidden components, and files that are not
        this command's (an input, or a user's file when writing beside them)."""
        key = _plain_relative(relative)
        target = self.root / key
        if key in self.foreign or target.resolve() in self.inputs:
            raise EggFileError(f"{target}: exists and is not this command's file to replace; choose another output folder")
        target.parent.mkdir(parents=True, exist_ok=True)
        self.written.add(key)
        return target

    def delegate(self, relative: str | os.PathLike) -> Path:
        """A sub-folder handed to another command (e.g. ``egg demo`` runs ``egg simulate`` into
        ``sim/``), which keeps its own manifest there: its files are not foreign to this folder on
        a re-run, and this folder never removes them."""
        key = _plain_relative(relative)
        if any(f.startswith(key + "/") for f in self.foreign):
            raise EggFileError(f"{self.root / key}: holds files this command did not write; choose another output folder")
        self.delegated.add(key)
        return self.root / key

    def write(self, relative: str | os.PathLike, data: bytes | str) -> Path:
        """Write ``data`` atomically to ``relative`` inside the folder."""
        return write_atomic(self.path(relative), data)

    def write_json(self, relative: str | os.PathLike, document) -> Path:
        return self.write(relative, json.dumps(document, indent=2) + "\n")

    # -- closing ---------------------------------------------------------------------------

    def close(self, ok: bool = True) -> None:
        """Write the manifest; after a successful run remove the files owned before and not
        written again (only regular files listed in the old manifest, never anything else)."""
        if not ok and self.created and not self.written:
            self.root.rmdir()  # made for a run that failed before writing: leave no empty folder behind
            return
        files = self.written if ok else self.written | self.owned_before
        folders = self.delegated if ok else self.delegated | self.delegated_before
        if ok:
            for rel in sorted(self.owned_before - self.written):
                stale = self.root / rel
                if stale.is_file() and not stale.is_symlink() and stale.resolve() not in self.inputs:
                    stale.unlink()
                    _remove_empty_parents(stale.parent, self.root)
        write_atomic(self.root / MANIFEST, json.dumps(
            {"schema": MANIFEST_SCHEMA, "command": self.command, "files": sorted(files), "folders": sorted(folders)},
            indent=2) + "\n")

    def __enter__(self) -> "OutputFolder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(ok=exc_type is None)


def _plain_relative(relative: str | os.PathLike) -> str:
    """``relative`` as a POSIX path inside a folder; absolute paths, ``..`` and hidden parts are refused."""
    rel = Path(relative)
    if rel.is_absolute() or not rel.parts or any(p in ("", ".", "..") or p.startswith(".") for p in rel.parts):
        raise EggFileError(f"{relative}: not a plain relative file name inside the output folder; "
                           "this is a bug in the name given, use egg.outputs.safe_name")
    return rel.as_posix()


def _remove_empty_parents(folder: Path, root: Path) -> None:
    while folder != root and folder.is_relative_to(root):
        try:
            folder.rmdir()  # only succeeds when empty
        except OSError:
            return
        folder = folder.parent
