"""Figures of the sentry's hard cases (issue 18; ``python -m studies hard_cases``): a target circling the mount,
a walk under it, a GPS glitch, a tall design.

Every function takes :class:`~parawrist.sentry.scenario.ScenarioRun` objects, by loop variant and controller
(``{"ideal": {"pid": run, ...}, "encoders+friction+latency": {...}}``), writes one PNG atomically
(:func:`parawrist.report.workspace_figs.save_figure`, dpi 150) and returns the written paths.  Drawing only:
the numbers are the runs' and their references' (:class:`~parawrist.sentry.reference.AimReference`:
``reachable``, ``reach_error``, ``anticipating``, ``aim_jump``).

* :func:`case_figure` -- per variant, the pointing error against time of every controller (deg, log scale)
  with the distance to the reach boundary (the least error of a safe aim), the camera's field of view, the
  intervals with the target out of reach shaded, the ``anticipating`` samples (the aim waits where the
  target comes back) shaded in another colour and the flagged departures from the boundary marked; beside
  them, optionally, a top view of the track (in reach / out of reach) and of where the reference and each
  controller aim;
* :func:`glitch_figure` -- the fixes (their X against time), the ones the Kalman filter's innovation gate
  refused marked, and per variant the pointing error with the glitch against the same runs without it;
* :func:`write_summary` -- a JSON summary, atomically.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from .._io import write_json
from ..sentry.scenario import FOV_HALF_ANGLE, Scenario, ScenarioRun
from .effort import envelope
from .figures import COLORS, _aim_ground, _figure
from .workspace_figs import save_figure

__all__ = ["case_figure", "glitch_figure", "write_summary", "OUT_OF_REACH_COLOR", "ANTICIPATING_COLOR"]

#: Shading of the samples with the target out of reach (the aim follows the reach boundary).
OUT_OF_REACH_COLOR = "0.86"
#: Shading of the ``anticipating`` samples (the aim waits at the predicted re-entry point).
ANTICIPATING_COLOR = "#b9e3a8"
#: deg: the floor of the log-scale error panels (an exact zero cannot be drawn).
_FLOOR_DEG = 1e-4


def _intervals(ax: Any, t: npt.NDArray[np.float64], mask: npt.NDArray[np.bool_], **kw: Any) -> None:
    """Shade the samples of ``mask`` (each for its control period) over the panel's whole height."""
    if not np.any(mask):
        return
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d > 0), np.flatnonzero(d < 0)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    label = kw.pop("label", None)
    for a, b in zip(starts, ends):
        ax.axvspan(t[a], t[b - 1] + dt, lw=0, label=label, **kw)
        label = None


def _error_panel(ax: Any, runs: Mapping[str, ScenarioRun], *, variant: str, fov: float,
                 background: Mapping[str, ScenarioRun] | None = None, background_label: str = "") -> None:
    """One variant's pointing errors (deg, log) with the reach shading, the boundary distance and the field of
    view; ``background``: other runs drawn in light grey behind (e.g. the same runs without a glitch)."""
    first = next(iter(runs.values()))
    ref = first.reference
    t = first.t
    n = t.size
    reach = np.asarray(ref.reachable[:n], dtype=bool)
    antic = np.asarray(ref.anticipating[:n], dtype=bool)
    _intervals(ax, t, ~reach & ~antic, color=OUT_OF_REACH_COLOR, zorder=0,
               label="target out of reach (aim on the reach boundary)")
    _intervals(ax, t, antic, color=ANTICIPATING_COLOR, zorder=0,
               label="anticipating (aim waits at the predicted re-entry)")
    if background:
        for k, run in enumerate(background.values()):
            ax.plot(*envelope(run.t, np.maximum(np.degrees(run.pointing_error), _FLOOR_DEG)), lw=0.6, color="0.62",
                    zorder=1, label=background_label if k == 0 else None)
    for name, run in runs.items():
        m = run.metrics
        assert m is not None  # run_scenario sets them
        cf = 100.0 * m.chatter_fraction
        ax.plot(*envelope(run.t, np.maximum(np.degrees(run.pointing_error), _FLOOR_DEG)), lw=0.8,
                color=COLORS.get(name), zorder=3, label=f"{name}: {run.status}, chatter {cf:.2f} %")
    if not reach.all():
        dist = np.where(reach, np.nan, np.degrees(np.asarray(ref.reach_error[:n])))
        ax.plot(t, np.maximum(dist, _FLOOR_DEG), color="k", lw=1.0, ls="--", zorder=4,
                label="distance to the reach boundary (least error of a safe aim)")
    jumps = t[np.asarray(ref.aim_jump[:n], dtype=bool)]
    for k, tj in enumerate(jumps):
        ax.axvline(tj, color="tab:purple", lw=0.8, ls=":", zorder=2,
                   label="flagged departure from the boundary (aim_jump)" if k == 0 else None)
    ax.axhline(math.degrees(fov), color="k", lw=0.8, ls="-.", zorder=2,
               label=f"camera's field of view ({math.degrees(fov):.2g} deg half-angle)")
    ax.set_yscale("log")
    ax.set_ylim(_FLOOR_DEG * 0.7, 400.0)
    ax.set_xlim(t[0], t[-1])
    ax.grid(True, which="major", lw=0.3, alpha=0.6)
    ax.set_ylabel("pointing error (deg, log scale)")
    ax.set_title(f"Pointing error, {variant}", fontsize=9, loc="left")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, framealpha=0.9)


