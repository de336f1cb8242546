"""fab: fabrication planning for elastic geodesic grids (SCF 2020, Section 6 "Fabrication").

design.json (egg.design/1, metres) -> lamella drawings, grain-aligned nesting on panels,
pass-through segments for a laser bed smaller than the panel, PTFE notch stickers, concrete
support blocks with their moulds, the bill of materials, a printable plan and fab/job.json.

Inside this package every length is in MILLIMETRES (the fabrication frame) and every angle in
radians unless a name says ``_deg``; :mod:`fab.design_input` converts the design's metres once.

    design_input -> read and check design.json, convert to mm dataclasses
    presets      -> panel, hardware, foil and concrete presets from fab/data/*.toml
    geometry     -> the drawing primitives (circle, slot, polyline) and their discretisation
    labels       -> engraved text as outlines (matplotlib TextPath, never TEXT entities)
    lamellas     -> strip outline, holes, notch slots, splices, labels of every member
    nesting      -> grain-aligned strip ripping + 1D cutting stock
    segments     -> pass-through segments of the bed window along the feed
    stickers     -> PTFE stickers per notch, nested on foil sheets
    supports     -> concrete blocks, moulds (STL) and formwork (DXF)
    dxf, svg, previews -> file writers
    bom, plan, job -> bill of materials, HTML plan, vector jobs and the egg.fab/1 names
    pipeline     -> the whole plan as data (no files); outputs -> every file + job.json
    synthetic    -> small hand-built designs for tests and benchmarks
    cli          -> ``egg fab`` and ``demo_step`` for ``egg demo``
"""
