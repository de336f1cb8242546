"""The whole fabrication plan as data: design (mm view) -> pieces, boards, segments, vector jobs
with their laser times, stickers, support blocks. No files (fab.outputs writes them).

Lengths in mm here (:class:`FabOptions`); :func:`fab.run.run_fab` takes metres and converts once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from egg import materials as egg_materials
from egg.contracts.design import DesignMM
from egg.contracts.vectorjob import VectorJob
from egg.errors import EggValueError
from egg.progress import report

from . import job, nesting, presets, segments, stickers, supports
from .geometry import Feature, Poly
from .lamellas import LamellaOptions, Part, build_lamellas

#: limits on values that cannot be meant (mm): a typo or a wrong unit, not a plan
MAX_SPACING_MM = 100.0
MAX_END_ALLOWANCE_MM = 1000.0
MAX_TAB_MM = 50.0
MAX_BED_MM = 5000.0
MAX_PANEL_MM = 10000.0


@dataclass(frozen=True)
class FabOptions:
    """Everything ``egg fab`` can set, in mm. ``panel`` = (length along grain, width across);
    ``bed`` = (width, depth = feed). ``material``: a panel preset that must match the design's
    lamella thickness; ``stock``: a panel preset used as given, even at another thickness."""

    material: str | None = None
    stock: str | None = None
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
    """A board (or sticker sheet) with its features, segments, placements, and per segment the
    vector job and its planner-model time (s)."""

    board: nesting.Board
    features: list[Feature]
    segments: list[segments.Segment]
    placements: list[nesting.Placement]
    jobs: list[VectorJob] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)


@dataclass
class FabPlan:
    design: DesignMM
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


def stock_list() -> str:
    """The panel presets that exist, as "id (material, thickness)"."""
    return ", ".join(f"{p.id} ({p.material}, {p.thickness_mm:g} mm)" for p in presets.panels().values())


def matching_stocks(design: DesignMM) -> list[presets.PanelPreset]:
    """Panel presets of the design's lamella material and thickness (within 0.05 mm)."""
    return [p for p in presets.panels().values()
            if p.material == design.material and abs(p.thickness_mm - design.thickness_mm) < 0.05]


def choose_panel(design: DesignMM, opts: FabOptions) -> tuple[presets.PanelPreset, str | None]:
    """The panel preset and, when an explicit ``stock`` differs from the design, a note saying so.

    ``stock`` is used as given. ``material`` must match the design's lamella thickness. Without
    either, the preset of the design's material and thickness is used; when there is none this
    is an error listing the stocks that exist.
    """
    from dataclasses import replace

    note = None
    if opts.stock:
        p = presets.panel(opts.stock)
        if abs(p.thickness_mm - design.thickness_mm) > 0.05 or p.material != design.material:
            note = (f"planned on stock {p.id} ({p.material}, {p.thickness_mm:g} mm) as asked, but the design's lamellas are "
                    f"{design.material or 'of no material'}, {design.thickness_mm:.2f} mm: the grid will be "
                    f"{p.thickness_mm:g} mm thick; re-run egg layout with --thickness {p.thickness_mm:g}mm to match")
    elif opts.material:
        p = presets.panel(opts.material)
        if abs(p.thickness_mm - design.thickness_mm) > 0.05:
            raise EggValueError(
                f"panel {p.id} is {p.thickness_mm:.1f} mm thick but the design's lamellas are {design.thickness_mm:.2f} mm; "
                f"pick a matching --material ({', '.join(presets.panels())}), pass --stock {p.id} to use it anyway, "
                "or re-run egg layout with that thickness")
    else:
        exact = matching_stocks(design)
        if not exact:
            raise EggValueError(
                f"no stock matches the design's lamellas ({design.material or 'no material'}, {design.thickness_mm:.2f} mm); "
                f"the stocks are {stock_list()}: pass --stock ID to plan on one of them, add a preset to "
                "fab/data/panels.toml, or re-run egg layout with a matching --material/--thickness")
        p = exact[0]
    if opts.panel:
        p = replace(p, length_mm=float(opts.panel[0]), width_mm=float(opts.panel[1]))
    return p, note


