"""Printable AprilTag sheets at true scale, the tag id map, and tag size advice.

One tag per connection node of the family :data:`egg.contracts.tags.DEFAULT_FAMILY` (tag36h11:
587 ids, 0..586), by default tag id = connection id. The id map is written through the
contract :mod:`egg.contracts.tags` (``egg.tags/1``).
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

from egg.contracts.camera import NOMINAL_HFOV, focal_px
from egg.contracts.design import Design
from egg.contracts.tags import DEFAULT_FAMILY, TagFamily, TagMap
from egg.errors import EggValueError
from egg.outputs import is_special, write_output_json

from .sheets import A4, new_page, save_pages, scale_bar

#: a tag needs about this many pixels across in a photo to be found and measured well
MIN_TAG_PX = 40
#: printable black-square sides (m): smaller tags do not print crisply, larger do not fit A4
TAG_SIZE_RANGE = (0.005, 0.5)


def tag_pixels(tag_size: float, distance: float, width_px: int, hfov: float) -> float:
    """Side in pixels of a tag of ``tag_size`` m seen face-on from ``distance`` m."""
    return focal_px(width_px, hfov) * tag_size / distance


def recommend_tag_size(distance: float, width_px: int = 4000, hfov: float = NOMINAL_HFOV,
                       min_px: float = MIN_TAG_PX, step: float = 0.005) -> float:
    """The smallest tag side (m, rounded up to ``step``) that spans ``min_px`` at ``distance``."""
    if distance <= 0 or width_px <= 0:
        raise EggValueError("distance and resolution must be positive, e.g. --distance 3m --resolution 4000x3000")
    s = min_px * distance / focal_px(width_px, hfov)
    return math.ceil(s / step - 1e-9) * step


def tag_image(tag_id: int, quiet_bits: int = 2, bit_px: int = 10, family: TagFamily = DEFAULT_FAMILY):
    """A tag as printed: uint8 image (255 = white), ``bit_px`` pixels per bit cell, the black
    square of ``family.bits`` cells plus a white quiet zone of ``quiet_bits`` cells around it."""
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, family.opencv))
    img = cv2.aruco.generateImageMarker(dictionary, int(tag_id), family.bits * bit_px, borderBits=1)
    pad = quiet_bits * bit_px
    return cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)


def tag_map(design: Design, family: TagFamily = DEFAULT_FAMILY) -> dict[int, int]:
    """Connection id -> tag id (identity), checked against the family's size."""
    ids = [c.id for c in design.connections]
    if not ids:
        raise EggValueError("the design has no connections; regenerate it with `egg layout`")
    if max(ids) >= family.ids or min(ids) < 0:
        raise EggValueError(f"connection ids run to {max(ids)} but {family.name} has only {family.ids} tags "
                            f"(0..{family.ids - 1}); split the grid into modules and print one sheet set per module")
    return {c: c for c in ids}


def write_tag_sheets(design: Design, tag_size: float, out_pdf: str | Path, *, quiet_bits: int = 2,
                     page_mm=A4, margin_mm: float = 12.0, family: TagFamily = DEFAULT_FAMILY,
                     force: bool = False) -> tuple[TagMap, list[Path]]:
    """Write the PDF (+ one PNG per page) and ``<stem>.json`` (the id map, ``egg.tags/1``; an
    existing file that is not a tag map is replaced only with ``force``). ``tag_size`` is the
    black square's side in metres. Returns the tag map and the paths written (the id map last;
    into a special file only the PDF)."""
    lo, hi = TAG_SIZE_RANGE
    if not lo <= tag_size <= hi:
        raise EggValueError(f"tag size {tag_size * 1000:.1f} mm is implausible; pass the black square's side, "
                            f"{lo * 1000:g}..{hi * 1000:g} mm, e.g. --size 40mm")
    mapping = tag_map(design, family)
    s = tag_size * 1000
    full = s * (family.bits + 2 * quiet_bits) / family.bits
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
            img = tag_image(tag, quiet_bits, 10, family)
            ax.imshow(img, cmap="gray", vmin=0, vmax=255, interpolation="nearest",
                      extent=[x0, x0 + full, y0 + full, y0])
            ax.add_patch(_rect(x0, y0, full, full))
            ax.text(x0 + full / 2, y0 + full + 3.5, f"node {conn}  (tag {tag})", ha="center", va="center", fontsize=7)
        ax.text(margin_mm, h - margin_mm + 4, f"EGG deployment tags, {family.name}, black square {s:.1f} mm; "
                f"page {p // per_page + 1}; stick each tag centred on its node, printed side up", fontsize=6)
        scale_bar(ax, margin_mm, h - margin_mm - 4)
        figures.append(fig)
    out_pdf = Path(out_pdf)
    paths = save_pages(figures, out_pdf)
    ref = design.source if design.source is not None and design.source.sha256 else None
    doc = TagMap(mapping, family.name, tag_size, quiet_bits, ref)
    if not is_special(out_pdf):
        paths.append(write_output_json(out_pdf.with_suffix(".json"), doc.to_dict(), force=force))
    return doc, paths


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, ec="0.6", lw=0.3, ls="--")


__all__ = ["recommend_tag_size", "tag_pixels", "tag_map", "write_tag_sheets"]
