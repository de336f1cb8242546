"""Grain-aligned nesting: rip boards into strips along the grain, fill strips by 1D cutting stock.

The strip method for long thin parts (NOTES, "Nesting"): every strip has the lamella width, the
strips are separated by ``kerf + spacing`` and each strip is filled with piece lengths by
best-fit decreasing (Martello & Toth, "Knapsack Problems", 1990, Ch. 8: BFD is within 11/9 OPT + 1
of the optimum bin count). A stock panel wider than the laser bed is first ripped on a panel
saw into boards that fit the bed width; boards are what the laser sees ("panels" of job.json).

Board frame (mm): x across the grain (0..board width), y along the grain and the feed
(0..board length). A part's frame (u along, v across) maps to the board by
``x = x0 - v, y = y0 + u`` (rotation +90 deg) when the grain runs along the lamella.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from egg.errors import EggValueError

from .geometry import Transform


@dataclass(frozen=True)
class NestOptions:
    """Nesting parameters (mm). ``cross_grain`` needs ``allow_cross_grain``."""

    kerf: float = 0.2
    spacing: float = 2.0
    margin_x: float = 15.0
    margin_y: float = 6.0
    cross_grain: bool = False
    allow_cross_grain: bool = False
    common_line: bool = False


@dataclass
class Board:
    """A board fed through the laser: ``width`` (x, across the grain) by ``length`` (y, along)."""

    index: int
    stock: int
    stock_offset_x: float
    width: float
    length: float
    strips: list[dict] = field(default_factory=list)


@dataclass
class Placement:
    key: str
    kind: str
    member: int | None
    board: int
    transform: Transform
    u0: float
    u1: float
    width: float
    strip: int

    @property
    def rotation_deg(self) -> float:
        return math.degrees(self.transform.theta)

    def bbox(self) -> tuple[float, float, float, float]:
        import numpy as np
        h = self.width / 2
        pts = self.transform.apply(np.array([[self.u0, -h], [self.u1, h]]))
        return (float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max()))


def rip_boards(stock_width: float, bed_width: float, saw_kerf: float) -> list[tuple[float, float]]:
    """(offset, width) of boards ripped from a stock panel so each fits ``bed_width`` (mm)."""
    n = max(1, math.ceil((stock_width + saw_kerf) / (bed_width + saw_kerf) - 1e-9))
    w = (stock_width - (n - 1) * saw_kerf) / n
    return [(k * (w + saw_kerf), w) for k in range(n)]


def best_fit_decreasing(sizes: list[float], capacity: float) -> list[list[int]]:
    """Bins (lists of item indices) by best-fit decreasing; sizes and capacity in mm."""
    order = sorted(range(len(sizes)), key=lambda i: -sizes[i])
    bins: list[list[int]] = []
    free: list[float] = []
    for i in order:
        if sizes[i] > capacity + 1e-9:
            raise EggValueError(f"a part of {sizes[i]:.1f} mm does not fit a strip of {capacity:.1f} mm; use a longer panel")
        best, best_free = -1, math.inf
        for b, f in enumerate(free):
            if sizes[i] <= f + 1e-9 and f - sizes[i] < best_free:
                best, best_free = b, f - sizes[i]
        if best < 0:
            bins.append([i])
            free.append(capacity - sizes[i])
        else:
            bins[best].append(i)
            free[best] -= sizes[i]
    return bins


def balance_strips(sizes: list[float], items: list[int], n_strips: int, capacity: float) -> list[list[int]] | None:
    """LPT (Graham 1969: longest first onto the least-loaded strip) over ``n_strips``; None if
    some strip would overflow ``capacity``. Shortens the used board length, hence the segments."""
    loads = [0.0] * n_strips
    out: list[list[int]] = [[] for _ in range(n_strips)]
    for i in sorted(items, key=lambda i: -sizes[i]):
        j = min(range(n_strips), key=lambda k: loads[k])
        if loads[j] + sizes[i] > capacity + 1e-9:
            return None
        loads[j] += sizes[i]
        out[j].append(i)
    return [b for b in out if b]


def _makespan(bins, sizes) -> float:
    return max((sum(sizes[i] for i in b) for b in bins), default=0.0)


def max_piece_length(stock_length: float, board_width: float, opts: NestOptions) -> float:
    """Longest part (mm) a strip can hold."""
    return (board_width - 2 * opts.margin_x) if opts.cross_grain else (stock_length - 2 * opts.margin_y)


def check_grain(opts: NestOptions) -> str | None:
    """Refuse cross-grain lamellas unless allowed; returns the stiffness penalty note if allowed."""
    if opts.cross_grain and not opts.allow_cross_grain:
        raise EggValueError(
            "lamellas across the face grain have about 1/5 of the bending stiffness (E_perp ~ E_par / 5, SCF 2020 "
            "Sec. 6: the first medium-scale model failed this way); cut along the grain, or pass --allow-cross-grain "
            "to accept the penalty")
    if opts.cross_grain:
        return ("cross-grain lamellas: E across the face grain is about 1/5 of E along it, so each lamella is about "
                "5x less stiff in bending (SCF 2020, Sec. 6)")
    return None


def nest(parts, stock_length: float, stock_width: float, bed_width: float, saw_kerf: float,
         opts: NestOptions) -> tuple[list[Board], list[Placement], dict]:
    """Place every part on boards cut from stock panels; parts are :class:`fab.lamellas.Part`.

    All parts must share one width (the lamella section). Returns boards, placements, stats.
    """
    if not parts:
        return [], [], {"stock_panels": 0, "boards": 0, "yield": 0.0}
    width = max(p.width for p in parts)
    gap = opts.kerf if opts.common_line else opts.kerf + opts.spacing
    rips = rip_boards(stock_width, bed_width, saw_kerf)
    bw = rips[0][1]
    if opts.cross_grain:
        strip_len, across = bw - 2 * opts.margin_x, stock_length - 2 * opts.margin_y
    else:
        strip_len, across = stock_length - 2 * opts.margin_y, bw - 2 * opts.margin_x
    if width > across + 1e-9:
        raise EggValueError(f"the lamella is {width:.1f} mm wide but a board offers {across:.1f} mm across its strips; use a wider panel or a narrower lamella")
    per_board = int((across + gap) // (width + gap))
    sizes = [p.length + gap for p in parts]
    bins = best_fit_decreasing(sizes, strip_len + gap)
    # per board, spread the pieces over all its strips when that uses less of the board's length
    regrouped = []
    for b0 in range(0, len(bins), per_board):
        group = bins[b0:b0 + per_board]
        lpt = balance_strips(sizes, [i for b in group for i in b], per_board, strip_len + gap)
        regrouped += lpt if lpt is not None and _makespan(lpt, sizes) < _makespan(group, sizes) - 1e-9 else group
    bins = regrouped
    boards: list[Board] = []
    placements: list[Placement] = []
    for s, items in enumerate(bins):
        bidx, j = divmod(s, per_board)
        if bidx >= len(boards):
            stock, r = divmod(bidx, len(rips))
            boards.append(Board(index=bidx, stock=stock, stock_offset_x=rips[r][0], width=bw, length=stock_length))
        board = boards[bidx]
        c = (opts.margin_x if not opts.cross_grain else opts.margin_y) + width / 2 + j * (width + gap)
        pos = opts.margin_y if not opts.cross_grain else opts.margin_x
        strip = {"index": j, "center_mm": c, "parts": []}
        for i in sorted(items, key=lambda i: -sizes[i]):
            p = parts[i]
            if opts.cross_grain:   # u along +x, v along +y
                t = Transform(0.0, pos - p.u0, c)
            else:                  # u along +y, v along -x
                t = Transform(math.pi / 2, c, pos - p.u0)
            placements.append(Placement(p.key, p.kind, p.member, bidx, t, p.u0, p.u1, p.width, j))
            strip["parts"].append(p.key)
            pos += p.length + gap
        board.strips.append(strip)
    part_area = sum(p.length * p.width for p in parts)
    n_stock = boards[-1].stock + 1
    area = stock_length * stock_width
    lb_area = math.ceil(part_area / area - 1e-9)
    lb_strips = math.ceil(sum(sizes) / (strip_len + gap) - 1e-9)
    lb_panels_strips = math.ceil(lb_strips / (per_board * len(rips)) - 1e-9)
    return boards, placements, {
        "stock_panels": n_stock, "boards": len(boards), "strips": len(bins), "strips_lower_bound": lb_strips,
        "strips_per_board": per_board, "part_area_mm2": part_area, "panel_area_mm2": area,
        "yield": part_area / (n_stock * area), "stock_panels_area_lower_bound": lb_area,
        "yield_upper_bound": part_area / (lb_area * area) if lb_area else 0.0, "gap_mm": gap,
        "stock_panels_strip_lower_bound": lb_panels_strips,
    }
