"""Pass-through segments: cut a board longer than the bed in windows along the feed (mm).

The board (x across, y along the grain = feed) is pushed through the laser's flap along the bed
depth (SCF 2020, Sec. 6: "after cutting one segment, the plywood panel was pushed forward and
adjusted"). Segment k sees the board window ``y in [f_k, f_k + depth]`` (``f_k`` = feed offset)
and cuts its *zone*: per strip column j the band ``b_{k,j} <= y <= b_{k+1,j}``. Boundaries
``b`` are chosen per column, so they never cross a hole, slot or label of that column (a
staircase over the columns; the steps run in the gaps between strips where nothing is cut).
Every small feature lies wholly in one zone; outlines are clipped with shapely at the zone
boundaries, so each piece of every path is cut in exactly one segment with no gap and no
double cut. Next feed offset: ``f_{k+1} = min_j b_{k+1,j} - overlap``: the band of width
``overlap`` below the lowest next boundary is seen by both windows, and segment k engraves two
registration crosses there that the operator (or a camera) aligns in segment k+1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, MultiLineString, box
from shapely.ops import unary_union

from egg.errors import EggValueError

from .geometry import EPS_MM, Feature, path_length
from .labels import cross_mark

LAYER_ORDER = ("ENGRAVE", "MARKS", "HOLES", "CUT")
#: distance (mm) a boundary keeps from a part lying across the feed (fits a kerf-wide gap)
SOLID_MARGIN = 0.05
PROCESS = {"ENGRAVE": "engrave", "MARKS": "mark", "HOLES": "cut", "CUT": "cut"}


@dataclass(frozen=True)
class SegmentOptions:
    """``bed_width`` x ``bed_depth`` window; ``overlap`` band; clearances (all mm)."""

    bed_width: float = 1000.0
    bed_depth: float = 500.0
    overlap: float = 20.0
    clearance: float = 1.5
    edge_margin: float = 2.0
    mark_size: float = 8.0
    mark_inset: float = 7.5


@dataclass
class Segment:
    index: int
    feed_offset: float
    window: tuple[float, float, float, float]
    zone: object                                      # shapely polygon (board frame)
    paths: dict[str, list[np.ndarray]] = field(default_factory=dict)
    meta: dict[str, list[dict]] = field(default_factory=dict)
    align_marks: list[tuple[float, float]] = field(default_factory=list)   # board frame, from k-1
    engrave_marks: list[tuple[float, float]] = field(default_factory=list)  # board frame, for k+1

    def add(self, layer: str, pts: np.ndarray, meta: dict) -> None:
        self.paths.setdefault(layer, []).append(np.asarray(pts, float))
        self.meta.setdefault(layer, []).append(meta)

    def length(self, layer: str) -> float:
        return sum(path_length(p) for p in self.paths.get(layer, []))


def add_tabs(outline: np.ndarray, tab: float, pitch: float) -> list[np.ndarray]:
    """Open polylines of a cut path with ``tab``-wide bridges on its long edges.

    Every edge at least half as long as the longest gets ``max(1, round(L / pitch))`` bridges
    evenly spaced; ``tab <= 0`` keeps the path whole. A closed ``outline`` repeats its first point.
    """
    outline = np.asarray(outline, float)
    keep = np.concatenate([[True], np.hypot(*np.diff(outline, axis=0).T) > EPS_MM])
    outline = outline[keep]  # drop repeated points (zero-length edges)
    if len(outline) < 2:
        return []
    if tab <= 0:
        return [outline]
    gaps = []  # (edge index, t0, t1) in edge arc length
    edges = list(zip(outline[:-1], outline[1:]))
    lengths = [float(np.hypot(*(b - a))) for a, b in edges]
    longest = max(lengths)
    for i, L in enumerate(lengths):
        if L >= 0.5 * longest and L > 4 * tab:
            n = max(1, int(round(L / pitch)))
            for k in range(n):
                mid = (k + 0.5) * L / n
                gaps.append((i, mid - tab / 2, mid + tab / 2))
    # walk the outline, breaking it at the gaps
    pieces, current = [], [outline[0]]
    for i, (a, b) in enumerate(edges):
        d = (b - a) / lengths[i]
        for (_, t0, t1) in sorted(g for g in gaps if g[0] == i):
            current.append(a + d * t0)
            pieces.append(np.array(current))
            current = [a + d * t1]
        current.append(b)
    pieces.append(np.array(current))
    closed = np.allclose(outline[0], outline[-1])
    if closed and len(pieces) > 1:  # the last piece continues into the first
        pieces[0] = np.vstack([pieces[-1][:-1], pieces[0]])
        pieces.pop()
    return [p for p in pieces if path_length(p) > EPS_MM]


def _columns(board_width: float, strips: list[tuple[float, float]], split: float = 0.5) -> list[tuple[float, float]]:
    """x ranges of the strip columns, split at ``split`` of each gap, covering the board.

    Common-line cutting runs the shared cut in the middle of the gap, so the columns are then
    split at a quarter of the gap: a zone boundary never runs along a cut.
    """
    strips = sorted(strips)
    if not strips:
        return [(0.0, board_width)]
    cuts = [0.0] + [strips[i][1] + split * (strips[i + 1][0] - strips[i][1]) for i in range(len(strips) - 1)] + [board_width]
    return list(zip(cuts[:-1], cuts[1:]))


def _forbidden(features: list[Feature], columns, clearance: float) -> list[list[tuple[float, float]]]:
    out = [[] for _ in columns]
    for f in features:
        x0, y0, x1, y1 = f.shape.bounds()
        if f.layer == "CUT":
            for j, (c0, c1) in enumerate(columns):
                if x1 > c0 and x0 < c1:
                    if f.meta.get("solid"):  # parts across the feed: boundaries only in the gaps
                        out[j].append((y0 - SOLID_MARGIN, y1 + SOLID_MARGIN))
                    else:  # never run a boundary along a cut edge across the feed: block its y
                        pts = f.shape.polyline()
                        for a, b in zip(pts[:-1], pts[1:]):
                            if abs(b[1] - a[1]) < 1e-6 and max(a[0], b[0]) > c0 and min(a[0], b[0]) < c1:
                                out[j].append((a[1] - clearance, a[1] + clearance))
                        out[j] += [(y0 - clearance, y0 + clearance), (y1 - clearance, y1 + clearance)]
            continue
        for j, (c0, c1) in enumerate(columns):
            if x1 > c0 and x0 < c1:
                out[j].append((y0 - clearance, y1 + clearance))
    return [sorted(iv) for iv in out]


def _best_boundary(lo: float, hi: float, blocked: list[tuple[float, float]]) -> float | None:
    """The largest y in (lo, hi] outside every open interval of ``blocked``."""
    y = hi
    for b0, b1 in sorted(blocked, key=lambda iv: -iv[1]):
        if b0 < y < b1:
            y = b0
    while any(b0 < y < b1 for b0, b1 in blocked):  # intervals nested out of order
        y = min(b0 for b0, b1 in blocked if b0 < y < b1)
    return y if y > lo else None


def plan_segments(board_width: float, board_length: float, features: list[Feature],
                  strips: list[tuple[float, float]], opts: SegmentOptions, tab: float = 1.0,
                  tab_pitch: float = 300.0, column_split: float = 0.5) -> list[Segment]:
    """Split a board's features into pass-through segments (see the module docstring).

    ``features`` are in the board frame; ``strips`` are the x ranges of the strips (columns);
    CUT features are closed outlines that get ``tab``-wide bridges every ``tab_pitch`` mm.
    """
    if board_width > opts.bed_width + EPS_MM:
        raise EggValueError(f"the board is {board_width:.1f} mm wide but the bed only {opts.bed_width:.1f} mm; rip the panel narrower")
    if opts.overlap < opts.mark_size + 2 or opts.overlap >= opts.bed_depth / 2:
        raise EggValueError(f"overlap {opts.overlap:.1f} mm must be at least {opts.mark_size + 2:.1f} mm (the marks) and under half the bed depth; change --overlap")
    columns = _columns(board_width, strips, column_split)
    blocked = _forbidden(features, columns, opts.clearance)
    bounds = [[-10.0] * len(columns)]
    offsets = [0.0]
    content_top = max((f.shape.bounds()[3] for f in features), default=0.0) + opts.clearance
    while True:
        f = offsets[-1]
        top = f + opts.bed_depth - opts.edge_margin
        if top >= content_top:
            bounds.append([board_length + 10.0] * len(columns))
            break
        nxt = []
        for j in range(len(columns)):
            y = _best_boundary(max(bounds[-1][j], f + opts.overlap), top, blocked[j])
            if y is None:
                raise EggValueError(
                    f"no segment boundary between {f + opts.overlap:.0f} and {top:.0f} mm avoids the holes of strip {j}; "
                    "use a deeper bed or a smaller --overlap")
            nxt.append(y)
        bounds.append(nxt)
        # feed offsets on a 1 um grid: bed coordinates rounded in the job files then add up exactly
        f_next = math.floor((min(nxt) - opts.overlap) * 1000.0) / 1000.0
        if f_next <= f + EPS_MM:
            raise EggValueError("the pass-through feed does not advance; use a smaller --overlap or a deeper bed")
        offsets.append(f_next)
    segments = []
    for k, f in enumerate(offsets):
        zone = unary_union([box(c0, bounds[k][j], c1, bounds[k + 1][j]) for j, (c0, c1) in enumerate(columns)])
        segments.append(Segment(k, f, (0.0, f, opts.bed_width, f + opts.bed_depth), zone))
    _assign(segments, features, tab, tab_pitch)
    for k in range(len(segments) - 1):
        y = offsets[k + 1] + opts.overlap / 2
        for x in (opts.mark_inset, board_width - opts.mark_inset):
            for stroke in cross_mark(x, y, opts.mark_size):
                segments[k].add("MARKS", stroke.polyline(), {"kind": "registration", "for_segment": k + 1})
            segments[k].engrave_marks.append((x, y))
            segments[k + 1].align_marks.append((x, y))
    for s in segments:
        _check_window(s, opts)
    return segments


def _assign(segments: list[Segment], features: list[Feature], tab: float, tab_pitch: float) -> None:
    for f in features:
        if f.layer == "CUT":
            for piece in add_tabs(f.shape.polyline(), tab, tab_pitch):
                line = LineString(piece)
                total = 0.0
                for s in segments:
                    part = line.intersection(s.zone)
                    for g in getattr(part, "geoms", [part]):
                        if isinstance(g, LineString) and g.length > EPS_MM:
                            s.add("CUT", np.asarray(g.coords), dict(f.meta))
                            total += g.length
                        elif isinstance(g, MultiLineString):  # pragma: no cover
                            for gg in g.geoms:
                                s.add("CUT", np.asarray(gg.coords), dict(f.meta))
                                total += gg.length
                if abs(total - line.length) > 1e-6 * max(1.0, line.length):
                    raise EggValueError(f"internal: clipping lost {line.length - total:.4f} mm of an outline")  # pragma: no cover
            continue
        pts = f.shape.polyline()
        geom = LineString(pts)
        home = [s for s in segments if s.zone.buffer(EPS_MM).contains(geom)]
        if len(home) != 1:
            raise EggValueError(f"internal: a {f.layer} path lies in {len(home)} segment zones")  # pragma: no cover
        home[0].add(f.layer, pts, dict(f.meta))


def _check_window(s: Segment, opts: SegmentOptions) -> None:
    for layer, paths in s.paths.items():
        for p in paths:
            lo, hi = p.min(0), p.max(0)
            if lo[0] < -EPS_MM or hi[0] > opts.bed_width + EPS_MM or lo[1] < s.feed_offset - EPS_MM or hi[1] > s.feed_offset + opts.bed_depth + EPS_MM:
                raise EggValueError(f"a {layer} path of segment {s.index} leaves the bed window; use a smaller --overlap or a deeper --bed")


def to_bed(s: Segment) -> dict[str, list[np.ndarray]]:
    """The segment's paths in the machine bed frame (origin front-left, y = feed direction)."""
    return {layer: [p - np.array([0.0, s.feed_offset]) for p in paths] for layer, paths in s.paths.items()}
