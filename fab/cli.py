"""``egg fab``: fabrication files from design.json (a thin layer over :mod:`fab.pipeline`).

    egg fab design.json --out fab/ [--material poplar-plywood-3mm] [--panel 2500x1250mm]
        [--bed 1000x500mm] [--kerf 0.2mm] [--overlap 20mm]

Everything is validated and computed first and written into a temporary folder next to
``--out``, which then replaces ``--out`` in one rename: bad input writes nothing.
"""

from __future__ import annotations

import re
from pathlib import Path

SIZE = re.compile(r"^\s*([0-9.eE+-]+)\s*([a-z]*)\s*[xX*]\s*([0-9.eE+-]+)\s*([a-z]*)\s*$")


def parse_size_mm(text: str, what: str) -> tuple[float, float]:
    """``"2500x1250mm"`` -> (2500.0, 1250.0) in mm; a unit on either number applies to both."""
    from egg.errors import EggValueError
    from egg.units import parse_length

    m = SIZE.match(str(text))
    if not m:
        raise EggValueError(f"cannot read {what} {text!r}; write it as WIDTHxDEPTH with a unit, e.g. 1000x500mm")
    a, ua, b, ub = m.groups()
    unit = ub or ua or "mm"
    return parse_length(a + (ua or unit)) * 1000.0, parse_length(b + unit) * 1000.0


def _mm(text: str) -> float:
    from egg.units import parse_length

    return parse_length(text, default_unit="mm") * 1000.0


def register(subparsers) -> None:
    p = subparsers.add_parser("fab", help="fabrication files (DXF/SVG/STL/CSV/HTML, machine jobs) from design.json",
                              description="Lamella drawings, grain-aligned nesting, pass-through segments, PTFE stickers, "
                              "support moulds, bill of materials and plan. Lengths without a unit are millimetres.")
    p.add_argument("design", type=Path, help="design.json written by egg layout")
    p.add_argument("--out", type=Path, default=Path("fab"), help="output folder (default fab/); replaced as a whole")
    p.add_argument("--material", default=None, help="panel preset from fab/data/panels.toml (default: matches the design, else poplar-plywood-3mm)")
    p.add_argument("--panel", default=None, help="stock panel LENGTHxWIDTH, grain along LENGTH (default from the preset, e.g. 2500x1250mm)")
    p.add_argument("--bed", default="1000x500mm", help="laser bed WIDTHxDEPTH; the panel feeds along DEPTH (default 1000x500mm)")
    p.add_argument("--kerf", default="0.2mm", help="laser kerf (default 0.2mm)")
    p.add_argument("--overlap", default="20mm", help="overlap band between segments (default 20mm)")
    p.add_argument("--spacing", default="2mm", help="extra gap between parts besides the kerf (default 2mm)")
    p.add_argument("--tab", default="1mm", help="bridge width on outlines, 0 for none (default 1mm)")
    p.add_argument("--end-allowance", default="15mm", help="extra strip length at both member ends (default 15mm)")
    p.add_argument("--common-line", action="store_true", help="cut shared edges of neighbouring parts once (parts a kerf apart)")
    p.add_argument("--cross-grain", action="store_true", help="lay lamellas across the face grain (needs --allow-cross-grain)")
    p.add_argument("--allow-cross-grain", action="store_true", help="accept lamellas across the grain (about 1/5 of the stiffness)")
    p.set_defaults(func=handle)


def options_from_args(args):
    from .pipeline import FabOptions

    return FabOptions(
        material=args.material, panel=parse_size_mm(args.panel, "--panel") if args.panel else None,
        bed=parse_size_mm(args.bed, "--bed"), kerf=_mm(args.kerf), overlap=_mm(args.overlap), spacing=_mm(args.spacing),
        tab=_mm(args.tab), end_allowance=_mm(args.end_allowance), cross_grain=args.cross_grain,
        common_line=args.common_line,
        allow_cross_grain=args.allow_cross_grain)


def run(design_path: Path, out: Path, options, progress=None) -> dict:
    """Plan and write everything; ``out`` is replaced only when all files are written."""
    import shutil
    import tempfile

    from . import design_input, outputs, pipeline

    design = design_input.load(design_path)
    fp = pipeline.plan(design, options, progress)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        doc = outputs.write(fp, tmp, progress)
        old = None
        if out.exists():
            old = out.parent / f".{out.name}.old-{tmp.name[-8:]}"
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return doc


def handle(args) -> int:
    import sys

    from egg.progress import stderr_progress

    doc = run(args.design, args.out, options_from_args(args), stderr_progress(sys.stderr))
    s = doc["summary"]
    print(f"egg fab: {s['pieces']} lamella pieces on {s['boards']} boards from {s['stock_panels']} panel(s) "
          f"(yield {100 * s['yield']:.1f}%), {s['segments']} segments, {doc['stickers']} stickers, "
          f"{len(doc['supports'])} supports -> {args.out}/job.json", file=sys.stdout)
    for n in doc["notes"]:
        print(f"egg fab: note: {n}", file=sys.stderr)
    return 0


def demo_step(out_dir: Path, design_path: Path, progress) -> dict:
    """The fabrication step of ``egg demo``: writes ``out_dir/fab/`` and returns the summary entry.

    ``out_dir`` is the demo's folder (it also holds design.json); the returned dict follows
    egg.demo: ``figures`` (a table), ``pictures`` (PNG paths relative to ``out_dir``) and links.
    """
    import time

    from .pipeline import FabOptions

    start = time.perf_counter()
    out_dir = Path(out_dir)
    fab_dir = out_dir / "fab"
    doc = run(Path(design_path), fab_dir, FabOptions(), progress)
    s = doc["summary"]
    rel = lambda p: str((fab_dir / p).relative_to(out_dir))  # noqa: E731
    return {
        "figures": {
            "lamella pieces / splice plates": f"{s['pieces']} / {s['splice_plates']}",
            "stock panels (area lower bound)": f"{s['stock_panels']} ({s['panels_lower_bound']})",
            "yield": f"{100 * s['yield']:.1f}%",
            "boards / pass-through segments": f"{s['boards']} / {s['segments']}",
            "PTFE stickers (= notches)": f"{doc['stickers']} ({doc['notches']})",
            "supports": len(doc["supports"]),
            "concrete (l)": round(s["concrete_volume_l"], 2),
            "laser time (min)": round(s["laser_time_min"], 1),
            "fab time (s)": round(time.perf_counter() - start, 2),
            "notes": "; ".join(doc["notes"]) or "none",
        },
        "pictures": [rel(p["png"]) for p in doc["panels"]] + [rel(sh["png"]) for sh in doc["sticker_sheets"][:1]],
        "fabrication job": rel("job.json"),
        "cutting and assembly plan": rel("plan.html"),
        "bill of materials": rel("bom.csv"),
    }
