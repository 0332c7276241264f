"""Figure of a NSGA-II Pareto set (:class:`parawrist.optimize.ParetoResult`).

Two panels: pointing coverage (sr) against dexterity, and coverage against
size deviation (cm), each member coloured by its platform twist delta (deg);
optional reference designs (e.g. the paper's presets) as labelled crosses.
Uses matplotlib's object API (no pyplot, no global backend state).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._io import atomic_open

__all__ = ["plot_pareto"]


def plot_pareto(result: Any, path: str, *, reference: dict | None = None, dpi: int = 120) -> str:
    """Write the Pareto-front figure of ``result`` to ``path`` (PNG, atomically); return ``path``.

    Parameters
    ----------
    result : ParetoResult
    path : str
        Output file (``.png``).
    reference : dict, optional
        ``{name: {"coverage_sr": .., "dexterity": .., "size_deviation_m": ..}}`` drawn as crosses.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.5, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    cov = np.asarray(result.coverage)
    dex = np.asarray(result.dexterity)
    size_cm = 100.0 * np.asarray(result.size_deviation)
    delta_deg = np.degrees(np.asarray(result.x)[:, 3]) if len(cov) else np.zeros(0)
    lim = max(1.0, float(np.max(np.abs(delta_deg)))) if len(cov) else 60.0
    kw = dict(c=delta_deg, cmap="coolwarm", vmin=-lim, vmax=lim, s=28, edgecolors="k", linewidths=0.4)
    sc = ax1.scatter(cov, dex, **kw)
    ax2.scatter(cov, size_cm, **kw)
    for name, ref in (reference or {}).items():
        for ax, y in ((ax1, ref["dexterity"]), (ax2, 100.0 * ref["size_deviation_m"])):
            ax.scatter([ref["coverage_sr"]], [y], marker="x", c="k", s=50)
            ax.annotate(name, (ref["coverage_sr"], y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax1.set_xlabel("pointing coverage (sr)")
    ax1.set_ylabel("dexterity (mean inverse condition)")
    ax2.set_xlabel("pointing coverage (sr)")
    ax2.set_ylabel("size deviation from (h_d, r_bd, r_pd) (cm)")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    cb = fig.colorbar(sc, ax=[ax1, ax2], shrink=0.9)
    cb.set_label("platform twist delta (deg)")
    fig.suptitle(f"NSGA-II Pareto set: {len(cov)} designs (seed {result.seed}, {result.generations} generations "
                 f"of {result.pop_size}, {np.degrees(result.grid_step):g} deg grid)", fontsize=10)

    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, dpi=dpi, format="png")
    return path