def validate(design: DesignMM, opts: FabOptions) -> presets.PanelPreset:
    """Check every option against the design before anything is computed or written."""
    if opts.kerf < 0:
        raise EggValueError(f"kerf {opts.kerf} mm is negative; give the laser's cut width, e.g. --kerf 0.2mm")
    if opts.kerf > 2.0:
        raise EggValueError(f"kerf {opts.kerf:.2f} mm is implausible for a laser; give e.g. --kerf 0.2mm")
    if opts.overlap < 0:
        raise EggValueError("--overlap must not be negative; e.g. --overlap 20mm")
    if not opts.spacing > 0:
        raise EggValueError(f"--spacing {opts.spacing:g} mm must be more than 0 (less makes neighbouring lamellas overlap); "
                            "e.g. --spacing 2mm")
    if opts.spacing > MAX_SPACING_MM:
        raise EggValueError(f"--spacing {opts.spacing:g} mm is more than {MAX_SPACING_MM:g} mm; give the gap between parts, e.g. 2mm")
    if opts.end_allowance < 0:
        raise EggValueError(f"--end-allowance {opts.end_allowance:g} mm is negative: the end holes would be cut off; "
                            "give 0 or more, e.g. --end-allowance 15mm")
    if opts.end_allowance > MAX_END_ALLOWANCE_MM:
        raise EggValueError(f"--end-allowance {opts.end_allowance:g} mm is more than {MAX_END_ALLOWANCE_MM:g} mm; e.g. 15mm")
    if opts.tab < 0:
        raise EggValueError(f"--tab {opts.tab:g} mm is negative; give the bridge width, 0 for none, e.g. --tab 1mm")
    if opts.tab > MAX_TAB_MM:
        raise EggValueError(f"--tab {opts.tab:g} mm is more than {MAX_TAB_MM:g} mm; a bridge is about 1mm wide")
    bw, bd = opts.bed
    if bw <= 0 or bd <= 0:
        raise EggValueError(f"bed {bw:g} x {bd:g} mm must be positive; e.g. --bed 1000x500mm")
    if max(bw, bd) > MAX_BED_MM:
        raise EggValueError(f"bed {bw:g} x {bd:g} mm is larger than {MAX_BED_MM:g} mm; give it WIDTHxDEPTH with a unit, e.g. 1000x500mm")
    if opts.panel and (min(opts.panel) <= 0 or max(opts.panel) > MAX_PANEL_MM):
        raise EggValueError(f"panel {opts.panel[0]:g} x {opts.panel[1]:g} mm must be positive and at most {MAX_PANEL_MM:g} mm; "
                            "give --panel LENGTHxWIDTH with a unit, e.g. 2500x1250mm")
    panel, _ = choose_panel(design, opts)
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
    need = presets.hardware_for_width(design.width_mm).hole_mm / 2 + 1.0
    if opts.end_allowance < need:
        raise EggValueError(f"--end-allowance {opts.end_allowance:g} mm leaves no wood around the end holes (their radius is "
                            f"{need - 1:.1f} mm); give at least {need:.1f}mm, e.g. --end-allowance 15mm")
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


