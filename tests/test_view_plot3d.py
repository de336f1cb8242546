"""Equal axis scales in the static 3D pictures (issue 17, item 4): a unit of length is drawn as
long along x, y and z (measured on the rendered axes' box), and short axes get fewer ticks."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from egg.plot3d import equal_axes  # noqa: E402


def test_equal_axes_gives_one_scale_on_all_three_axes():
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    t = np.linspace(0, 1, 50)
    ax.plot(0.85 * t, 0.57 * t**2, 0.15 * np.sin(3 * t))
    equal_axes(ax)
    fig.canvas.draw()
    ranges = np.array([abs(np.subtract(*lim)) for lim in (ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d())])
    box = np.array(ax.get_box_aspect())
    scale = box / ranges
    assert np.allclose(scale, scale[0], rtol=1e-6)
    zticks = [z for z in ax.get_zticks() if ax.get_zlim3d()[0] <= z <= ax.get_zlim3d()[1]]
    xticks = [x for x in ax.get_xticks() if ax.get_xlim3d()[0] <= x <= ax.get_xlim3d()[1]]
    assert 2 <= len(zticks) < len(xticks)
    plt.close(fig)
