"""Pictures of the trade-off of ``egg optimize``: the simulated deviation against the number of
supports (the Pareto front) and against alpha, the chosen design marked (matplotlib, PNG,
written atomically through :func:`egg.sim.pictures.save`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from .sim.pictures import save


def _axes(title: str, xlabel: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("simulated deviation (mm)")
    ax.grid(alpha=0.3)
    return fig, ax


def front_plot(points: list[dict], x: str, scale_x: float, xlabel: str, title: str, path, pareto: bool) -> Path:
    """NRMSE and max deviation (mm) of ``points`` over their ``x`` (times ``scale_x``), the chosen
    one ringed; with ``pareto`` the non-dominated points joined as the front."""
    fig, ax = _axes(title, xlabel)
    xs = [p[x] * scale_x for p in points]
    for key, style, label in (("nrmse", "o-", "NRMSE"), ("max", "s--", "max deviation")):
        ax.plot(xs, [1e3 * p[key] for p in points], style, alpha=0.8, label=label)
        if pareto:
            front = [p for p in points if p.get("pareto")]
            ax.plot([p[x] * scale_x for p in front], [1e3 * p[key] for p in front], "k:", lw=1,
                    label="Pareto front" if key == "nrmse" else None)
        for p in points:
            if p.get("chosen"):
                ax.plot([p[x] * scale_x], [1e3 * p[key]], "o", ms=14, mfc="none", mec="red", mew=2)
    ax.plot([], [], "o", ms=10, mfc="none", mec="red", mew=2, label="chosen design")
    ax.legend()
    return save(fig, path)


def front_pictures(trade: dict, goal: str, path_of: Callable[[str], Path]) -> dict[str, Path]:
    """front_supports.png and front_alpha.png of the fronts :func:`egg.optimize.fronts` made
    (``path_of(name)`` gives each file's path); a front with no point is not drawn."""
    files = {}
    if trade["supports"]:
        files["front_supports"] = front_plot(trade["supports"], "supports", 1.0, "number of supports (corners included)",
                                             f"deviation against supports (goal: {goal})",
                                             path_of("front_supports.png"), pareto=True)
    if trade["alpha"]:
        files["front_alpha"] = front_plot(trade["alpha"], "alpha", 180.0 / math.pi, "alpha (deg)",
                                          "deviation against alpha (chosen spacing and supports)",
                                          path_of("front_alpha.png"), pareto=False)
    return files
