"""A printable ChArUco calibration board (OpenCV's CharucoBoard, DICT_5X5_100 markers).

The board's markers come from another dictionary than the node tags (AprilTag 36h11), so a
calibration photo never yields node tags and vice versa. The spec is saved next to the PDF as
``<stem>.json`` so `egg deploy calibrate --board` rebuilds exactly the printed board; after
printing, measure a square and pass its real side with ``--square`` if the printer scaled it.
"""

from __future__ import annotations

from pathlib import Path

from egg.contracts import tags as tags_contract
from egg.contracts.tags import BoardSpec
from egg.errors import EggValueError
from egg.outputs import is_special, write_output_json

from .sheets import new_page, save_pages, scale_bar


def make_board(spec: BoardSpec):
    """The ``cv2.aruco.CharucoBoard`` of ``spec``."""
    import cv2

    spec = tags_contract.board_from_dict(spec.to_dict(), "the board")  # the contract's checks
    if not hasattr(cv2.aruco, spec.dictionary):
        raise EggValueError(f"unknown OpenCV dictionary {spec.dictionary!r}; use e.g. DICT_5X5_100")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square, spec.marker, d)


def board_image(spec: BoardSpec, px_per_square: int = 120):
    """The board as a uint8 image (white = 255), ``px_per_square`` pixels per square."""
    return make_board(spec).generateImage((spec.squares_x * px_per_square, spec.squares_y * px_per_square),
                                          marginSize=0, borderBits=1)


def write_board_pages(spec: BoardSpec, out_pdf: str | Path, force: bool = False) -> list[Path]:
    """A4 landscape PDF + PNG at true scale, and ``<stem>.json`` with the spec (``egg.board/1``).
    An existing .json that is not a board spec is replaced only with ``force``. Returns the
    paths, the spec last (into a special file only the PDF)."""
    w_mm, h_mm = 297.0, 210.0
    bw, bh = spec.squares_x * spec.square * 1000, spec.squares_y * spec.square * 1000
    if bw > w_mm - 20 or bh > h_mm - 30:
        raise EggValueError(f"a {bw:.0f} x {bh:.0f} mm board does not fit on A4; use fewer or smaller squares")
    fig, ax = new_page((w_mm, h_mm))
    x0, y0 = (w_mm - bw) / 2, 10.0
    ax.imshow(board_image(spec), cmap="gray", vmin=0, vmax=255, interpolation="nearest",
              extent=[x0, x0 + bw, y0 + bh, y0])
    ax.text(x0, y0 + bh + 8, f"EGG ChArUco calibration board: {spec.squares_x} x {spec.squares_y} squares of "
            f"{spec.square * 1000:.1f} mm, markers {spec.marker * 1000:.1f} mm, {spec.dictionary}. Glue flat on "
            "a rigid board; photograph it 10-20 times from different angles, filling the frame.", fontsize=7)
    scale_bar(ax, x0, y0 + bh + 16)
    out_pdf = Path(out_pdf)
    paths = save_pages([fig], out_pdf)
    if not is_special(out_pdf):
        paths.append(write_output_json(out_pdf.with_suffix(".json"), spec.to_dict(), force=force))
    return paths
