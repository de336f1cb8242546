"""fab/job.json (``egg.fab/1``): what ``egg fab`` wrote and how a technician uses it; read by
``egg machine`` for the segments to cut (docs/formats.md).

Lengths in millimetres. Every file named in it is relative to the job's folder, and a reader
refuses a path that leaves that folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .audit import Audit
from .document import FileRef, load

SCHEMA = "egg.fab/1"
FIX = "regenerate it with `egg fab`"


@dataclass(frozen=True)
class SegmentRef:
    """One pass-through segment: ``sheet`` is "panel" (lamella panels) or "sheet" (PTFE sticker
    sheets); ``panel`` the panel's index as text; ``vector`` its vector job, resolved inside the
    job's folder; ``feed_offset_mm``/``push_mm`` how far the panel is pushed (before this segment);
    ``window_mm`` (x0, y0, x1, y1) the bed window on the panel."""

    sheet: str
    panel: str
    index: int
    feed_offset_mm: float
    vector: Path
    window_mm: tuple
    push_mm: float | None = None

    @property
    def key(self) -> str:
        return f"{self.sheet}-{self.panel}-segment-{self.index:02d}"


@dataclass(frozen=True)
class FabJob:
    """A fab job as read back: ``folder`` holds its files, ``raw`` the whole document."""

    folder: Path
    design: FileRef
    segments: tuple[SegmentRef, ...]
    raw: dict


def inside(folder: Path, relative, name: str, a: Audit) -> Path:
    """``folder / relative`` if it stays inside ``folder`` (no absolute path, no ``..`` out)."""
    if not isinstance(relative, str) or not relative:
        a.add(f"{name} is {relative!r}, not a file name")
        return folder
    path = (folder / relative).resolve()
    if Path(relative).is_absolute() or not path.is_relative_to(folder.resolve()):
        a.add(f"{name} {relative!r} points outside the job's folder")
        return folder
    return path


def from_dict(doc: dict, folder: Path, where: str = "job.json") -> FabJob:
    """Check the segment listing of an ``egg.fab/1`` dict (every problem at once)."""
    a = Audit(where, FIX)
    segments = []
    for sheet, key in (("panel", "panels"), ("sheet", "sticker_sheets")):
        for p, panel in enumerate(a.listing(doc.get(key) or [], key)):
            panel = a.mapping(panel, f"{key}[{p}]")
            pid = str(panel.get("index", p))
            segs = a.listing(panel.get("segments", []), f"{key}[{p}].segments")
            for s, seg in enumerate(segs):
                seg = a.mapping(seg, f"{key}[{p}].segments[{s}]")
                name = f"{key}[{p}].segments[{s}]"
                vector = inside(folder, seg.get("vector"), f"{name}.vector", a)
                if vector != folder:
                    a.require(vector.is_file(), f"{name}.vector {seg.get('vector')!r} is missing")
                push = seg.get("push_mm")
                segments.append(SegmentRef(
                    sheet, pid, a.integer(seg.get("index", s), f"{name}.index"),
                    a.number(seg.get("feed_offset_mm", 0.0), f"{name}.feed_offset_mm"), vector,
                    tuple(seg.get("window_mm", (0, 0, 0, 0))),
                    None if push is None else a.number(push, f"{name}.push_mm")))
    a.require(bool(segments), "lists no segments")
    a.raise_if_any()
    segments.sort(key=lambda s: (s.sheet != "panel", int(s.panel) if s.panel.isdigit() else 0, s.index))
    return FabJob(folder, FileRef.from_dict(doc.get("design", {}), "design", a), tuple(segments), doc)


def read(path: str | Path) -> FabJob:
    """Read fab/job.json and check its segments' files."""
    doc, _ = load(path, SCHEMA, FIX)
    return from_dict(doc, Path(path).parent, str(path))


def is_fab_job(path: str | Path) -> bool:
    """True if ``path`` is a readable JSON file of schema ``egg.fab/1``."""
    import json

    try:
        return json.loads(Path(path).read_text()).get("schema") == SCHEMA
    except (OSError, ValueError, AttributeError):
        return False
