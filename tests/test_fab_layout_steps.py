"""Nesting and pass-through segments against invariants and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, box
from shapely.ops import unary_union

from fab import nesting, segments
from fab.geometry import Circle, Feature, Poly, path_length


def test_fab_bfd_closed_form_and_capacity():
    assert len(nesting.best_fit_decreasing([50.0] * 10, 100.0)) == 5
    rng = np.random.default_rng(1)
    sizes = list(rng.uniform(50, 900, 60))
    bins = nesting.best_fit_decreasing(sizes, 1000.0)
    assert sorted(i for b in bins for i in b) == list(range(60))  # every item exactly once
    assert all(sum(sizes[i] for i in b) <= 1000.0 + 1e-9 for b in bins)
    assert len(bins) >= math.ceil(sum(sizes) / 1000.0)
    # best fit never leaves two bins that could be merged
    loads = sorted(sum(sizes[i] for i in b) for b in bins)
    assert loads[0] + loads[1] > 1000.0


def test_fab_rip_boards_fit_the_bed():
    rips = nesting.rip_boards(1250.0, 1000.0, 3.0)
    assert len(rips) == 2 and all(w <= 1000.0 for _, w in rips)
    assert rips[-1][0] + rips[-1][1] == pytest.approx(1250.0)
    assert nesting.rip_boards(600.0, 1000.0, 3.0) == [(0.0, 600.0)]


def test_fab_cross_grain_needs_permission():
    with pytest.raises(ValueError, match="1/5"):
        nesting.check_grain(nesting.NestOptions(cross_grain=True))
    assert "1/5" in nesting.check_grain(nesting.NestOptions(cross_grain=True, allow_cross_grain=True))
    assert nesting.check_grain(nesting.NestOptions()) is None


def test_fab_tabs_remove_exactly_the_bridges():
    rect = np.array([[0, 0], [20, 0], [20, 900], [0, 900], [0, 0]], float)
    pieces = segments.add_tabs(rect, 1.0, 300.0)
    assert sum(path_length(p) for p in pieces) == pytest.approx(2 * 920 - 6 * 1.0)
    assert len(pieces) == 6


def _random_board(seed, n_strips=8, length=1800.0, w=30.0, gap=2.2):
    rng = np.random.default_rng(seed)
    feats, strips = [], []
    for j in range(n_strips):
        x0 = 15 + j * (w + gap)
        strips.append((x0, x0 + w))
        feats.append(Feature("CUT", Poly.of([[x0, 6], [x0 + w, 6], [x0 + w, length - 6], [x0, length - 6]]), {}))
        for y in np.sort(rng.uniform(30, length - 30, 12)):
            feats.append(Feature("HOLES", Circle(x0 + w / 2, float(y), 2.6), {}))
    return feats, strips, length, 15 * 2 + n_strips * (w + gap)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fab_segments_partition_the_paths_and_fit_the_bed(seed):
    feats, strips, L, W = _random_board(seed)
    opts = segments.SegmentOptions(bed_width=1000.0, bed_depth=500.0, overlap=20.0)
    segs = segments.plan_segments(W, L, feats, strips, opts, tab=0.0)
    assert len(segs) >= math.ceil((L - 500) / 480) + 1
    holes = [Point(f.shape.cx, f.shape.cy).buffer(f.shape.r) for f in feats if f.layer == "HOLES"]
    for s in segs:
        # no zone boundary runs through a hole
        edge = s.zone.boundary
        assert all(not edge.intersects(h) for h in holes)
        for paths in s.paths.values():
            for p in paths:
                assert p[:, 1].min() >= s.feed_offset - 1e-9 and p[:, 1].max() <= s.feed_offset + 500 + 1e-9
    # each hole in exactly one segment, outlines cut once with no gap
    assert sum(len(s.paths.get("HOLES", [])) for s in segs) == len(holes)
    outline = sum(LineString(f.shape.polyline()).length for f in feats if f.layer == "CUT")
    pieces = [LineString(p) for s in segs for p in s.paths.get("CUT", [])]
    assert sum(p.length for p in pieces) == pytest.approx(outline, rel=1e-9)
    assert unary_union(pieces).length == pytest.approx(outline, rel=1e-9)  # no double cut
    # registration marks of segment k lie in the overlap seen by both windows k and k+1
    for a, b in zip(segs, segs[1:]):
        assert b.feed_offset > a.feed_offset
        for x, y in a.engrave_marks:
            assert a.window[1] <= y <= a.window[3] and b.window[1] <= y <= b.window[3]
        assert a.engrave_marks == b.align_marks


def test_fab_segments_refuse_a_board_wider_than_the_bed():
    feats, strips, L, W = _random_board(0)
    with pytest.raises(ValueError, match="wide"):
        segments.plan_segments(W, L, feats, strips, segments.SegmentOptions(bed_width=100.0))


def test_fab_common_line_cuts_shared_edges_once(tmp_path):
    from fab_designs import cylinder_mm
    from shapely.geometry import LinearRing

    from fab import pipeline

    design = cylinder_mm(tmp_path, n_members=4, width=1.2, radius=2.0)
    kerf, tab = 0.2, 1.0
    fp = pipeline.plan(design, pipeline.FabOptions(common_line=True, kerf=kerf, tab=tab))
    for bp in fp.boards:
        rects = [box(*pl.bbox()) for pl in bp.placements]
        for i, a in enumerate(rects):  # parts a kerf apart, never closer
            for b in rects[i + 1:]:
                assert a.distance(b) >= kerf - 1e-6
        rings = [LinearRing(r.buffer(kerf / 2, join_style="mitre").exterior.coords) for r in rects]
        import shapely

        expected = unary_union(shapely.set_precision(rings, 1e-6)).length  # beam path, shared edges once
        naive = sum(r.length for r in rings)            # what separate outlines would cut
        pieces = [LineString(p) for s in bp.segments for p in s.paths.get("CUT", [])]
        total = sum(p.length for p in pieces)
        assert unary_union(pieces).length == pytest.approx(total, rel=1e-9)  # nothing cut twice
        n_tabs = round((expected - total) / tab)
        assert n_tabs >= 1 and expected - total == pytest.approx(n_tabs * tab, abs=1e-6)
        assert total < naive - 0.5 * sum(r.length for r in rects) / len(rects)  # shared lines saved


def test_fab_lpt_balancing_never_overflows_and_shortens_the_board():
    rng = np.random.default_rng(3)
    sizes = list(rng.uniform(100, 700, 25))
    bins = nesting.best_fit_decreasing(sizes, 2500.0)
    lpt = nesting.balance_strips(sizes, list(range(25)), 12, 2500.0)
    assert lpt is not None and sorted(i for b in lpt for i in b) == list(range(25))
    loads = [sum(sizes[i] for i in b) for b in lpt]
    assert max(loads) <= 2500.0
    # Graham's list-scheduling bound: makespan <= total / m + (1 - 1/m) * largest item
    assert max(loads) <= sum(sizes) / 12 + (1 - 1 / 12) * max(sizes) + 1e-9
    assert max(loads) < max(sum(sizes[i] for i in b) for b in bins)  # shorter than the BFD strips
    assert nesting.balance_strips([2000.0, 2000.0], [0, 1], 1, 2500.0) is None
