"""True-scale printable pages with matplotlib (PDF, several pages, and one PNG per page).

A page is an axes spanning the whole figure with millimetre coordinates (origin top-left, y
down), so an image placed with ``extent`` in mm prints at exactly that size when the PDF is
printed at 100 %. Every page carries a 100 mm scale bar to check the print.
"""

from __future__ import annotations

import io
from pathlib import Path

from egg.outputs import is_special, write_output

A4 = (210.0, 297.0)  # mm, portrait


def new_page(size_mm=A4):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = size_mm
    fig = plt.figure(figsize=(w / 25.4, h / 25.4))
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.axis("off")
    return fig, ax


def scale_bar(ax, x: float, y: float, length_mm: float = 100.0) -> None:
    """A bar of ``length_mm`` with 10 mm ticks at (x, y) mm and the instruction to check it."""
    ax.plot([x, x + length_mm], [y, y], color="k", lw=1.2)
    for k in range(int(length_mm // 10) + 1):
        tick = 3 if k % 5 == 0 else 1.5
        ax.plot([x + 10 * k, x + 10 * k], [y, y - tick], color="k", lw=0.8)
    ax.text(x + length_mm + 3, y, f"{length_mm:.0f} mm: measure this bar; print at 100 % (no fit-to-page)",
            fontsize=7, va="center")


def save_pages(figures, out_pdf: str | Path, dpi: int = 300) -> list[Path]:
    """Write all pages into ``out_pdf`` and ``<stem>_p<k>.png`` beside it (through
    :func:`egg.outputs.write_output`); returns the paths written. Into a special file (``-``,
    ``/dev/null``, a FIFO) only the PDF is written: there is no folder to put PNG pages beside it."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_pdf import PdfPages

    out_pdf = Path(out_pdf)
    buf = io.BytesIO()
    with PdfPages(buf) as pdf:
        for fig in figures:
            pdf.savefig(fig)
    paths = [write_output(out_pdf, buf.getvalue())]
    for k, fig in enumerate(figures, start=1):
        if not is_special(out_pdf):
            png = io.BytesIO()
            fig.savefig(png, format="png", dpi=dpi)
            paths.append(write_output(out_pdf.with_name(f"{out_pdf.stem}_p{k}.png"), png.getvalue()))
        plt.close(fig)
    return paths