def _top_view(ax: Any, runs: Mapping[str, ScenarioRun], scenario: Scenario, *, variant: str) -> None:
    """The track seen from above (X forward up, Y left to the left) in reach / out of reach, the mount, and
    where the reference and each controller's barrel meet the aim point's plane (``_aim_ground``)."""
    first = next(iter(runs.values()))
    ref, t = first.reference, first.t
    n = t.size
    xy = np.asarray(ref.target_xy[:n])
    reach = np.asarray(ref.reachable[:n], dtype=bool)
    track = scenario.target_track
    height = track.aim_height(t, default=scenario.target_height)
    lo = np.minimum(xy.min(axis=0), 0.0)
    hi = np.maximum(xy.max(axis=0), 0.0)
    half = 0.5 * 1.3 * max(float(np.max(hi - lo)), 1.0)  # a square map: a straight walk is not a sliver
    mid = 0.5 * (lo + hi)
    box_lo, box_hi = mid - half, mid + half

    def on_map(g: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        inside = np.all((g >= box_lo) & (g <= box_hi), axis=1)
        return np.where(inside[:, None], g, np.nan)

    ax.plot(np.where(reach, xy[:, 1], np.nan), np.where(reach, xy[:, 0], np.nan), color="k", lw=3.0, zorder=2,
            label="target, in reach")
    ax.plot(np.where(~reach, xy[:, 1], np.nan), np.where(~reach, xy[:, 0], np.nan), color="0.7", lw=3.0, zorder=2,
            label="target, out of reach")
    ax.plot([xy[0, 1]], [xy[0, 0]], marker="o", ms=7, mfc="white", mec="k", ls="none", zorder=5, label="start")
    ax.annotate("", xy=(xy[min(5, n - 1), 1], xy[min(5, n - 1), 0]), xytext=(xy[0, 1], xy[0, 0]),
                arrowprops={"arrowstyle": "->", "color": "k"}, zorder=5)
    g = on_map(_aim_ground(np.asarray(ref.q[:n]), mount_height=scenario.mount_height, target_height=height))
    ax.plot(g[:, 1], g[:, 0], color="k", lw=0.9, ls="--", zorder=4, label="the reference's aim")
    antic = np.asarray(ref.anticipating[:n], dtype=bool)
    if antic.any():
        ga = on_map(_aim_ground(np.asarray(ref.aim_q[:n])[antic], mount_height=scenario.mount_height,
                                target_height=height[antic]))
        ax.plot(ga[:, 1], ga[:, 0], marker="o", ms=6, color="tab:green", mec="k", mew=0.4, ls="none", zorder=6,
                label="aim while anticipating (re-entry point)")
    for name, run in runs.items():
        gc = on_map(_aim_ground(run.q, mount_height=scenario.mount_height, target_height=height[:run.t.size]))
        ax.plot(gc[:, 1], gc[:, 0], color=COLORS.get(name), lw=0.7, alpha=0.85, zorder=3, label=f"aim, {name}")
    ax.plot([0.0], [0.0], marker="^", ms=11, color="tab:purple", mec="k", ls="none", zorder=7,
            label=f"mount (P {scenario.mount_height:g} m above the ground)")
    ax.set_xlim(box_hi[1], box_lo[1])  # Y positive to the left
    ax.set_ylim(box_lo[0], box_hi[0])
    ax.set_aspect("equal")
    ax.set_xlabel("Y, left (m)")
    ax.set_ylabel("X, forward (m)")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.set_title(f"Top view ({variant}): the track and the aim (the barrel's point\n{scenario.target_height:g} m "
                 "above the ground, as the target's)", fontsize=9, loc="left")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2, framealpha=0.9)


