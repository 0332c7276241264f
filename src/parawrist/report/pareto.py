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

__all__ = ["plot_pareto", "plot_convergence"]


def plot_pareto(result: Any, path: str, *, reference: dict | None = None, best: int | None = None,
                dpi: int = 120) -> str:
    """Write the Pareto-front figure of ``result`` to ``path`` (PNG, atomically); return ``path``.

    Parameters
    ----------
    result : ParetoResult
    path : str
        Output file (``.png``).
    reference : dict, optional
        ``{name: {"coverage_sr": .., "dexterity": .., "size_deviation_m": ..}}`` drawn as crosses.
    best : int, optional
        Index of the member reported as the best (ringed and labelled; default: the highest Eq. 3
        fitness, ``result.eq3_fitness``, when the result has it).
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
    if best is None and len(cov) and getattr(result, "eq3_fitness", None) is not None:
        best = int(np.argmax(np.asarray(result.eq3_fitness)))
    if best is not None:
        for ax, y in ((ax1, dex[best]), (ax2, size_cm[best])):
            ax.scatter([cov[best]], [y], marker="o", s=170, facecolors="none", edgecolors="gold", linewidths=2.2,
                       zorder=5)
            ax.annotate("reported best\n(highest Eq. 3)", (cov[best], y), textcoords="offset points", xytext=(8, -18),
                        fontsize=8, color="0.2")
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


def plot_convergence(history: Any, path: str, *, reference: dict | None = None, title: str = "GA convergence",
                     dpi: int = 120) -> str:
    """Write the convergence figure of a GA run: the best Eq. 3 fitness per generation (PNG, atomically).

    Parameters
    ----------
    history : (generations,) best fitness after each generation
    path : str
    reference : dict, optional
        ``{name: fitness}`` drawn as horizontal lines (e.g. the paper's designs under the same evaluation).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h = np.asarray(history, dtype=np.float64).ravel()
    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    gens = np.arange(1, h.size + 1)
    ax.plot(gens, h, marker="o", ms=3, lw=1.4, color="tab:blue", label="best so far")
    styles = ("--", ":", "-.")
    for k, (name, v) in enumerate((reference or {}).items()):
        ax.axhline(float(v), color="0.35", ls=styles[k % 3], lw=1.0, label=f"{name} ({float(v):.1f})")
    if h.size:
        ax.annotate(f"{h[-1]:.1f}", (gens[-1], h[-1]), textcoords="offset points", xytext=(-4, 6), ha="right",
                    fontsize=8)
    ax.set_xlabel("generation")
    ax.set_ylabel("Eq. 3 fitness (higher is better)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title, fontsize=10)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, dpi=dpi, format="png")
    return path
