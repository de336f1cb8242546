"""fab/job.json (``egg.fab/1``): what ``egg fab`` wrote and how a technician uses it; read by
``egg machine`` for the segments to cut (docs/fab.md describes every field).

Lengths in millimetres (``_mm`` in the names), angles in degrees (``_deg``), times in minutes
(``_min``), volumes in litres, masses in kg. Every file named in it is relative to the job's
folder, and a reader refuses a path that leaves that folder.

Writing: ``egg fab`` builds a :class:`FabDocument` (frozen dataclasses for the top level, the
settings, the panels and sticker sheets with their segments, and the supports; the placements,
the nesting and lamella statistics and the summary stay plain dicts, documented in docs/fab.md)
and writes it with :func:`write`. Reading: :func:`read` gives a :class:`FabJob` with the segments
``egg machine`` needs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..files import write_json
from .audit import Audit
from .document import TOOLKIT, FileRef, load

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


# -- the writer's document ---------------------------------------------------------------------

@dataclass(frozen=True)
class Settings:
    """What the job was planned with: the panel preset ``material`` (its machines process id
    ``process``), ``panel_mm`` (length along the grain, width across), ``bed_mm`` (width, depth
    = feed), kerf, spacing between parts, overlap band between segments, end allowance, tab
    (bridge) width and pitch, the cutting options, the hole diameter and the hardware preset."""

    material: str
    process: str
    panel_mm: tuple
    bed_mm: tuple
    kerf_mm: float
    spacing_mm: float
    overlap_mm: float
    end_allowance_mm: float
    tab_mm: float
    tab_pitch_mm: float
    common_line: bool
    cross_grain: bool
    allow_cross_grain: bool
    hole_mm: float
    hardware: str
    stock_explicit: bool = False


@dataclass(frozen=True)
class Segment:
    """One pass-through segment of a panel or sticker sheet (mm, panel frame unless ``_bed``).

    ``feed_offset_mm``: how far the panel has been pushed in total; ``push_mm``: how far to push
    it before this segment; ``window_mm`` (x0, y0, x1, y1) the bed window on the panel; ``zone_mm``
    the polygon this segment cuts (None if not a single polygon); ``vector``/``dxf``/``svg`` its
    files; ``align_marks_mm`` the marks of the previous segment to align, ``engrave_marks_mm``
    the marks it engraves for the next, ``align_marks_bed_mm`` where they must lie on the bed;
    ``path_length_mm`` and ``paths`` per layer; ``laser_time_min`` the planner model's time
    (machines.timing.estimate_seconds, the same model as ``egg machine simulate``)."""

    index: int
    feed_offset_mm: float
    push_mm: float
    window_mm: tuple
    zone_mm: list | None
    vector: str
    dxf: str
    svg: str
    align_marks_mm: list
    engrave_marks_mm: list
    align_marks_bed_mm: list
    path_length_mm: dict
    paths: dict
    laser_time_min: float
    push_direction_bed: tuple = (0.0, -1.0)


@dataclass(frozen=True)
class Panel:
    """A board fed through the laser (ripped from stock panel ``stock_panel`` at
    ``stock_offset_x_mm``): ``size_mm`` (width across the grain, length along it), the grain
    along panel y, its drawings, segments, strips (dicts: index, center_mm, parts), the part keys,
    the used length and the bridges (``tabs``: count, width_mm, note)."""

    index: int
    dxf: str
    svg: str
    png: str
    segments: tuple
    stock_panel: int
    stock_offset_x_mm: float
    size_mm: tuple
    thickness_mm: float
    material: str
    strips: list
    parts: list
    used_length_mm: float
    tabs: dict
    grain: str = "y"
    grain_vector: tuple = (0.0, 1.0)


@dataclass(frozen=True)
class StickerSheet:
    """A PTFE foil sheet (``size_mm`` width x length, trimmed to the bed), its segments and its
    stickers (dicts: the placement fields plus notch, connection, member, face, angle_deg)."""

    index: int
    dxf: str
    svg: str
    png: str
    segments: tuple
    size_mm: tuple
    foil: str
    stickers: list


@dataclass(frozen=True)
class SupportBlock:
    """A concrete support at ``connection``: ``point_mm`` on the design surface and the unit
    ``normal`` (design frame, z up); the wedge angles; ``footprint_mm``, the footprint corners
    and the block height at each corner above ``ground_z_mm``; volume and mass; its files; and
    ``placement``: where and how it stands on site (dict: centre_xy_mm, ground_z_mm,
    top_point_mm, azimuth_deg of the downhill direction, corner 0 position, footprint edges
    along design x and y), with ``warnings`` (tall or unprintable moulds)."""

    index: int
    connection: int
    point_mm: list
    normal: list
    tilt_deg: float
    wedge_angles_deg: dict
    footprint_mm: list
    corners_xy_mm: list
    corner_heights_mm: list
    ground_z_mm: float
    volume_l: float
    mass_kg: float
    block_stl: str
    mould_stl: str
    anchor_stl: str
    formwork_dxf: str
    placement: dict = field(default_factory=dict)
    warnings: tuple = ()


@dataclass(frozen=True)
class FabDocument:
    """The whole ``egg.fab/1`` document as ``egg fab`` writes it (see the module docstring)."""

    design: FileRef
    settings: Settings
    frames: dict
    notes: tuple
    nesting: dict
    lamellas: dict
    panels: tuple
    placements: list
    sticker_sheets: tuple
    supports: tuple
    stickers: int
    notches: int
    summary: dict
    bom: str = "bom.csv"
    plan: str = "plan.html"
    toolkit: str = TOOLKIT

    def to_dict(self) -> dict:
        """The JSON document (tuples become lists)."""
        from .. import __version__

        doc = {"schema": SCHEMA, "version": __version__, "toolkit": self.toolkit, "units": "mm",
               "design": self.design.to_dict()}
        for name in ("settings", "frames", "notes", "nesting", "lamellas", "panels", "placements",
                     "sticker_sheets", "supports", "stickers", "notches", "bom", "summary", "plan"):
            value = getattr(self, name)
            doc[name] = asdict(value) if name == "settings" else _plain(value)
        return _lists(doc)


def _plain(value):
    if hasattr(value, "__dataclass_fields__"):
        return asdict(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _lists(value):
    """Tuples to lists all the way down (what json gives back)."""
    if isinstance(value, dict):
        return {k: _lists(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_lists(v) for v in value]
    return value


def write(path: str | Path, doc: FabDocument) -> Path:
    """Write ``doc`` atomically to ``path`` (job.json)."""
    return write_json(path, doc.to_dict())


# -- the reader ----------------------------------------------------------------------------------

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