def case_figure(runs: Mapping[str, Mapping[str, ScenarioRun]], path: str | os.PathLike, *, scenario: Scenario,
                title: str, top_view: bool = True, note: str | None = None,
                fov_half_angle: float = FOV_HALF_ANGLE) -> list[str]:
    """One hard case: per variant (``runs``: variant -> controller -> ScenarioRun, one reference) the pointing
    error against time (s; deg, log scale), the out-of-reach and anticipating samples shaded, the distance to
    the reach boundary dashed, the flagged departures dotted; with ``top_view`` a top view of the track and the
    aim of the first variant (m); ``note`` a line of text under the title (wrapped)."""
    variants = [v for v, by_c in runs.items() if by_c]
    rows = max(len(variants), 1)
    fig = _figure((17.0, 4.0 * rows + (1.0 if note else 0.4)))
    fig.set_layout_engine("constrained")
    if top_view:
        grid = fig.add_gridspec(rows, 2, width_ratios=(1.0, 1.9))
        ax_map = fig.add_subplot(grid[:, 0])
        axes = [fig.add_subplot(grid[k, 1]) for k in range(rows)]
        _top_view(ax_map, runs[variants[0]], scenario, variant=variants[0])
    else:
        grid = fig.add_gridspec(rows, 1)
        axes = [fig.add_subplot(grid[k, 0]) for k in range(rows)]
    for ax, v in zip(axes, variants):
        _error_panel(ax, runs[v], variant=v, fov=fov_half_angle)
        if ax is not axes[0]:
            ax.sharex(axes[0])
    axes[-1].set_xlabel("t (s)")
    text = title if note is None else title + "\n" + "\n".join(textwrap.wrap(note, 150))
    fig.suptitle(text, fontsize=10)
    return save_figure(fig, path)


def glitch_figure(runs: Mapping[str, Mapping[str, ScenarioRun]], clean: Mapping[str, Mapping[str, ScenarioRun]],
                  path: str | os.PathLike, *, fixes: tuple[npt.ArrayLike, npt.ArrayLike], rejected: npt.ArrayLike,
                  track: Any, glitch_time: float, title: str, fov_half_angle: float = FOV_HALF_ANGLE) -> list[str]:
    """The glitch case: top, the fixes' X (m) against time (s) with the true X and the refused fixes marked;
    below, per variant, the pointing error with the glitch (colour) and without it (grey; ``clean``, the same
    variants and controllers), the glitch's time dotted.  ``fixes`` (times (m,) s, positions (m, 2) m),
    ``rejected`` (m,) bool; ``track`` the true :class:`~parawrist.sentry.track.Track`."""
    ft = np.asarray(fixes[0], dtype=np.float64)
    fxy = np.asarray(fixes[1], dtype=np.float64)
    bad = np.asarray(rejected, dtype=bool)
    variants = [v for v, by_c in runs.items() if by_c]
    fig = _figure((15.0, 2.6 + 3.6 * len(variants)))
    grid = fig.add_gridspec(1 + len(variants), 1, height_ratios=(0.7,) + (1.0,) * len(variants))
    ax0 = fig.add_subplot(grid[0, 0])
    tt = np.linspace(track.start, track.end, 2001)
    ax0.plot(tt, track.position(tt)[:, 0], color="k", lw=1.0, label="true X of the target")
    ax0.plot(ft[~bad], fxy[~bad, 0], ".", ms=3.5, color="tab:blue", label=f"fixes taken ({int(np.sum(~bad))})")
    ax0.plot(ft[bad], fxy[bad, 0], "x", ms=9, mew=2.0, color="tab:red",
             label=f"fixes refused by the innovation gate ({int(bad.sum())})")
    ax0.axvline(glitch_time, color="tab:red", lw=0.8, ls=":", label=f"the glitch ({glitch_time:g} s)")
    ax0.set_ylabel("X, forward (m)")
    ax0.set_xlim(track.start, track.end)
    ax0.grid(True, lw=0.3, alpha=0.6)
    ax0.set_title("Target fixes (X; the walk is along Y) and the Kalman filter's gate", fontsize=9, loc="left")
    ax0.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    for k, v in enumerate(variants):
        ax = fig.add_subplot(grid[k + 1, 0], sharex=ax0)
        _error_panel(ax, runs[v], variant=v + " (with the glitch; grey: the same fixes without it)",
                     fov=fov_half_angle, background=clean.get(v), background_label="without the glitch")
        ax.axvline(glitch_time, color="tab:red", lw=0.8, ls=":")
        ax.set_xlim(track.start, track.end)
    ax.set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return save_figure(fig, path)


def write_summary(path: str | os.PathLike, summary: Mapping[str, Any]) -> str:
    """Write ``summary`` (JSON values; NaN refused) to ``path`` as indented JSON, atomically; the path."""
    d = os.path.dirname(os.path.abspath(os.fspath(path)))
    os.makedirs(d, exist_ok=True)
    return write_json(path, dict(summary))
