"""fab: fabrication planning for elastic geodesic grids (SCF 2020, Section 6 "Fabrication").

design.json (egg.design/1, metres) -> lamella drawings, grain-aligned nesting on panels,
pass-through segments for a laser bed smaller than the panel, PTFE notch stickers, concrete
support blocks with their moulds, the bill of materials, a printable plan and fab/job.json
(egg.fab/1, written through egg.contracts.fabjob).

The library call is :func:`run_fab` (lengths in METRES, like design.json). Inside this package
every length is in MILLIMETRES (the fabrication frame) and every angle in radians unless a name
says ``_deg``; the design is read through ``egg.contracts.design.read(path).mm()``.

    run          -> run_fab (the whole command as one call) and demo_step for egg demo
    presets      -> panel, hardware, foil and concrete presets from fab/data/*.toml
    geometry     -> the drawing primitives (circle, slot, polyline) and their discretisation
    labels       -> engraved text as outlines (matplotlib TextPath, never TEXT entities)
    lamellas     -> strip outline, holes, notch slots, splices, labels of every member
    nesting      -> grain-aligned strip ripping + 1D cutting stock
    segments     -> pass-through segments of the bed window along the feed
    job          -> a segment's vector job and its laser time (machines.timing, one process table)
    stickers     -> PTFE stickers per notch, nested on foil sheets
    supports     -> concrete blocks, moulds (STL), formwork (DXF), placement on site
    dxf, svg, previews -> file writers
    bom, plan    -> bill of materials, HTML plan
    pipeline     -> the whole plan as data (no files); outputs -> every file + job.json
    cli          -> ``egg fab`` (parses, calls run_fab, prints)
"""


def __getattr__(name: str):
    # lazy: ``egg --help`` imports fab.cli, which must not pull in numpy/shapely/matplotlib
    if name == "run_fab":
        from .run import run_fab

        return run_fab
    raise AttributeError(f"module 'fab' has no attribute {name!r}")
