"""Figures of the sentry study (paper §9, Figs. 6, 8, 9, 11; Tab. 2).

Every function takes result objects of :mod:`parawrist.sentry` (a
:class:`~parawrist.sentry.scenario.ScenarioRun`, a mapping controller ->
ScenarioRun, or a :class:`~parawrist.sentry.study.SentryStudy`) and an output
path, writes PNG at dpi 150 atomically (:func:`parawrist.report.workspace_figs.save_figure`)
and returns the written paths.  Figures are drawn on :class:`matplotlib.figure.Figure`
objects with the Agg canvas (no ``pyplot``); matplotlib is imported only when a figure is
drawn.  Angles are shown in degrees, mrad and mm, always labelled.

Figures (the file names :func:`study_figures` uses):

* ``fig6_pid.png`` -- Fig. 6: PID, Euler-angle errors and leg-length errors against time;
* ``fig8_ground_map.png`` -- Fig. 8: the intruder's path on the ground map, the 12 points
  of Tab. 2 numbered, the mount at the origin and where each controller's barrel points; beside it
  how far each aim point misses the intruder along the path;
* ``fig9_fuzzy_pd.png`` -- Fig. 9: fuzzy PD, Euler-angle errors (omega, phi, psi);
* ``fig11_fuzzy_smc.png`` -- Fig. 11: fuzzy sliding mode, Euler-angle errors;
* ``pointing_error.png`` -- the pointing error, one panel per controller (log scale, mrad) with
  the 1.1 deg field of view, the 0.1 deg target and the waypoint times;
* ``variants.png`` -- RMS pointing error after acquisition per controller per variant;
* ``forces.png``, ``legs.png``, ``leg_speed.png`` -- what the actuators do (:mod:`parawrist.report.effort`);
* ``chatter.png`` -- each controller's chatter: the rolling fraction of control steps at which a
  leg's commanded force reverses its change by more than 5 N (``CONVENTIONS.md``), with the 1 % line,
  and the largest commanded-force change per step.

The robustness study (:func:`battery_figure`): ``robustness_tracks.png``, the battery's tracks on the
ground map with the mount.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from ..assessment import TARGETS
from ..design import Design
from ..kinematics.inverse import ik
from ..rotations import rotation
from ..sentry.scenario import FOV_HALF_ANGLE, Scenario, ScenarioRun, chatter_steps, sentry_design
from ..tolerances import ACQUISITION_HOLD, CHATTER_FORCE, CHATTER_LIMIT
from .effort import effort_figures, envelope
from .text import fmt, subject
from .workspace_figs import save_figure

__all__ = [
    "COLORS", "euler_error_figure", "ground_map_figure", "pointing_comparison_figure", "variant_comparison_figure",
    "chatter_steps", "rolling_chatter", "chatter_figure", "battery_figure", "study_figures",
]

#: Colours of the controllers in every figure.
COLORS = {"kinematic": "tab:gray", "pid": "tab:blue", "fuzzy_pd": "tab:orange", "fuzzy_smc": "tab:green",
          "computed_torque": "tab:red"}
_ANGLE_LABELS = ("ω (roll)", "φ (pitch)", "ψ (yaw)")
_MRAD_PER_DEG = 1e3 * math.pi / 180.0


def _figure(figsize: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _threshold(key: str) -> float:
    """The threshold of target ``key`` (:data:`parawrist.assessment.TARGETS`), in its unit."""
    thr = TARGETS[key].threshold
    assert thr is not None, key
    return thr


def _hold_start(run: ScenarioRun, hold: float = ACQUISITION_HOLD) -> float | None:
    """Start of the tracking phase (acquisition time + the hold of ``scenario_metrics``), s."""
    assert run.metrics is not None  # run_scenario always sets the metrics
    acq = run.metrics.get("acquisition_time_s")
    return None if acq is None else float(acq) + hold


def _aim_ground(q: npt.NDArray[np.float64], *, mount_height: float, target_height: float | npt.NDArray[np.float64]
                ) -> npt.NDArray[np.float64]:
    """Where the barrel ``u = R(q) e_x`` meets the plane at ``target_height`` (m, scalar or (n,), the aim
    point's height at each sample): (n, 2) ground X, Y (m).

    Base frame ``x = X, y = -Y, z = -Z`` with P at ``mount_height``: the point is ``s u`` with
    ``s u_z = mount_height - target_height``; NaN where the barrel does not point below the horizon.
    """
    u = rotation(q)[..., :, 0]
    dz = mount_height - target_height
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(u[:, 2] > 1e-6, dz / u[:, 2], np.nan)
    return np.column_stack([s * u[:, 0], -s * u[:, 1]])


#: The most point numbers on the ground map (Fig. 8): Tab. 2's 12 and a user track's rows up to this many
#: are all numbered; a longer track every k-th row (at 7 pt on the 6.6 in map about 20 fit along a side).
_MAP_LABELS = 20


def _mark_waypoints(ax: Any, times: npt.ArrayLike, *, label_top: bool = True) -> None:
    for k, tk in enumerate(np.ravel(times)):
        ax.axvline(tk, color="0.6", lw=0.6, ls=":", zorder=0)
        if label_top:
            ax.text(tk, 1.0, str(k + 1), transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=6.5, color="0.35")


# ---------------------------------------------------------------------------- figures
def euler_error_figure(run: ScenarioRun, path: str | os.PathLike, *, legs: bool = False, design: Design | None = None,
                       title: str | None = None, window: float = 5.0) -> list[str]:
    """Figs. 6, 9, 11: Euler-angle errors ``q_ref - q`` (and with ``legs`` the leg errors) against time.

    Left: the first ``window`` s (the slew from (0.01, 0, 0) rad onto the target), cut to 1.6 x the
    acquisition time (at least 0.5 s) so that the transient fills the panel; angles in deg, legs
    in mm; right: the tracking phase after acquisition (mrad, mm), where the errors are small.

    Parameters
    ----------
    run : ScenarioRun
    path : path-like (PNG)
    legs : bool
        Add a row of leg-length errors ``ik(q_ref) - d`` (Fig. 6's "error of actuators").
    design : Design, optional
        For the leg errors; default :func:`sentry_design`.
    title : str, optional
    window : float, s
    """
    design = sentry_design() if design is None else design
    t = run.t
    e = run.reference.q - run.q
    rows = 2 if legs else 1
    fig = _figure((11.0, 3.6 * rows + 0.6))
    axes = fig.subplots(rows, 2, squeeze=False)
    start = _hold_start(run)
    acq = None if start is None else start - ACQUISITION_HOLD
    if acq is not None:  # zoom on the transient: the slew, not seconds of flat line
        window = min(window, max(0.5, 1.6 * (acq - float(t[0]))))
    early = t <= (t[0] if t.size else 0.0) + window
    late = t >= (start if start is not None else 0.0)
    series = [(e, np.degrees(1.0), 1e3, "Euler-angle error", "deg", "mrad", _ANGLE_LABELS)]
    if legs:
        de = ik(design, run.reference.q) - run.legs if t.size else np.zeros((0, 3))
        series.append((de, 1e3, 1e3, "leg-length error", "mm", "mm", ("d_1", "d_2", "d_3")))
    for i, (err, k_early, k_late, what, u_early, u_late, labels) in enumerate(series):
        ax0, ax1 = axes[i]
        for j in range(3):
            ax0.plot(t[early], k_early * err[early, j], lw=1.0, label=labels[j])
            ax1.plot(t[late], k_late * err[late, j], lw=0.6, label=labels[j])
        ax0.set_ylabel(f"{what} ({u_early})")
        ax1.set_ylabel(f"{what} ({u_late})")
        ax0.set_title(f"{what}, first {window:.2g} s (the slew)", fontsize=9)
        ax1.set_title(f"{what}, tracking (t ≥ {start:.2f} s)" if start is not None else
                      f"{what}, whole run (never acquired)", fontsize=9)
        for ax, loc in ((ax0, "lower right"), (ax1, "upper right")):
            ax.axhline(0.0, color="k", lw=0.5)
            ax.grid(True, lw=0.3, alpha=0.6)
            ax.legend(fontsize=7, loc=loc)
        if acq is not None:
            ax0.axvline(acq, color="k", lw=0.6, ls="--")
            ax0.text(acq, 1.0, " acquired", transform=ax0.get_xaxis_transform(), ha="left", va="top", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title or f"{run.controller}: errors against the aim reference (status: {run.status})",
                 fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def ground_map_figure(runs: Mapping[str, ScenarioRun], path: str | os.PathLike, *, scenario: Scenario | None = None,
                      title: str | None = None) -> list[str]:
    """Fig. 8: the intruder's path on the ground map (X forward up, Y left to the left), the 12 points of
    Tab. 2 numbered, the mount at the origin, and where each controller's barrel points.

    The aim point is the barrel's intersection with the plane of the aim point (1.5 m above the
    ground), shown over the whole run where it lies on the map (during the first slew the barrel
    is above the horizon or far off the path).

    Parameters
    ----------
    runs : mapping controller -> ScenarioRun (one variant)
    path : path-like (PNG)
    scenario : Scenario, optional
        For the mount and aim heights and the speed (default walking).
    """
    scenario = Scenario() if scenario is None else scenario
    tp = scenario.target_track
    pts = tp.points
    fig = _figure((13.0, 6.6))
    ax, axm = fig.subplots(1, 2, gridspec_kw={"width_ratios": (1.0, 1.25)})
    # top view: X up, Y to the left (horizontal axis = Y, inverted)
    ax.plot(pts[:, 1], pts[:, 0], color="k", lw=2.2, label=f"intruder's track ({tp.length:.1f} m)" if scenario.track is not None else f"intruder's path ({tp.length:.1f} m)", zorder=2)
    lo = np.minimum(pts.min(axis=0), 0.0)
    hi = pts.max(axis=0)
    pad = 0.12 * (hi - lo)
    box_lo, box_hi = lo - pad, hi + pad
    for name, run in runs.items():
        if run.t.size == 0:
            continue
        g = _aim_ground(run.q, mount_height=scenario.mount_height,  # a track's z is the aim height
                        target_height=tp.aim_height(run.t, default=scenario.target_height))
        inside = np.all((g >= box_lo) & (g <= box_hi), axis=1)
        start = _hold_start(run)
        k = run.t.size if start is None else int(np.searchsorted(run.t, start))
        color = COLORS.get(name)
        # how far the line of sight passes from the intruder (pointing error x range), against the distance
        # walked, after acquisition
        pos = tp.position(run.t)
        walked = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pos, axis=0).T))])
        drop = scenario.mount_height - tp.aim_height(run.t, default=scenario.target_height)
        miss = 100.0 * np.hypot(np.hypot(*pos.T), drop) * np.tan(np.minimum(run.pointing_error, 1.5))
        if k < run.t.size:
            axm.plot(walked[k:], np.maximum(miss[k:], 1e-3), lw=0.6, color=color, alpha=0.9,
                     label=f"{name} (median {np.nanmedian(miss[k:]):.2g} cm)")
        g = np.where(inside[:, None], g, np.nan)
        ax.plot(g[:k + 1, 1], g[:k + 1, 0], lw=0.7, ls=":", alpha=0.8, color=color, zorder=3)
        ax.plot(g[k:, 1], g[k:, 0], lw=1.0, alpha=0.85, color=color, zorder=3,
                label=f"aim point, {name}" + (" (dotted: before acquisition)" if name == next(iter(runs)) else ""))
    # the points numbered (Tab. 2's 12 all); a long user track: every ``every``-th row, at most
    # _MAP_LABELS of them, so that the numbers do not overlap (the others as small dots)
    every = 1 if pts.shape[0] <= _MAP_LABELS else int(math.ceil(pts.shape[0] / _MAP_LABELS))
    shown = np.arange(0, pts.shape[0], every)
    if every > 1:
        ax.scatter(pts[:, 1], pts[:, 0], s=6, color="k", zorder=4)
    ax.scatter(pts[shown, 1], pts[shown, 0], s=110, facecolor="white", edgecolor="k", zorder=4)
    for j in shown.tolist():
        ax.text(pts[j, 1], pts[j, 0], str(j + 1), ha="center", va="center", fontsize=7, zorder=5)
    ax.plot([0.0], [0.0], marker="^", ms=11, color="tab:purple", mec="k", ls="none",
            label=f"mount (P at {scenario.mount_height:g} m)", zorder=5)
    ax.set_xlim(box_hi[1], box_lo[1])  # Y positive to the left
    ax.set_ylim(box_lo[0], box_hi[0])
    ax.set_aspect("equal")
    ax.set_xlabel("Y, left (m)")
    ax.set_ylabel("X, forward (m)")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)  # off the map: the mount shows
    if every > 1:
        ax.text(0.01, 0.01, f"numbered: one row in {every} of the track's {pts.shape[0]}", fontsize=7,
                transform=ax.transAxes, ha="left", va="bottom", color="0.3")
    ax.set_title(title or f"Intruder's path (Tab. 2) at {scenario.speed:g} m/s, {tp.duration:.1f} s; "
                 f"aim {scenario.target_height:g} m above the ground", fontsize=9)
    wt = np.asarray(tp.waypoint_times, dtype=float)
    if 0 < wt.size <= 40:  # a user track of many rows: no numbers
        tt = np.linspace(tp.start, tp.end, 4001)
        pp = tp.position(tt)
        ss = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pp, axis=0).T))])
        for j, sj in enumerate(np.interp(wt, tt, ss)):
            axm.axvline(sj, color="0.6", lw=0.6, ls=":", zorder=0)
            axm.text(sj, 1.0, str(j + 1), transform=axm.get_xaxis_transform(), ha="center", va="bottom",
                     fontsize=6.5, color="0.35")
    axm.set_yscale("log")
    axm.set_xlabel("distance walked by the intruder (m; numbers: the track's points)" if 0 < wt.size <= 40 else
                   "distance walked by the target (m)")
    axm.set_ylabel("miss at the intruder: range x tan(pointing error) (cm, log scale)")
    axm.grid(True, which="major", lw=0.3, alpha=0.6)
    if axm.get_legend_handles_labels()[0]:  # no curve after acquisition (a run that never acquired): none
        axm.legend(fontsize=7, loc="upper right", framealpha=0.85)
    axm.set_title("Where the controllers differ: how far the barrel's line passes from the intruder, "
                  "after acquisition", fontsize=9, pad=12)
    fig.tight_layout()
    return save_figure(fig, path)


def pointing_comparison_figure(runs: Mapping[str, ScenarioRun], path: str | os.PathLike, *,
                               waypoint_times: npt.ArrayLike | None = None, fov_half_angle: float = FOV_HALF_ANGLE,
                               title: str | None = None) -> list[str]:
    """The pointing error against time, one panel per controller (log scale, mrad, shared axes).

    Each panel draws its controller in colour over the others in light grey, so that no controller's
    line hides another's.  Horizontal lines: the camera's field of view (1.1 deg half-angle) and the
    0.1 deg target; dotted verticals: the times the intruder reaches the Tab. 2 points (numbered on top).
    """
    names = [n for n, r in runs.items() if r.t.size]
    rows = max(len(names), 1)
    fig = _figure((11.0, 1.55 * rows + 1.3))
    axes = fig.subplots(rows, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    floor = 1e-4  # mrad: exact zeros cannot be drawn on a log scale
    fov = 1e3 * fov_half_angle
    walk = _threshold("walking_rms")
    series = {n: np.maximum(1e3 * runs[n].pointing_error, floor) for n in names}
    drawn = {n: envelope(runs[n].t, series[n]) for n in names}  # every spike, a fraction of the points
    for ax, name in zip(axes, names):
        run = runs[name]
        assert run.metrics is not None  # run_scenario always sets the metrics
        for other in names:
            if other != name:
                ax.plot(*drawn[other], lw=0.4, color="0.82", zorder=1)
        rms = run.metrics.get("rms_pointing_error_mrad")
        ax.plot(*drawn[name], lw=0.6, color=COLORS.get(name), zorder=3,
                label=f"{name} (RMS after acquisition {fmt(rms)} mrad)")
        ax.axhline(fov, color="k", lw=0.9, ls="--", zorder=2)
        ax.axhline(walk * _MRAD_PER_DEG, color="tab:purple", lw=0.9, ls="-.", zorder=2)
        if waypoint_times is not None:
            _mark_waypoints(ax, waypoint_times, label_top=ax is axes[0])
        ax.set_yscale("log")
        ax.grid(True, which="major", lw=0.3, alpha=0.6)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.85)
        ax.set_ylabel("mrad", fontsize=8)
    if names:
        lo = min(float(np.min(series[n])) for n in names)
        axes[0].set_ylim(max(lo * 0.7, 1e-3), 3e3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle((title or "Pointing error: angle between the barrel R(q) e_x and the line of sight")
                 + f"\ndashed: field of view {math.degrees(fov_half_angle):.1f} deg = {fov:.1f} mrad; dash-dot: "
                 f"target {walk:g} deg = {walk * _MRAD_PER_DEG:.2f} mrad; grey: the other controllers", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    return save_figure(fig, path)


def variant_comparison_figure(study: Any, path: str | os.PathLike, *, title: str | None = None) -> list[str]:
    """RMS pointing error after acquisition (mrad, log scale) per controller (bars) per variant (groups).

    Runs that never acquire have no tracking phase: a hatched stub marked "n/a".
    """
    variants = list(study.runs)
    controllers = list(dict.fromkeys(c for v in variants for c in study.runs[v]))
    fig = _figure((max(7.0, 1.6 * len(variants) + 3.0), 4.8))
    ax = fig.add_subplot(111)
    width = 0.8 / max(len(controllers), 1)
    vals = [[study.runs[v][c].metrics.get("rms_pointing_error_mrad") if c in study.runs[v] else None
             for v in variants] for c in controllers]
    finite = [x for row in vals for x in row if x is not None and x > 0]
    bottom = (min(finite) / 3.0) if finite else 1e-2
    for i, c in enumerate(controllers):
        x = np.arange(len(variants)) - 0.4 + (i + 0.5) * width
        h = np.array([np.nan if y is None else y for y in vals[i]], dtype=float)
        ok = np.isfinite(h)
        ax.bar(x[ok], h[ok] - bottom, width, bottom=bottom, color=COLORS.get(c), label=c)
        for k, v in enumerate(variants):
            if not ok[k] and c in study.runs[v]:  # run, but never acquired: no tracking phase
                ax.bar([x[k]], [bottom * 0.6], width, bottom=bottom, color="white", edgecolor=COLORS.get(c),
                       hatch="///")
                ax.text(x[k], bottom * 1.7, "never acquired", rotation=90, ha="center", va="bottom", fontsize=6)
    ax.set_yscale("log")
    walk, run_ = _threshold("walking_rms"), _threshold("running_rms")
    ax.axhline(walk * _MRAD_PER_DEG, color="tab:purple", lw=1.0, ls="-.", label=f"{walk:g} deg target (walking)")
    ax.axhline(run_ * _MRAD_PER_DEG, color="tab:brown", lw=1.0, ls=":", label=f"{run_:g} deg target (running)")
    ax.set_xticks(np.arange(len(variants)))
    ax.set_xticklabels(variants, fontsize=8)
    ax.set_ylabel("RMS pointing error after acquisition (mrad, log scale)")
    ax.grid(True, axis="y", which="major", lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    ax.set_title(title or "RMS pointing error per controller and scenario variant", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def rolling_chatter(command: npt.ArrayLike, window: int) -> npt.NDArray[np.float64]:
    """(n,) the fraction of chattering steps (:func:`chatter_steps`) over the last ``window`` steps
    (fewer at the start)."""
    c = np.concatenate([[0.0], np.cumsum(chatter_steps(command))])
    k = np.arange(1, c.size)
    lo = np.maximum(k - int(window), 0)
    return (c[k] - c[lo]) / (k - lo)


def chatter_figure(runs: Mapping[str, ScenarioRun], path: str | os.PathLike, *, window: float = 1.0,
                   title: str | None = None) -> list[str]:
    """Each controller's chatter against time: top, the fraction of chattering control steps over a rolling
    ``window`` (s; :func:`rolling_chatter`, %, with the 1 % line of ``CONVENTIONS.md`` and the start of
    tracking); bottom, the largest change of a leg's commanded force from one step to the next (N, log).

    Parameters
    ----------
    runs : mapping controller -> ScenarioRun (one variant)
    path : path-like (PNG)
    window : float, s
    """
    fig = _figure((11.0, 6.4))
    ax0, ax1 = fig.subplots(2, 1, sharex=True)
    for name, run in runs.items():
        if run.t.size < 3:
            continue
        assert run.metrics is not None
        dt = float(run.t[1] - run.t[0])
        n = min(run.t.size, run.command.shape[0])
        cmd = run.command[:n]
        roll = rolling_chatter(cmd, max(1, int(round(window / dt))))
        cf, cfr = run.metrics.get("chatter_fraction"), run.metrics.get("chatter_fraction_run")
        color = COLORS.get(name)
        ax0.plot(run.t[:n], 100.0 * roll, lw=0.8, color=color,
                 label=f"{name} (after acquisition {fmt(None if cf is None else 100.0 * cf, '.3g')} %, "
                       f"whole run {fmt(None if cfr is None else 100.0 * cfr, '.3g')} %)")
        start = _hold_start(run)
        if start is not None:
            ax0.axvline(start, color=color, lw=0.5, ls=":")
        step = np.zeros(n)
        step[1:] = np.abs(np.diff(cmd, axis=0)).max(axis=1)
        ax1.plot(run.t[:n], np.maximum(step, 1e-3), lw=0.5, color=color, label=name)
    ax0.axhline(100.0 * CHATTER_LIMIT, color="k", lw=1.0, ls="--", label=f"{100.0 * CHATTER_LIMIT:g} % (chatters above)")
    ax0.set_ylabel(f"chattering steps, last {window:g} s (%)")
    ax0.set_yscale("symlog", linthresh=0.1)
    ax0.set_ylim(0.0, 150.0)
    ax0.grid(True, lw=0.3, alpha=0.6)
    ax0.legend(fontsize=7, loc="upper right", ncol=2)
    ax1.axhline(CHATTER_FORCE, color="k", lw=0.8, ls=":", label=f"{CHATTER_FORCE:g} N (a reversal counts above)")
    ax1.set_yscale("log")
    ax1.set_ylabel("largest leg-force command change per step (N)")
    ax1.set_xlabel("t (s)")
    ax1.grid(True, lw=0.3, alpha=0.6)
    ax1.legend(fontsize=7, loc="upper right", ncol=3)
    ax0.set_title(title or "Chatter: a leg's commanded force reversing its change by more than "
                  f"{CHATTER_FORCE:g} N (dotted: start of tracking)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def battery_figure(study: Any, path: str | os.PathLike, *, title: str | None = None) -> list[str]:
    """The robustness battery on the ground map (X forward up, Y left to the left): every track, its start
    (circle) and end (square), the mount at the origin, and the tracks' names; a track is dashed where the
    best run of the ideal loop aborted.

    Parameters
    ----------
    study : RobustnessStudy (:mod:`parawrist.sentry.robustness`)
    path : path-like (PNG)
    """
    fig = _figure((8.6, 8.0))
    ax = fig.add_subplot(111)
    cmap = _colormap(len(study.tracks))
    for k, (name, tr) in enumerate(study.tracks.items()):
        pts = tr.position(np.linspace(tr.start, tr.end, 400))
        ok = any(study.status[name][r][c] == "ok" for r in study.realisms for c in study.controllers)
        ax.plot(pts[:, 1], pts[:, 0], color=cmap[k], lw=1.6, ls="-" if ok else "--",
                label=f"{name} ({tr.duration:.0f} s, {tr.length:.0f} m{'' if ok else ', every run aborted'})")
        ax.plot(pts[0, 1], pts[0, 0], "o", color=cmap[k], ms=5)
        ax.plot(pts[-1, 1], pts[-1, 0], "s", color=cmap[k], ms=5)
    ax.plot([0.0], [0.0], marker="^", ms=11, color="tab:purple", mec="k", ls="none", label="mount", zorder=5)
    xl = ax.get_xlim()
    ax.set_xlim(max(xl), min(xl))  # Y positive to the left
    ax.set_aspect("equal")
    ax.set_xlabel("Y, left (m)")
    ax.set_ylabel("X, forward (m)")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or "The robustness battery on the ground map (circle: start, square: end)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _colormap(n: int) -> list[Any]:
    from matplotlib import colormaps

    cm = colormaps["tab10" if n <= 10 else "tab20"]
    return [cm(k % cm.N) for k in range(n)]


def study_figures(study: Any, out_dir: str | os.PathLike, *, variant: str = "walking") -> list[str]:
    """Every figure of the study into ``out_dir`` (see the module docstring); returns the written paths.

    Figs. 6, 8, 9, 11 and the pointing comparison use ``variant``; Figs. 6, 9, 11 are drawn only
    when their controller (pid, fuzzy_pd, fuzzy_smc) was run.
    """
    out_dir = os.fspath(out_dir)
    runs = study.runs[variant]
    sc = study.variants[variant]
    who = f"{variant} intruder" if sc.track is None else subject(variant, sc.target_track.name or "user track")
    files: list[str] = []
    spec = (("pid", "fig6_pid.png", True, "Fig. 6 (PID, §9.1)"),
            ("fuzzy_pd", "fig9_fuzzy_pd.png", False, "Fig. 9 (fuzzy PD, §9.2)"),
            ("fuzzy_smc", "fig11_fuzzy_smc.png", False, "Fig. 11 (fuzzy sliding mode, §9.3)"))
    for c, name, legs, fig_title in spec:
        if c in runs:
            files += euler_error_figure(runs[c], os.path.join(out_dir, name), legs=legs, design=study.design,
                                        title=f"{fig_title}: errors against the aim reference, {who}")
    files += ground_map_figure(runs, os.path.join(out_dir, "fig8_ground_map.png"), scenario=sc,
                               title=(f"Fig. 8: intruder's path (Tab. 2) at {sc.speed:g} m/s and the aim points "
                                      f"({variant})") if sc.track is None else
                               f"Ground map: {who} and the aim points")
    files += pointing_comparison_figure(runs, os.path.join(out_dir, "pointing_error.png"),
                                        waypoint_times=sc.target_track.waypoint_times if sc.track is None else None,
                                        fov_half_angle=sc.fov,
                                        title=f"Pointing error, {who}"
                                              + (" (numbers: Tab. 2 points)" if sc.track is None else ""))
    files += variant_comparison_figure(study, os.path.join(out_dir, "variants.png"))
    files += chatter_figure(runs, os.path.join(out_dir, "chatter.png"), title=f"Chatter, {who}: a leg's "
                            f"commanded force reversing its change by more than {CHATTER_FORCE:g} N "
                            "(dotted: start of tracking)")
    files += effort_figures(study.design, runs, out_dir)
    return files
