"""``egg fab`` as one library call: :func:`run_fab` (and :func:`demo_step` for ``egg demo``).

The Python API takes SI units: every length in METRES (``panel``, ``bed``, ``kerf``, ...), like
design.json; the files it writes are in millimetres (the fabrication frame, DXF ``$INSUNITS = 4``)
and so is the returned ``egg.fab/1`` document.
"""

from __future__ import annotations

import time
from pathlib import Path

M_TO_MM = 1000.0
#: the command named in the output folder's manifest
COMMAND = "egg fab"


def options(*, material: str | None = None, stock: str | None = None, panel: tuple[float, float] | None = None,
            bed: tuple[float, float] = (1.0, 0.5), kerf: float = 0.0002, overlap: float = 0.02,
            spacing: float = 0.002, end_allowance: float = 0.015, tab: float = 0.001, tab_pitch: float = 0.3,
            common_line: bool = False, cross_grain: bool = False, allow_cross_grain: bool = False):
    """:class:`fab.pipeline.FabOptions` (mm) from the metre arguments of :func:`run_fab`."""
    from .pipeline import FabOptions

    mm = lambda v: float(v) * M_TO_MM  # noqa: E731
    return FabOptions(material=material, stock=stock, panel=None if panel is None else (mm(panel[0]), mm(panel[1])),
                      bed=(mm(bed[0]), mm(bed[1])), kerf=mm(kerf), overlap=mm(overlap), spacing=mm(spacing),
                      end_allowance=mm(end_allowance), tab=mm(tab), tab_pitch=mm(tab_pitch),
                      common_line=bool(common_line), cross_grain=bool(cross_grain),
                      allow_cross_grain=bool(allow_cross_grain))


def run_fab(design: str | Path, out: str | Path, *, material: str | None = None, stock: str | None = None,
            panel: tuple[float, float] | None = None, bed: tuple[float, float] = (1.0, 0.5),
            kerf: float = 0.0002, overlap: float = 0.02, spacing: float = 0.002, end_allowance: float = 0.015,
            tab: float = 0.001, tab_pitch: float = 0.3, common_line: bool = False, cross_grain: bool = False,
            allow_cross_grain: bool = False, force: bool = False, progress=None):
    """Plan the fabrication of ``design`` (design.json) and write every file into the folder ``out``.

    Lengths in metres: ``panel`` = (length along the face grain, width across) of the stock panel
    (default: the preset's), ``bed`` = (width, depth) of the laser bed, the panel feeding along
    the depth; ``kerf`` the laser's cut width, ``overlap`` the band two segments share,
    ``spacing`` the gap between parts besides the kerf (> 0), ``end_allowance`` extra strip
    length at both member ends, ``tab``/``tab_pitch`` the bridges on outlines (0 for none).
    ``material``: a panel preset of fab/data/panels.toml that must match the design's lamella
    thickness; ``stock``: a panel preset used as given (another thickness is only a note).
    Without either, the design's material and thickness pick the preset, and no matching stock
    is an error listing the stocks. ``common_line`` cuts shared edges once; ``cross_grain`` lays
    lamellas across the grain (needs ``allow_cross_grain``). ``progress(step, done, total)``.

    ``out`` is an output folder the command owns (:class:`egg.outputs.OutputFolder`): a re-run
    replaces exactly the files the last run wrote (listed in its manifest); a folder holding other
    files (the design, the user's notes) is refused, or with ``force`` written beside them, never
    replacing or deleting a file fab did not write; a file given as ``out`` is refused.

    Returns the :class:`egg.contracts.fabjob.FabDocument` written as ``out/job.json`` (mm).
    Bad input raises :class:`egg.errors.EggValueError` (or :class:`~egg.errors.EggFileError` for
    the output folder) before anything is written.
    """
    from egg.contracts import design as design_contract
    from egg.outputs import OutputFolder

    from . import outputs, pipeline

    out = Path(out)
    dmm = design_contract.read(design).mm()
    # an existing folder is checked before the long planning step; a new one is made only when
    # there is something to write into it
    folder = OutputFolder(out, command=COMMAND, inputs=[design], force=force) if out.exists() else None
    opts = options(material=material, stock=stock, panel=panel, bed=bed, kerf=kerf, overlap=overlap, spacing=spacing,
                   end_allowance=end_allowance, tab=tab, tab_pitch=tab_pitch, common_line=common_line,
                   cross_grain=cross_grain, allow_cross_grain=allow_cross_grain)
    fp = pipeline.plan(dmm, opts, progress)
    folder = folder or OutputFolder(out, command=COMMAND, inputs=[design], force=force)
    with folder:
        return outputs.write(fp, folder, progress)


def demo_step(out_dir: Path, design_path: Path, progress) -> dict:
    """The fabrication step of ``egg demo``: :func:`run_fab` into ``out_dir/fab/``, then the summary.

    ``out_dir`` is the demo's folder (it also holds design.json); the returned dict follows
    egg.demo: ``figures`` (a table), ``pictures`` (PNG paths relative to ``out_dir``) and links.
    """


    start = time.perf_counter()
    out_dir = Path(out_dir)
    fab_dir = out_dir / "fab"
    doc = run_fab(design_path, fab_dir, progress=progress)
    s = doc.summary
    rel = lambda p: str((fab_dir / p).relative_to(out_dir))  # noqa: E731
    return {
        "figures": {
            "lamella pieces / splice plates": f"{s['pieces']} / {s['splice_plates']}",
            "stock panels (area lower bound)": f"{s['stock_panels']} ({s['panels_lower_bound']})",
            "yield": f"{100 * s['yield']:.1f}%",
            "boards / pass-through segments": f"{s['boards']} / {s['segments']}",
            "PTFE stickers (= notches)": f"{doc.stickers} ({doc.notches})",
            "supports": len(doc.supports),
            "concrete (l)": round(s["concrete_volume_l"], 2),
            "laser time (min)": round(s["laser_time_min"], 1),
            "fab time (s)": round(time.perf_counter() - start, 2),
            "notes": "; ".join(doc.notes) or "none",
        },
        "pictures": [rel(p.png) for p in doc.panels] + [rel(sh.png) for sh in doc.sticker_sheets[:1]],
        "fabrication job": rel("job.json"),
        "cutting and assembly plan": rel(doc.plan),
        "bill of materials": rel(doc.bom),
    }
