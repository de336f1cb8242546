"""Equal axis scales for the static 3D pictures (matplotlib), so that a metre is as long along
x, y and z and a flat grid looks flat, with fewer ticks on the short axes so that their labels
do not overlap (issue 17, item 4)."""

from __future__ import annotations


def equal_axes(ax, ticks: int = 6) -> None:
    """Give the 3D axes ``ax`` (an ``Axes3D``, after plotting) equal scales: the box's sides
    become proportional to the data ranges (``set_aspect("equal")``), and an axis of range r gets
    about ``ticks * r / r_max`` (at least 2) tick intervals; axis names sit clear of the ticks."""
    from matplotlib.ticker import MaxNLocator

    ax.set_aspect("equal")
    ranges = [abs(hi - lo) for lo, hi in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())]
    top = max(ranges) or 1.0
    for axis, r in zip((ax.xaxis, ax.yaxis, ax.zaxis), ranges):
        axis.set_major_locator(MaxNLocator(nbins=max(2, round(ticks * r / top))))
        axis.labelpad = max(axis.labelpad, 12)  # the axis name clear of its tick labels
