"""``egg fab``: parse the flags, call :func:`fab.run.run_fab`, print the summary.

    egg fab design.json --out fab/ [--stock ID | --material ID] [--panel 2500x1250mm]
        [--bed 1000x500mm] [--kerf 0.2mm] [--overlap 20mm] [--spacing 2mm] [--tab 1mm]

Lengths take a unit; a bare number is millimetres (egg.units). The library call takes metres.
"""

from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    from egg.units import LENGTH_HELP

    p = subparsers.add_parser("fab", help="fabrication files (DXF/SVG/STL/CSV/HTML, machine jobs) from design.json",
                              description="Lamella drawings, grain-aligned nesting, pass-through segments, PTFE stickers, "
                              f"support moulds, bill of materials and plan. Lengths: {LENGTH_HELP}.")
    p.add_argument("design", type=Path, help="design.json written by egg layout")
    p.add_argument("--out", type=Path, default=Path("fab"), help="output folder (default fab/)")
    p.add_argument("--stock", default=None, metavar="ID",
                   help="panel preset of fab/data/panels.toml to cut, used as given even if its thickness differs from "
                        "the design's (default: the preset of the design's material and thickness; none is an error)")
    p.add_argument("--material", default=None, metavar="ID",
                   help="panel preset of fab/data/panels.toml; must match the design's lamella thickness")
    p.add_argument("--panel", default=None, metavar="LENGTHxWIDTH",
                   help="stock panel LENGTHxWIDTH, grain along LENGTH (default from the preset, e.g. 2500x1250mm)")
    p.add_argument("--bed", default="1000x500mm", metavar="WIDTHxDEPTH",
                   help="laser bed WIDTHxDEPTH; the panel feeds along DEPTH (default 1000x500mm)")
    p.add_argument("--kerf", default="0.2mm", help="laser kerf (default 0.2mm)")
    p.add_argument("--overlap", default="20mm", help="overlap band between segments (default 20mm)")
    p.add_argument("--spacing", default="2mm", help="gap between parts besides the kerf, > 0 (default 2mm)")
    p.add_argument("--tab", default="1mm", help="bridge width on outlines, 0 for none (default 1mm)")
    p.add_argument("--end-allowance", default="15mm", help="extra strip length at both member ends (default 15mm)")
    p.add_argument("--common-line", action="store_true", help="cut shared edges of neighbouring parts once (parts a kerf apart)")
    p.add_argument("--cross-grain", action="store_true", help="lay lamellas across the face grain (needs --allow-cross-grain)")
    p.add_argument("--allow-cross-grain", action="store_true", help="accept lamellas across the grain (about 1/5 of the stiffness)")
    p.set_defaults(func=handle)


def _length(text: str, flag: str) -> float:
    """A length flag in metres; a bad value names the flag."""
    from egg.errors import EggValueError
    from egg.units import parse_length

    try:
        return parse_length(text)
    except EggValueError as exc:
        raise EggValueError(f"{flag}: {exc}") from None


def _size(text: str, flag: str, form: str) -> tuple[float, float]:
    """``AxB`` with units in metres; the message names the flag's own form (``LENGTHxWIDTH``...)."""
    from egg.errors import EggValueError
    from egg.units import parse_size

    try:
        return parse_size(text, flag)
    except EggValueError as exc:
        raise EggValueError(f"{flag}: {str(exc).replace('LENGTHxWIDTH', form)}") from None


def handle(args) -> int:
    import sys

    from egg.progress import stderr_progress

    from .run import run_fab

    doc = run_fab(
        args.design, args.out, material=args.material, stock=args.stock,
        panel=_size(args.panel, "--panel", "LENGTHxWIDTH") if args.panel else None,
        bed=_size(args.bed, "--bed", "WIDTHxDEPTH"), kerf=_length(args.kerf, "--kerf"),
        overlap=_length(args.overlap, "--overlap"), spacing=_length(args.spacing, "--spacing"),
        end_allowance=_length(args.end_allowance, "--end-allowance"), tab=_length(args.tab, "--tab"),
        common_line=args.common_line, cross_grain=args.cross_grain, allow_cross_grain=args.allow_cross_grain,
        progress=stderr_progress(sys.stderr))
    s = doc.summary
    print(f"egg fab: {s['pieces']} lamella pieces on {s['boards']} boards from {s['stock_panels']} panel(s) "
          f"(yield {100 * s['yield']:.1f}%), {s['segments']} segments, {s['laser_time_min']:.1f} min of laser time, "
          f"{doc.stickers} stickers, {len(doc.supports)} supports -> {args.out}/job.json", file=sys.stdout)
    for n in doc.notes:
        print(f"egg fab: note: {n}", file=sys.stderr)
    return 0


def demo_step(out_dir: Path, design_path: Path, progress) -> dict:
    """The fabrication step of ``egg demo`` (:func:`fab.run.demo_step`)."""
    from .run import demo_step as step

    return step(out_dir, design_path, progress)
