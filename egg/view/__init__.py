"""``egg view``: one self-contained 3D page (HTML, three.js bundled) of a project folder's documents.

:func:`run_view` reads the folder (:mod:`egg.view.project`, through the contracts), builds the
scene as a plain dict (:func:`egg.view.scene.build_scene`, pure) and writes the page
(:func:`egg.view.page.page_html`). docs/view.md describes the layers and the page.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import EggFileError
from ..outputs import check_output, write_output
from ..progress import Progress, report
from .page import MARK, page_html
from .project import load_project, sim_distances
from .scene import build_scene

PAGE = "view.html"


def project_scene(folder: str | Path, *, max_faces: int = 6000) -> dict:
    """The scene dict of a project folder (see :func:`egg.view.scene.build_scene`)."""
    p = load_project(folder)
    dist = sim_distances(p.sim, p.surface) if p.sim is not None else None
    title = f"EGG: {Path(p.folder).resolve().name}"
    return build_scene(p.designs, p.surface, p.sim, dist, p.fab, p.report, title=title, notes=p.notes,
                       max_faces=max_faces)


def view_page(folder: str | Path, *, max_faces: int = 6000) -> str:
    """The page's HTML text for a project folder (one file, nothing fetched at view time)."""
    return page_html(project_scene(folder, max_faces=max_faces))


def run_view(folder: str | Path, out: str | Path | None = None, *, max_faces: int = 6000, force: bool = False,
             progress: Progress | None = None) -> Path:
    """Write the 3D page of ``folder`` to ``out`` (default ``folder/view.html``) and return its
    path. ``max_faces`` bounds the surface mesh shown (it is decimated to at most that many). An
    existing file at ``out`` that is not a page of this command is refused unless ``force``."""
    out = Path(out) if out is not None else Path(folder) / PAGE
    if out.is_file() and not force and MARK not in out.read_text(encoding="utf-8", errors="replace"):
        raise EggFileError(f"{out}: exists and is not a page of `egg view`; choose another --out or pass --force")
    check_output(out)
    report(progress, "view: reading the documents", 0, 2)
    text = view_page(folder, max_faces=max_faces)
    report(progress, "view: writing the page", 1, 2)
    path = write_output(out, text)
    report(progress, "view: writing the page", 2, 2)
    return path
