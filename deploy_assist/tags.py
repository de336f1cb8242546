"""Printable AprilTag 36h11 sheets at true scale, the tag id map, and tag size advice.

One tag per connection node, by default tag id = connection id (36h11 has 587 ids, 0..586).
Each tag is printed with its black square of side ``tag_size`` (the size passed to
`egg deploy check --tag-size`), a white quiet zone of ``quiet_bits`` cells around it (the
detector needs it), a thin grey cutting line, and its label. Every page has a 100 mm scale bar.

Size rule: a tag needs roughly 40 px across in the photo to be found and measured well. With
focal length f_px = (W / 2) / tan(hfov / 2) for an image W px wide, a tag of side s at distance
Z spans f_px s / Z px, so s >= 40 Z / f_px.
"""

from __future__ import annotations

import math
from pathlib import Path

from egg import __version__
from egg.errors import EggValueError
from egg.files import write_json

from .sheets import A4, new_page, save_pages, scale_bar

N_TAGS_36H11 = 587
MIN_TAG_PX = 40


def focal_px(width_px: int, hfov: float) -> float:
    """Focal length in pixels from image width (px) and horizontal field of view (rad)."""
    return width_px / 2 / math.tan(hfov / 2)


def tag_pixels(tag_size: float, distance: float, width_px: int, hfov: float) -> float:
    """Side in pixels of a tag of ``tag_size`` m seen face-on from ``distance`` m."""
    return focal_px(width_px, hfov) * tag_size / distance


def recommend_tag_size(distance: float, width_px: int = 4000, hfov: float = math.radians(69.0),
                       min_px: float = MIN_TAG_PX, step: float = 0.005) -> float:
    """The smallest tag side (m, rounded up to ``step``) that spans ``min_px`` at ``distance``."""
    if distance <= 0 or width_px <= 0:
        raise EggValueError("distance and resolution must be positive, e.g. --distance 3m --resolution 4000x3000")
    s = min_px * distance / focal_px(width_px, hfov)
    return math.ceil(s / step - 1e-9) * step


def tag_map(design: dict) -> dict[int, int]:
    """Connection id -> tag id (identity), checked against the 36h11 family size."""
    ids = [int(c["id"]) for c in design.get("connections", [])]
    if not ids:
        raise EggValueError("the design has no connections; regenerate it with `egg layout`")
    if max(ids) >= N_TAGS_36H11 or min(ids) < 0:
        raise EggValueError(f"connection ids run to {max(ids)} but tag36h11 has only {N_TAGS_36H11} tags (0..586); "
                            "split the grid into modules and print one sheet set per module")
    return {c: c for c in ids}


def write_tag_sheets(design: dict, tag_size: float, out_pdf: str | Path, *, quiet_bits: int = 2,
                     page_mm=A4, margin_mm: float = 12.0, design_ref: dict | None = None) -> list[Path]:
    """Write the PDF (+ one PNG per page) and ``<stem>.json`` (the id map). Returns the paths."""
    import cv2

    if not 0.005 <= tag_size <= 0.5:
        raise EggValueError(f"tag size {tag_size * 1000:.1f} mm is implausible; pass the black square's side, e.g. --size 40mm")
    mapping = tag_map(design)
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    s = tag_size * 1000
    full = s * (8 + 2 * quiet_bits) / 8
    label_h = 6.0
    cell_w, cell_h = full + 4, full + label_h + 4
    w, h = page_mm
    cols = max(1, int((w - 2 * margin_mm) // cell_w))
    rows = max(1, int((h - 2 * margin_mm - 14) // cell_h))
    if full > w - 2 * margin_mm or full + label_h > h - 2 * margin_mm - 14:
        raise EggValueError(f"a {s:.0f} mm tag does not fit on the page; use a smaller --size")
    items = sorted(mapping.items())
    per_page = cols * rows
    figures = []
    for p in range(0, len(items), per_page):
        fig, ax = new_page(page_mm)
        for k, (conn, tag) in enumerate(items[p:p + per_page]):
            r, c = divmod(k, cols)
            x0 = margin_mm + c * cell_w + 2
            y0 = margin_mm + r * cell_h + 2
            img = cv2.aruco.generateImageMarker(dictionary, tag, 8 * 10, borderBits=1)
            pad = quiet_bits * 10
            img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
            ax.imshow(img, cmap="gray", vmin=0, vmax=255, interpolation="nearest",
                      extent=[x0, x0 + full, y0 + full, y0])
            ax.add_patch(_rect(x0, y0, full, full))
            ax.text(x0 + full / 2, y0 + full + 3.5, f"node {conn}  (tag {tag})", ha="center", va="center", fontsize=7)
        ax.text(margin_mm, h - margin_mm + 4, f"EGG deployment tags, tag36h11, black square {s:.1f} mm; "
                f"page {p // per_page + 1}; stick each tag centred on its node, printed side up", fontsize=6)
        scale_bar(ax, margin_mm, h - margin_mm - 4)
        figures.append(fig)
    out_pdf = Path(out_pdf)
    paths = save_pages(figures, out_pdf)
    doc = {"schema": "egg.tags/1", "version": __version__, "family": "tag36h11", "tag_size": tag_size,
           "quiet_bits": quiet_bits, "design": design_ref, "tags": {str(c): t for c, t in mapping.items()}}
    paths.append(write_json(out_pdf.with_suffix(".json"), doc))
    return paths


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, ec="0.6", lw=0.3, ls="--")


def side_px_table(tag_size: float, width_px: int, hfov: float, distances=(1.0, 2.0, 3.0, 4.0, 5.0)) -> list[tuple[float, float]]:
    """(distance m, tag side px) for a quick printout."""
    return [(d, tag_pixels(tag_size, d, width_px, hfov)) for d in distances]


__all__ = ["recommend_tag_size", "tag_pixels", "focal_px", "tag_map", "write_tag_sheets", "side_px_table"]
