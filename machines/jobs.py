"""What a machine command is given: fab/job.json (``egg.fab/1``), one segment vector job
(``egg.vectorjob/1``) or a G-code file, and which segments of it to run.

Both documents are read through their contracts (:mod:`egg.contracts.fabjob`,
:mod:`egg.contracts.vectorjob`); this module only picks segments and names them. A segment's key
(``panel-0-segment-01``, ``sheet-1-segment-00``) becomes part of file names, so it is made safe
with :func:`egg.outputs.safe_name`: a name in a document never becomes a path.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from egg.contracts import fabjob, vectorjob
from egg.contracts.fabjob import SegmentRef
from egg.contracts.vectorjob import VectorJob
from egg.errors import EggFileError, EggValueError
from egg.outputs import safe_name

#: file name endings read as G-code
GCODE_SUFFIXES = (".gcode", ".nc", ".ngc", ".gc", ".txt")


@dataclass(frozen=True)
class SegmentJob:
    """One segment to run: ``key`` (a safe file-name stem), its vector job, and where it sits in
    the fab job (``segment`` is None for a vector job given directly)."""

    key: str
    job: VectorJob
    segment: SegmentRef | None = None


def is_gcode(path: str | Path) -> bool:
    """True if ``path`` names a G-code file (by its ending)."""
    return Path(path).suffix.lower() in GCODE_SUFFIXES


def segment_label(seg: SegmentRef) -> str:
    """How ``--segment`` names ``seg``: ``P:S`` for a panel, ``sheet-K:S`` for a sticker sheet."""
    return f"{'sheet-' if seg.sheet == 'sheet' else ''}{seg.panel}:{seg.index}"


def select_segments(segments, spec: str | None) -> list[SegmentRef]:
    """Pick segments by ``spec``: None = all, ``"3"`` = the 4th overall, ``"P:S"`` = panel P segment S,
    ``"sheet-K:S"`` = sticker sheet K segment S."""
    segments = list(segments)
    if spec is None:
        return segments
    spec = str(spec)
    if ":" in spec:
        chosen = [s for s in segments if segment_label(s) == spec]
    else:
        try:
            chosen = [segments[int(spec)]] if int(spec) >= 0 else []
        except (ValueError, IndexError):
            chosen = []
    if not chosen:
        known = ", ".join(segment_label(s) for s in segments)
        raise EggValueError(f"no segment {spec!r}; give a number 0..{len(segments) - 1} or PANEL:INDEX (known: {known})")
    return chosen


def segment_jobs(path: str | Path, spec: str | None = None) -> list[SegmentJob]:
    """The segments to run for ``path`` (fab/job.json or a vector job), as selected by ``spec``."""
    path = Path(path)
    if not path.is_file():
        raise EggFileError(f"{path}: no such file; give fab/job.json, a vector job or a .gcode file")
    if fabjob.is_fab_job(path):
        segs = select_segments(fabjob.read(path).segments, spec)
        return [SegmentJob(safe_name(s.key), vectorjob.read(s.vector), s) for s in segs]
    if spec is not None:
        raise EggValueError(f"--segment applies to fab/job.json, not to {path.name}; pass the fab job or drop --segment")
    return [SegmentJob(safe_name(path.stem, "job"), vectorjob.read(path))]


def fab_folder_of(path: str | Path) -> Path | None:
    """The fab folder (the one holding an ``egg.fab/1`` job.json) that ``path`` is, or lies in."""
    path = Path(path).resolve()
    if fabjob.is_fab_job(path):
        return path.parent
    for folder in ([path] if path.is_dir() else []) + list(path.parents)[:3]:
        if fabjob.is_fab_job(folder / "job.json"):
            return folder
    return None


def machine_folder(path: str | Path) -> Path:
    """Where the machine stage keeps the G-code and journals made for ``path`` by default: a
    ``machine/`` folder beside the fab folder (``egg fab`` owns its folder and re-runs replace
    it), or beside a vector job that is not inside a fab folder."""
    fab = fab_folder_of(path)
    if fab is not None:
        return fab.parent / "machine"
    return Path(path).resolve().parent / "machine"
