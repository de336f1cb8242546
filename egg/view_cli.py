"""``egg view FOLDER``: the 3D page of a project folder (a thin layer over :func:`egg.view.run_view`)."""

from __future__ import annotations

import sys
from pathlib import Path

from .units import count_arg


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view", help="write one self-contained 3D page (HTML) of a project folder's documents",
        description="Read design.json and, when they are there, the simulation (sim.json), the fab job "
        "(fab/job.json) and the deployment report (report.json) of FOLDER, and write one HTML page that "
        "shows them in 3D with switchable layers. The page needs no network (three.js is inside it) and "
        "works on a tablet (touch: one finger turns, two fingers zoom and pan).")
    p.add_argument("folder", type=Path, help="the project folder (the one holding design.json)")
    p.add_argument("--out", type=Path, default=None, help="the page to write (default FOLDER/view.html)")
    p.add_argument("--max-faces", type=count_arg(100, kind="--max-faces"), default=6000,
                   help="the surface mesh is decimated to at most this many triangles (default 6000)")
    p.add_argument("--force", action="store_true", help="replace an existing file at --out that is not a view page")
    p.set_defaults(func=cmd_view)


def cmd_view(args) -> int:
    from .progress import stderr_progress
    from .view import run_view

    path = run_view(args.folder, args.out, max_faces=args.max_faces, force=args.force, progress=stderr_progress())
    # the page itself may be on standard output (--out -): the summary line goes to stderr then
    print(f"{path}: 3D view of {args.folder}", file=sys.stderr if str(path) == "-" else sys.stdout)
    return 0
