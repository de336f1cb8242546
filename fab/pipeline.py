"""The whole fabrication plan in one call: design -> files in a folder + the egg.fab/1 document.

:func:`plan` is pure (returns data); :func:`write` writes every file. ``egg fab`` calls both.
Lengths in mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from egg import materials as egg_materials
from egg.errors import EggValueError
from egg.progress import report

from . import nesting, presets, segments, stickers, supports
from .design_input import FabDesign
from .geometry import Feature, Poly
from .lamellas import LamellaOptions, Part, build_lamellas


@dataclass(frozen=True)
class FabOptions:
    """Everything ``egg fab`` can set (mm). ``panel`` = (length along grain, width across)."""

    material: str | None = None
    panel: tuple[float, float] | None = None
    bed: tuple[float, float] = (1000.0, 500.0)
    kerf: float = 0.2
    overlap: float = 20.0
    spacing: float = 2.0
    end_allowance: float = 15.0
    tab: float = 1.0
    tab_pitch: float = 300.0
    allow_cross_grain: bool = False
    cross_grain: bool = False
    common_line: bool = False
    foil: str = "ptfe-foil-0.1mm"


@dataclass
class BoardPlan:
    board: nesting.Board
    features: list[Feature]
    segments: list[segments.Segment]
    placements: list[nesting.Placement]


@dataclass
class FabPlan:
    design: FabDesign
    options: FabOptions
    panel: presets.PanelPreset
    hardware: presets.Hardware
    pieces: list[Part]
    plates: list[Part]
    boards: list[BoardPlan]
    nest_stats: dict
    stickers: list[Part]
    sheets: list[BoardPlan]
    foil: presets.Foil
    blocks: list[supports.Block]
    concrete: presets.Concrete
    notes: list[str] = field(default_factory=list)
    lamella_stats: dict = field(default_factory=dict)


def choose_panel(design: FabDesign, opts: FabOptions) -> tuple[presets.PanelPreset, str | None]:
    """The panel preset and, if its thickness had to follow the design, a note saying so.

    An explicit ``--material`` must match the design's lamella thickness. Without it the preset of
    the design's material is used (poplar-plywood-3mm if there is none), at the design's thickness.
    """
    from dataclasses import replace

    note = None
    if opts.material:
        p = presets.panel(opts.material)
        if abs(p.thickness_mm - design.thickness_mm) > 0.05:
            raise EggValueError(
                f"panel {p.id} is {p.thickness_mm:.1f} mm thick but the design's lamellas are {design.thickness_mm:.2f} mm; "
                f"pick a matching --material ({', '.join(presets.panels())}) or re-run egg layout with that thickness")
    else:
        same = [p for p in presets.panels().values() if p.material == design.material]
        exact = [p for p in same if abs(p.thickness_mm - design.thickness_mm) < 0.05]
        p = (exact or same or [presets.panel("poplar-plywood-3mm")])[0]
        if abs(p.thickness_mm - design.thickness_mm) > 0.05:
            note = (f"no {p.thickness_mm:g} mm stock matches the design: panels of {p.id} are planned at the design's "
                    f"{design.thickness_mm:.2f} mm thickness; order that stock or re-run egg layout with --thickness {p.thickness_mm:g}mm")
            p = replace(p, thickness_mm=design.thickness_mm)
    if opts.panel:
        p = replace(p, length_mm=float(opts.panel[0]), width_mm=float(opts.panel[1]))
    return p, note


def validate(design: FabDesign, opts: FabOptions) -> presets.PanelPreset:
    """Check every option against the design before anything is computed or written."""
    if opts.kerf < 0:
        raise EggValueError(f"kerf {opts.kerf} mm is negative; give the laser's cut width, e.g. --kerf 0.2mm")
    if opts.kerf > 2.0:
        raise EggValueError(f"kerf {opts.kerf:.2f} mm is implausible for a laser; give e.g. --kerf 0.2mm")
    if opts.overlap < 0:
        raise EggValueError("--overlap must not be negative; e.g. --overlap 20mm")
    bw, bd = opts.bed
    if bw <= 0 or bd <= 0:
        raise EggValueError(f"bed {bw:g} x {bd:g} mm must be positive; e.g. --bed 1000x500mm")
    panel, _ = choose_panel(design, opts)
    if panel.length_mm <= 0 or panel.width_mm <= 0:
        raise EggValueError("panel size must be positive; e.g. --panel 2500x1250mm")
    pl, pw = panel.length_mm, panel.width_mm
    if (bw > pw and bd > pl) or (bw > pl and bd > pw):
        raise EggValueError(
            f"the bed ({bw:g} x {bd:g} mm) is larger than the panel ({panel.length_mm:g} x {panel.width_mm:g} mm); "
            "check --bed WIDTHxDEPTH and --panel LENGTHxWIDTH (the panel needs no pass-through on that bed)")
    usable = min(panel.width_mm, bw) - 2 * nesting.NestOptions().margin_x
    if design.width_mm > usable:
        raise EggValueError(
            f"the lamella ({design.width_mm:.1f} mm) is wider than the panel/bed allows ({usable:.1f} mm inside the margins); "
            "use a wider --panel/--bed or a narrower lamella")
    if design.width_mm > panel.length_mm:
        raise EggValueError(f"the lamella ({design.width_mm:.1f} mm) is wider than the panel; use a larger --panel")
    nesting.check_grain(nesting.NestOptions(cross_grain=opts.cross_grain, allow_cross_grain=opts.allow_cross_grain))
    return panel


def common_line_paths(outlines: list[Poly], kerf: float) -> list[Poly]:
    """Tool paths that cut shared edges once (common-line cutting; outlines kerf apart).

    Each outline is offset outward by kerf/2 (the beam's centre line); neighbours then touch
    along their shared edges, and shapely's union of the rings' linework merges the coincident
    segments into one cut.
    """
    import shapely
    from shapely.geometry import LinearRing, Polygon
    from shapely.ops import linemerge, unary_union

    rings = [LinearRing(Polygon(o.points).buffer(kerf / 2, join_style="mitre").exterior.coords) for o in outlines]
    # snap to a 1e-6 mm grid first: edges that should coincide must coincide exactly
    merged = linemerge(unary_union(shapely.set_precision(rings, 1e-6)))
    out = []
    for g in getattr(merged, "geoms", [merged]):
        pts = np.asarray(g.coords)
        out.append(Poly.of(pts, closed=bool(np.allclose(pts[0], pts[-1]))))
    return out


def _board_features(parts_by_key: dict[str, Part], placements: list[nesting.Placement],
                    common_line: float | None = None) -> list[Feature]:
    """Features of a board; with ``common_line`` = kerf the outlines become shared tool paths."""
    feats, outlines = [], []
    for pl in placements:
        part = parts_by_key[pl.key]
        t = pl.transform
        for f in part.features:
            g = f.moved(t)
            g.meta.update(part=pl.key)
            feats.append(g)
        outlines.append(part.outline.moved(t))
        if common_line is None:
            feats.append(Feature("CUT", outlines[-1], {"kind": "outline", "part": pl.key}))
    if common_line is not None:
        feats += [Feature("CUT", p, {"kind": "common-line"}) for p in common_line_paths(outlines, common_line)]
    order = {"ENGRAVE": 0, "MARKS": 1, "HOLES": 2, "CUT": 3}
    return sorted(feats, key=lambda f: order.get(f.layer, 9))


def _plan_boards(parts: list[Part], stock_len: float, stock_w: float, bed: tuple, saw_kerf: float,
                 nopts: nesting.NestOptions, sopts: segments.SegmentOptions, tab: float, tab_pitch: float,
                 progress, label: str):
    boards, placements, stats = nesting.nest(parts, stock_len, stock_w, bed[0], saw_kerf, nopts)
    by_key = {p.key: p for p in parts}
    out = []
    for k, b in enumerate(boards):
        report(progress, label, k, len(boards))
        pls = [p for p in placements if p.board == b.index]
        feats = _board_features(by_key, pls, nopts.kerf if nopts.common_line else None)
        strips = []
        if not nopts.cross_grain:
            w = max(p.width for p in parts)
            strips = [(s["center_mm"] - w / 2, s["center_mm"] + w / 2) for s in b.strips]
        else:
            for f in feats:
                if f.layer == "CUT":
                    f.meta["solid"] = True
        segs = segments.plan_segments(b.width, b.length, feats, strips, sopts, tab, tab_pitch,
                                      column_split=0.25 if nopts.common_line else 0.5)
        out.append(BoardPlan(b, feats, segs, pls))
    report(progress, label, len(boards), len(boards))
    return out, stats


def plan(design: FabDesign, opts: FabOptions = FabOptions(), progress=None) -> FabPlan:
    """Compute the complete fabrication plan (no files)."""
    panel = validate(design, opts)
    hw = presets.hardware_for_width(design.width_mm)
    nopts = nesting.NestOptions(kerf=opts.kerf, spacing=opts.spacing, cross_grain=opts.cross_grain,
                                allow_cross_grain=opts.allow_cross_grain, common_line=opts.common_line)
    notes = [n for n in [choose_panel(design, opts)[1]] if n]
    mat = egg_materials.table().get(design.material)
    penalty = nesting.check_grain(nopts)
    if penalty:
        notes.append(penalty)
    if mat and mat.grain == "across" and not opts.cross_grain:
        notes.append(f"the design was simulated with {mat.id} across the grain (E = {mat.E / 1e9:.1f} GPa); these lamellas "
                     "are cut along the grain and will be about 5x stiffer than simulated; re-run egg simulate with the "
                     "along-grain material")
    if mat and mat.id != panel.material:
        notes.append(f"the design was sized for {mat.id} but the panel is {panel.material}; re-run egg simulate with that material")
    board_w = nesting.rip_boards(panel.width_mm, opts.bed[0], panel.saw_kerf_mm)[0][1]
    max_len = nesting.max_piece_length(panel.length_mm, board_w, nopts)
    report(progress, "fab: lamella drawings", 0, 1)
    pieces, plates, lstats = build_lamellas(design, hw.hole_mm, LamellaOptions(end_allowance=opts.end_allowance, max_piece_length=max_len))
    report(progress, "fab: lamella drawings", 1, 1)
    sopts = segments.SegmentOptions(bed_width=opts.bed[0], bed_depth=opts.bed[1], overlap=opts.overlap)
    boards, nstats = _plan_boards(pieces + plates, panel.length_mm, panel.width_mm, opts.bed, panel.saw_kerf_mm,
                                  nopts, sopts, opts.tab, opts.tab_pitch, progress, "fab: nesting + segments")
    foil = presets.foil(opts.foil)
    stk = stickers.build_stickers(design, hw.hole_mm)
    sheets = []
    if stk:
        fopts = nesting.NestOptions(kerf=opts.kerf, spacing=foil.spacing_mm, margin_x=foil.margin_mm, margin_y=foil.margin_mm)
        too_long = [s for s in stk if s.length > foil.sheet_length_mm - 2 * foil.margin_mm]
        if too_long:
            raise EggValueError(f"sticker {too_long[0].key} is {too_long[0].length:.0f} mm long, longer than a foil sheet; use a larger foil preset")
        fsopts = segments.SegmentOptions(bed_width=opts.bed[0], bed_depth=max(opts.bed[1], foil.sheet_length_mm + 5), overlap=opts.overlap)
        sheets, _ = _plan_boards(stk, foil.sheet_length_mm, foil.sheet_width_mm, (max(opts.bed[0], foil.sheet_width_mm), 0), 0.0,
                                 fopts, fsopts, 0.0, 1e9, progress, "fab: PTFE stickers")
        if foil.sheet_width_mm > opts.bed[0] or foil.sheet_length_mm > opts.bed[1]:
            notes.append(f"foil sheets ({foil.sheet_length_mm:.0f} x {foil.sheet_width_mm:.0f} mm) exceed the bed; cut them with a plotter or trim them")
    conc = presets.concrete()
    blocks = supports.plan_blocks(design, conc)
    if blocks and not supports.has_boolean_engine():
        notes.append("the printed moulds have no anchor bore (install manifold3d for it): drill the mould floor where "
                     "the anchor STL shows, or use the plywood formwork")
    steep = [b for b in blocks if b.tilt_deg > conc.steep_tilt_deg]
    if steep:
        notes.append(f"{len(steep)} support(s) ({', '.join(f'block {b.index}: {b.tilt_deg:.0f} deg' for b in steep)}) are "
                     f"steeper than {conc.steep_tilt_deg:.0f} deg: the grid may slide off the incline before it is screwed "
                     "to the anchor; fix it there first")
    return FabPlan(design, opts, panel, hw, pieces, plates, boards, nstats, stk, sheets, foil, blocks, conc, notes, lstats)


def laser_minutes(seg: segments.Segment, panel: presets.PanelPreset) -> float:
    cut = seg.length("CUT") + seg.length("HOLES")
    eng = seg.length("ENGRAVE") + seg.length("MARKS")
    return (cut / panel.cut_speed_mm_s + eng / panel.engrave_speed_mm_s) / 60.0


def summary(fp: FabPlan) -> dict:
    """Figures for the bill of materials and the plan."""
    d = fp.design
    area_st = sum(s.length * s.width for s in fp.stickers) * 1e-6
    vol = sum(b.volume_mm3() for b in fp.blocks) * 1e-6  # litres
    n_segs = sum(len(b.segments) for b in fp.boards)
    return {
        "hardware": fp.hardware, "connections": len(d.connections), "thickness_mm": d.thickness_mm, "width_mm": d.width_mm,
        "material": d.material, "members": len(d.members), "pieces": len(fp.pieces), "splice_plates": len(fp.plates),
        "splice_len_mm": fp.plates[0].length if fp.plates else 0.0,
        "lamella_length_mm": sum(p.length for p in fp.pieces), "stock_panels": fp.nest_stats.get("stock_panels", 0),
        "boards": fp.nest_stats.get("boards", 0), "yield": fp.nest_stats.get("yield", 0.0),
        "panels_lower_bound": fp.nest_stats.get("stock_panels_area_lower_bound", 0),
        "panel_name": fp.panel.name, "panel_length_mm": fp.panel.length_mm, "panel_width_mm": fp.panel.width_mm,
        "board_width_mm": fp.boards[0].board.width if fp.boards else 0.0, "saw_kerf_mm": fp.panel.saw_kerf_mm,
        "stickers": len(fp.stickers), "foil_sheets": len(fp.sheets),
        "foil_area_m2": len(fp.sheets) * fp.foil.sheet_length_mm * fp.foil.sheet_width_mm * 1e-6, "sticker_area_m2": area_st,
        "supports": len(fp.blocks), "concrete_volume_l": vol, "concrete_mass_kg": vol * 1e-3 * fp.concrete.density_kg_m3,
        "segments": n_segs, "laser_time_min": sum(laser_minutes(s, fp.panel) for b in fp.boards for s in b.segments),
        "segment_times": [(f"panel-{k:02d} seg-{s.index:02d}", laser_minutes(s, fp.panel), s.length("CUT") + s.length("HOLES"),
                           s.length("ENGRAVE") + s.length("MARKS")) for k, b in enumerate(fp.boards) for s in b.segments],
    }


def board_layers(bp: BoardPlan) -> dict[str, list[np.ndarray]]:
    """All paths of a board as polylines (for previews), marks included."""
    layers: dict[str, list[np.ndarray]] = {}
    for f in bp.features:
        layers.setdefault(f.layer, []).append(f.shape.polyline())
    for s in bp.segments:
        layers.setdefault("MARKS", []).extend(s.paths.get("MARKS", []))
    return layers


def mark_features(bp: BoardPlan) -> list[Feature]:
    return [Feature("MARKS", Poly.of(p, closed=False), {"kind": "registration"}) for s in bp.segments for p in s.paths.get("MARKS", [])]
