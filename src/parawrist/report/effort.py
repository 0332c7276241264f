"""What the actuators do in a sentry run: forces, saturation, leg length against the stroke, leg speed.

One figure per quantity, one row per controller (a controller's lines never hide another's), two
columns: the first seconds (the slew from rest, where the limits are met) and the whole run.

* ``forces.png`` -- the applied leg forces (N) with the actuator limit ``+-max_force``; the periods
  whose command was limited (saturation, speed or stroke guard) shaded;
* ``legs.png`` -- the leg lengths (m) inside the stroke, with its ends and the safe set's 2 mm margin;
* ``leg_speed.png`` -- the leg speeds (m/s) with the limit ``+-max_speed``.

Drawing only; the numbers are the run's (:class:`~parawrist.sentry.scenario.ScenarioRun`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..design import Design
from ..sentry.scenario import ScenarioRun
from ..tolerances import REACH_MARGIN
from .workspace_figs import save_figure

__all__ = ["effort_figures", "EFFORT_FIGURES"]

#: The file names :func:`effort_figures` writes, with what each shows.
EFFORT_FIGURES = {
    "forces.png": "applied leg forces against the actuator limit; shaded: a limited command",
    "legs.png": "leg lengths against the stroke and the safe set's margin",
    "leg_speed.png": "leg speeds against the actuator limit",
}
_LEG_COLORS = ("tab:blue", "tab:orange", "tab:green")


#: Samples a long series is drawn with (:func:`envelope`): a few per pixel column of a panel at dpi 150.
ENVELOPE_BINS = 1200


def envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """A long series ``t`` (n,), ``y`` (n,) or (n, k) cut to its min / max per bin (``2 * bins`` points):
    drawn as a line it looks as the full series (every spike kept) at a fraction of the cost.  Short
    series are returned as they are."""
    n = t.shape[0]
    if n <= 4 * bins:
        return t, y
    edges = np.linspace(0, n, bins + 1).astype(np.int64)
    yy = y.reshape(n, -1)
    lo = np.minimum.reduceat(yy, edges[:-1], axis=0)
    hi = np.maximum.reduceat(yy, edges[:-1], axis=0)
    tm = t[edges[:-1]]
    te = t[np.minimum(edges[1:] - 1, n - 1)]
    tt = np.column_stack([tm, te]).ravel()
    out = np.stack([lo, hi], axis=1).reshape(2 * bins, -1)
    return tt, (out if y.ndim == 2 else out[:, 0])


def _figure(rows: int) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 1.55 * rows + 0.9))
    FigureCanvasAgg(fig)
    return fig


def _shade(ax: Any, t: np.ndarray, mask: np.ndarray) -> None:
    """Shade the intervals where ``mask`` (n,) holds."""
    if not mask.any():
        return
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    starts = np.flatnonzero(np.diff(m) == 1)
    ends = np.flatnonzero(np.diff(m) == -1) - 1
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    for a, b in zip(starts, ends):
        ax.axvspan(t[a], t[b] + dt, color="tab:red", alpha=0.15, lw=0)


def _one(runs: Mapping[str, ScenarioRun], path: str, *, series: str, design: Design, window: float) -> list[str]:
    names = list(runs)
    fig = _figure(len(names))
    axes = fig.subplots(len(names), 2, squeeze=False, sharex="col")
    fmax, vmax = design.max_force, design.max_speed
    lo, hi = design.stroke
    for r, name in enumerate(names):
        run = runs[name]
        n = run.tau.shape[0]
        t = run.t[:n] - (run.t[0] if run.t.size else 0.0)
        if series == "forces":
            y, lim, unit = run.tau, (-fmax, fmax), "N"
        elif series == "legs":
            y, lim, unit = run.legs[:n], (lo, hi), "m"
        else:
            y, lim, unit = run.leg_speed[:n], (-vmax, vmax), "m/s"
        for c, sel in enumerate((t <= window, np.ones(t.size, dtype=bool))):
            ax = axes[r, c]
            te, ye = envelope(t[sel], y[sel])
            for i in range(3):
                ax.plot(te, ye[:, i], lw=0.8 if c == 0 else 0.5, color=_LEG_COLORS[i], label=f"leg {i + 1}")
            for v in lim:
                ax.axhline(v, color="k", lw=0.9, ls="--")
            if series == "legs":
                for v in (lo + REACH_MARGIN, hi - REACH_MARGIN):
                    ax.axhline(v, color="0.5", lw=0.7, ls=":")
                ax.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
            else:
                span = max(float(np.abs(y).max()) if y.size else 0.0, lim[1])
                ax.set_ylim(-1.12 * span, 1.12 * span)
            if series == "forces":
                _shade(ax, t[sel], np.asarray(run.saturated[:n])[sel])
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.25)
            if c == 0:
                ax.set_ylabel(f"{name}\n({unit})", fontsize=8)
            if r == 0:
                ax.set_title((f"first {window:g} s (the slew)" if c == 0 else "whole run"), fontsize=9)
        if r == 0:
            axes[r, 1].legend(loc="upper right", fontsize=7, ncol=3, framealpha=0.85)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    what = {"forces": f"applied leg forces; dashed ±{fmax:g} N (the actuator limit); shaded: a limited command",
            "legs": f"leg lengths; dashed the stroke [{lo:g}, {hi:g}] m, dotted the {1e3 * REACH_MARGIN:g} mm margin",
            "leg_speed": f"leg speeds; dashed ±{vmax:g} m/s (the actuator limit)"}[series]
    fig.suptitle(what, fontsize=10)
    # a fixed layout (inches kept whatever the rows): tight_layout would draw the 2 x rows panels twice more
    h = fig.get_figheight()
    fig.subplots_adjust(left=0.085, right=0.985, bottom=0.5 / h, top=1.0 - 0.62 / h, wspace=0.12, hspace=0.18)
    return save_figure(fig, path)


def effort_figures(design: Design, runs: Mapping[str, ScenarioRun], out_dir: str | os.PathLike, *,
                   window: float = 2.0) -> list[str]:
    """Write :data:`EFFORT_FIGURES` for ``runs`` (controller -> run of one scenario) into ``out_dir``.

    ``design`` gives the limits; ``window`` (s) the first column's span.  Returns the written paths.
    """
    if not runs:
        return []
    out = []
    for name, series in (("forces.png", "forces"), ("legs.png", "legs"), ("leg_speed.png", "leg_speed")):
        out += _one(runs, os.path.join(os.fspath(out_dir), name), series=series, design=design, window=window)
    return out