def plan(design: DesignMM, opts: FabOptions = FabOptions(), progress=None) -> FabPlan:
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
    if lstats["labels_missing"]:
        keys = sorted(lstats["labels_missing"], key=_natural)
        notes.append(f"{sum(len(v) for v in lstats['labels_missing'].values())} label(s) found no free place on "
                     f"{len(keys)} piece(s) ({_few(keys)}): the plan lists them per piece; write them on by hand")
    sopts = segments.SegmentOptions(bed_width=opts.bed[0], bed_depth=opts.bed[1], overlap=opts.overlap)
    boards, nstats = _plan_boards(pieces + plates, panel.length_mm, panel.width_mm, opts.bed, panel.saw_kerf_mm,
                                  nopts, sopts, opts.tab, opts.tab_pitch, progress, "fab: nesting + segments")
    foil = presets.foil(opts.foil)
    stk = stickers.build_stickers(design, hw.hole_mm)
    sheets = []
    sheet_l, sheet_w = foil_sheet_size(foil, opts.bed)
    if stk:
        fopts = nesting.NestOptions(kerf=opts.kerf, spacing=foil.spacing_mm, margin_x=foil.margin_mm, margin_y=foil.margin_mm)
        too_long = [s for s in stk if s.length > sheet_l - 2 * foil.margin_mm]
        if too_long:
            raise EggValueError(f"sticker {too_long[0].key} is {too_long[0].length:.0f} mm long, longer than a "
                                f"{sheet_l:.0f} mm foil sheet on this bed; use a deeper --bed or a larger foil preset")
        fsopts = segments.SegmentOptions(bed_width=opts.bed[0], bed_depth=opts.bed[1], overlap=min(opts.overlap, opts.bed[1] / 2 - 1))
        sheets, _ = _plan_boards(stk, sheet_l, sheet_w, (sheet_w, 0), 0.0,
                                 fopts, fsopts, 0.0, 1e9, progress, "fab: PTFE stickers")
        bare = [s.key for s in stk if s.info.get("unlabelled")]
        if bare:
            notes.append(f"{len(bare)} sticker(s) too small for their notch id ({_few(bare)}): they are placed by the "
                         "sheet's table in job.json")
        if (sheet_l, sheet_w) != (foil.sheet_length_mm, foil.sheet_width_mm):
            notes.append(f"foil sheets ({foil.sheet_length_mm:.0f} x {foil.sheet_width_mm:.0f} mm) are larger than the "
                         f"{opts.bed[0]:g} x {opts.bed[1]:g} mm bed: trim them to {sheet_w:.0f} x {sheet_l:.0f} mm "
                         "(width x depth) before cutting")
    machine, machine_note = job.machine_for(opts.bed)
    if machine_note:
        notes.append(machine_note)
    _add_jobs(boards, "panel", opts.bed, panel.process, machine, progress, "fab: laser time (panels)")
    _add_jobs(sheets, "sheet", opts.bed, foil.process, machine, progress, "fab: laser time (stickers)")
    conc = presets.concrete()
    blocks = supports.plan_blocks(design, conc)
    if blocks and not supports.has_boolean_engine():
        notes.append("the printed moulds have no anchor bore (install manifold3d for it): drill the mould floor where "
                     "the anchor STL shows, or use the plywood formwork")
    tall = [b for b in blocks if b.heights.max() > b.side]
    if tall:
        named = _few([f"block {b.index}: {b.heights.max():.0f} mm on {b.side:.0f} mm" for b in tall], 6)
        notes.append(f"{len(tall)} support block(s) are taller than wide ({named}): brace them while they cure "
                     "and when placed")
    high = [b for b in blocks if supports.mould_height(b, conc) > conc.printer_max_mm]
    if high:
        named = _few([f"block {b.index}: {supports.mould_height(b, conc):.0f} mm" for b in high], 6)
        notes.append(f"{len(high)} mould(s) are taller than a printer makes ({conc.printer_max_mm:.0f} mm: {named}): "
                     "cast those blocks in the plywood formwork")
    steep = [b for b in blocks if b.tilt_deg > conc.steep_tilt_deg]
    if steep:
        notes.append(f"{len(steep)} support(s) ({', '.join(f'block {b.index}: {b.tilt_deg:.0f} deg' for b in steep)}) are "
                     f"steeper than {conc.steep_tilt_deg:.0f} deg: the grid may slide off the incline before it is screwed "
                     "to the anchor; fix it there first")
    return FabPlan(design, opts, panel, hw, pieces, plates, boards, nstats, stk, sheets, foil, blocks, conc, notes, lstats)


def _natural(key: str):
    import re

    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", key)]


def _few(keys: list[str], n: int = 12) -> str:
    """``a, b, c`` or ``a, b, ... (k more)``: pieces named in a note."""
    return ", ".join(keys[:n]) + (f", and {len(keys) - n} more" if len(keys) > n else "")


def foil_sheet_size(foil: presets.Foil, bed: tuple[float, float]) -> tuple[float, float]:
    """(length, width) mm of the foil sheets: the preset's sheet, trimmed to fit the bed (width x depth)."""
    return min(foil.sheet_length_mm, bed[1]), min(foil.sheet_width_mm, bed[0])


def _add_jobs(plans: list[BoardPlan], kind: str, bed, process: str, machine, progress, label: str) -> None:
    """Build every segment's vector job and its planner-model time (the slow step: G-code + GRBL model)."""
    total = sum(len(bp.segments) for bp in plans)
    done = 0
    for k, bp in enumerate(plans):
        for s in bp.segments:
            report(progress, label, done, total)
            vj = job.vector_job(f"{kind}-{k:02d}-seg-{s.index:02d}", s, bed, process)
            bp.jobs.append(vj)
            bp.seconds.append(job.seconds(vj, machine))
            done += 1
    report(progress, label, total, total)


def laser_minutes(plans: list[BoardPlan]) -> float:
    """Total planner-model laser time (min) of ``plans``."""
    return sum(sum(bp.seconds) for bp in plans) / 60.0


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
        "foil_area_m2": len(fp.sheets) * float(np.prod(foil_sheet_size(fp.foil, fp.options.bed))) * 1e-6,
        "sticker_area_m2": area_st,
        "supports": len(fp.blocks), "concrete_volume_l": vol, "concrete_mass_kg": vol * 1e-3 * fp.concrete.density_kg_m3,
        "segments": n_segs, "laser_time_min": laser_minutes(fp.boards), "sticker_laser_time_min": laser_minutes(fp.sheets),
        "laser_machine": job.machine_for(fp.options.bed)[0].id,
        "segment_times": [(f"panel-{k:02d} seg-{s.index:02d}", t / 60.0, s.length("CUT") + s.length("HOLES"),
                           s.length("ENGRAVE") + s.length("MARKS"))
                          for k, b in enumerate(fp.boards) for s, t in zip(b.segments, b.seconds)],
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
