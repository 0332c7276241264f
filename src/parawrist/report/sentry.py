"""Sentry study outputs (paper §9, Figs. 6, 8, 9, 11; Tab. 2): trajectory CSVs, figures, the HTML report.

Every function takes result objects of :mod:`parawrist.sentry` (a
:class:`~parawrist.sentry.scenario.ScenarioRun`, a mapping controller ->
ScenarioRun, or a :class:`~parawrist.sentry.study.SentryStudy`) and output
paths, writes atomically (a temporary name in the target directory, then
:func:`os.replace`) and returns the written paths.  Figures are PNG at dpi 150
(:func:`parawrist.report.workspace_figs.save_figure`), drawn on
:class:`matplotlib.figure.Figure` objects with the Agg canvas (no ``pyplot``);
matplotlib is imported only when a figure is drawn.

Units: the CSVs are SI (s, rad, rad/s, N, m); figures and the report show
degrees, mrad and mm, always labelled.

Figures (the file names :func:`study_figures` uses):

* ``fig6_pid.png`` -- Fig. 6: PID, Euler-angle errors and leg-length errors against time;
* ``fig8_ground_map.png`` -- Fig. 8: the intruder's path on the ground map, the 12 points
  of Tab. 2 numbered, the mount at the origin and where each controller's barrel points;
* ``fig9_fuzzy_pd.png`` -- Fig. 9: fuzzy PD, Euler-angle errors (omega, phi, psi);
* ``fig11_fuzzy_smc.png`` -- Fig. 11: fuzzy sliding mode, Euler-angle errors;
* ``pointing_error.png`` -- the pointing error of every controller (log scale, mrad) with
  the 1.1 deg field of view, the 0.1 deg target and the waypoint times;
* ``variants.png`` -- RMS pointing error after acquisition per controller per variant.
"""

from __future__ import annotations

import base64
import html
import math
import os
from dataclasses import fields
from typing import Mapping, Sequence

import numpy as np

from .._io import atomic_open
from ..design import Design
from ..kinematics.inverse import ik
from ..rotations import rotation
from ..sentry.path import tab2_path
from ..sentry.scenario import (
    DEFAULT_BANDWIDTH,
    FOV_HALF_ANGLE,
    Scenario,
    ScenarioRun,
    sentry_design,
)
from ..sentry.study import best_controller

__all__ = [
    "TRAJECTORY_COLUMNS", "TRAJECTORY_UNITS", "TARGETS", "trajectory_table", "write_trajectory_csv",
    "euler_error_figure", "ground_map_figure", "pointing_comparison_figure", "variant_comparison_figure",
    "study_figures", "targets", "best_controller", "write_html_report", "write_text",
]

#: Columns of a trajectory CSV, in order, and their SI units.
TRAJECTORY_UNITS = {
    "t": "s",
    "roll": "rad", "pitch": "rad", "yaw": "rad",
    "roll_rate": "rad/s", "pitch_rate": "rad/s", "yaw_rate": "rad/s",
    "tau_1": "N", "tau_2": "N", "tau_3": "N",
    "leg_1": "m", "leg_2": "m", "leg_3": "m",
    "ref_roll": "rad", "ref_pitch": "rad", "ref_yaw": "rad",
    "target_x": "m", "target_y": "m",
    "pointing_error": "rad",
}
TRAJECTORY_COLUMNS = tuple(TRAJECTORY_UNITS)
#: Number format of the CSVs (9 significant digits: below 1e-9 relative, under the integrator's error).
CSV_FORMAT = "%.9g"

#: The sentry's targets: key -> (description, threshold, unit).  The RMS is of the pointing error
#: after acquisition (``scenario_metrics``); the thresholds are the project's requirements.
TARGETS = {
    "walking_rms": ("best controller, walking intruder (1.4 m/s): RMS pointing error after acquisition",
                    0.1, "deg"),
    "running_rms": ("best controller, running intruder (5 m/s): RMS pointing error after acquisition",
                    0.5, "deg"),
    "acquisition": ("best controller, walking intruder: acquisition time (error inside the 1.1 deg FOV "
                    "for 0.5 s)", 1.0, "s"),
    "limits": ("every controller in every variant: actuator force (100 N) and speed (0.5 m/s) limits never "
               "exceeded", None, ""),
}

#: Colours of the controllers in every figure.
COLORS = {"kinematic": "tab:gray", "pid": "tab:blue", "fuzzy_pd": "tab:orange", "fuzzy_smc": "tab:green",
          "computed_torque": "tab:red"}
_ANGLE_LABELS = ("ω (roll)", "φ (pitch)", "ψ (yaw)")
_MRAD_PER_DEG = 1e3 * math.pi / 180.0


# ---------------------------------------------------------------------------- writing

def _write_bytes(path, data: bytes) -> str:
    """Write ``data`` to ``path`` atomically; return the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return os.fspath(path)


def write_text(path, text: str) -> str:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically; return the path."""
    return _write_bytes(path, text.encode("utf-8"))


def _save(fig, path) -> list[str]:
    from .workspace_figs import save_figure

    return save_figure(fig, path)


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


# ---------------------------------------------------------------------------- trajectories
def trajectory_table(run: ScenarioRun) -> np.ndarray:
    """The run as an ``(n, 19)`` array in the order of :data:`TRAJECTORY_COLUMNS` (SI units).

    ``tau_i`` is the commanded leg force ``run.cmd`` (N), held from this row's instant to the
    next; ``leg_i`` the leg lengths (m); ``ref_*`` the aim reference (rad); ``target_x``,
    ``target_y`` the true ground position of the intruder (m, X forward, Y left).
    """
    ref = run.reference
    return np.column_stack([run.t, run.q, run.qd, run.cmd, run.legs, ref.q, ref.target_xy, run.pointing_error])


def write_trajectory_csv(run: ScenarioRun, path) -> str:
    """Write :func:`trajectory_table` as CSV (header ``t,roll,...``, ``%.9g``) atomically; return the path."""
    table = trajectory_table(run)
    row = ",".join([CSV_FORMAT] * table.shape[1])
    body = "\n".join(row % tuple(r) for r in table.tolist())
    text = ",".join(TRAJECTORY_COLUMNS) + "\n" + (body + "\n" if body else "")
    return write_text(path, text)


# ---------------------------------------------------------------------------- helpers
def _hold_start(run: ScenarioRun, hold: float = 0.5) -> float | None:
    """Start of the tracking phase (acquisition time + the 0.5 s hold of ``scenario_metrics``), s."""
    acq = run.metrics.get("acquisition_time_s")
    return None if acq is None else float(acq) + hold


def _aim_ground(q, *, mount_height: float, target_height: float) -> np.ndarray:
    """Where the barrel ``u = R(q) e_x`` meets the plane at ``target_height``: (n, 2) ground X, Y (m).

    Base frame ``x = X, y = -Y, z = -Z`` with P at ``mount_height``: the point is ``s u`` with
    ``s u_z = mount_height - target_height``; NaN where the barrel does not point below the horizon.
    """
    u = rotation(q)[..., :, 0]
    dz = mount_height - target_height
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(u[:, 2] > 1e-6, dz / u[:, 2], np.nan)
    return np.column_stack([s * u[:, 0], -s * u[:, 1]])


def _fmt(v, spec: str = ".3g", none: str = "n/a") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    if isinstance(v, bool):
        return "yes" if v else "NO"
    return format(v, spec)


def _mark_waypoints(ax, times: Sequence[float], *, label_top: bool = True) -> None:
    for k, tk in enumerate(times):
        ax.axvline(tk, color="0.6", lw=0.6, ls=":", zorder=0)
        if label_top:
            ax.text(tk, 1.0, str(k + 1), transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=6.5, color="0.35")


# ---------------------------------------------------------------------------- figures
def euler_error_figure(run: ScenarioRun, path, *, legs: bool = False, design: Design | None = None,
                       title: str | None = None, window: float = 5.0) -> list[str]:
    """Figs. 6, 9, 11: Euler-angle errors ``q_ref - q`` (and with ``legs`` the leg errors) against time.

    Left: the first ``window`` s (the slew from (0.01, 0, 0) rad onto the target), angles in deg, legs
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
    early = t <= window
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
        ax0.set_title(f"{what}, first {window:g} s", fontsize=9)
        ax1.set_title(f"{what}, tracking (t ≥ {start:.2f} s)" if start is not None else
                      f"{what}, whole run (never acquired)", fontsize=9)
        for ax, loc in ((ax0, "lower right"), (ax1, "upper right")):
            ax.axhline(0.0, color="k", lw=0.5)
            ax.grid(True, lw=0.3, alpha=0.6)
            ax.legend(fontsize=7, loc=loc)
        if start is not None:
            ax0.axvline(start, color="k", lw=0.6, ls="--")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title or f"{run.controller}: errors against the aim reference (status: {run.status})",
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def ground_map_figure(runs: Mapping[str, ScenarioRun], path, *, scenario: Scenario | None = None,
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
    tp = tab2_path(scenario.speed)
    pts = tp.points
    fig = _figure((7.4, 7.6))
    ax = fig.add_subplot(111)
    # top view: X up, Y to the left (horizontal axis = Y, inverted)
    ax.plot(pts[:, 1], pts[:, 0], color="k", lw=2.2, label=f"intruder's path ({tp.length:.1f} m)", zorder=2)
    lo = np.minimum(pts.min(axis=0), 0.0)
    hi = pts.max(axis=0)
    pad = 0.12 * (hi - lo)
    box_lo, box_hi = lo - pad, hi + pad
    for name, run in runs.items():
        if run.t.size == 0:
            continue
        g = _aim_ground(run.q, mount_height=scenario.mount_height, target_height=scenario.target_height)
        inside = np.all((g >= box_lo) & (g <= box_hi), axis=1)
        g = np.where(inside[:, None], g, np.nan)
        start = _hold_start(run)
        k = run.t.size if start is None else int(np.searchsorted(run.t, start))
        color = COLORS.get(name)
        ax.plot(g[:k + 1, 1], g[:k + 1, 0], lw=0.7, ls=":", alpha=0.8, color=color, zorder=3)
        ax.plot(g[k:, 1], g[k:, 0], lw=1.0, alpha=0.85, color=color, zorder=3,
                label=f"aim point, {name}" + (" (dotted: before acquisition)" if name == next(iter(runs)) else ""))
    ax.scatter(pts[:, 1], pts[:, 0], s=110, facecolor="white", edgecolor="k", zorder=4)
    for k, (x, y) in enumerate(pts):
        ax.text(y, x, str(k + 1), ha="center", va="center", fontsize=7, zorder=5)
    ax.plot([0.0], [0.0], marker="^", ms=11, color="tab:purple", mec="k", ls="none",
            label=f"mount (P at {scenario.mount_height:g} m)", zorder=5)
    ax.set_xlim(box_hi[1], box_lo[1])  # Y positive to the left
    ax.set_ylim(box_lo[0], box_hi[0])
    ax.set_aspect("equal")
    ax.set_xlabel("Y, left (m)")
    ax.set_ylabel("X, forward (m)")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(title or f"Intruder's path (Tab. 2) at {scenario.speed:g} m/s, {tp.duration:.1f} s; "
                 f"aim {scenario.target_height:g} m above the ground", fontsize=9)
    return _save(fig, path)


def pointing_comparison_figure(runs: Mapping[str, ScenarioRun], path, *, waypoint_times=None,
                               title: str | None = None) -> list[str]:
    """The pointing error of every controller against time (log scale, mrad).

    Horizontal lines: the camera's field of view (1.1 deg half-angle) and the 0.1 deg target;
    dotted verticals: the times the intruder reaches the Tab. 2 points (numbered on top).
    """
    fig = _figure((11.0, 5.0))
    ax = fig.add_subplot(111)
    floor = 1e-4  # mrad: exact zeros cannot be drawn on a log scale
    for name, run in runs.items():
        if run.t.size == 0:
            continue
        rms = run.metrics.get("rms_pointing_error_mrad")
        ax.plot(run.t, np.maximum(1e3 * run.pointing_error, floor), lw=0.6, color=COLORS.get(name),
                label=f"{name} (RMS after acquisition {_fmt(rms)} mrad)")
    ax.set_yscale("log")
    fov = 1e3 * FOV_HALF_ANGLE
    ax.axhline(fov, color="k", lw=1.0, ls="--", label=f"field of view, {math.degrees(FOV_HALF_ANGLE):.1f} deg "
               f"= {fov:.1f} mrad")
    ax.axhline(0.1 * _MRAD_PER_DEG, color="tab:purple", lw=1.0, ls="-.",
               label=f"target, 0.1 deg = {0.1 * _MRAD_PER_DEG:.2f} mrad")
    if waypoint_times is not None:
        _mark_waypoints(ax, waypoint_times)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("pointing error (mrad, log scale)")
    ax.grid(True, which="major", lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_title(title or "Pointing error: angle between the barrel R(q) e_x and the line of sight "
                 "(numbers: Tab. 2 points)", fontsize=9, pad=14)
    fig.tight_layout()
    return _save(fig, path)


def variant_comparison_figure(study, path, *, title: str | None = None) -> list[str]:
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
    ax.axhline(0.1 * _MRAD_PER_DEG, color="tab:purple", lw=1.0, ls="-.", label="0.1 deg target (walking)")
    ax.axhline(0.5 * _MRAD_PER_DEG, color="tab:brown", lw=1.0, ls=":", label="0.5 deg target (running)")
    ax.set_xticks(np.arange(len(variants)))
    ax.set_xticklabels(variants, fontsize=8)
    ax.set_ylabel("RMS pointing error after acquisition (mrad, log scale)")
    ax.grid(True, axis="y", which="major", lw=0.3, alpha=0.6)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    ax.set_title(title or "RMS pointing error per controller and scenario variant", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def study_figures(study, out_dir, *, variant: str = "walking") -> list[str]:
    """Every figure of the study into ``out_dir`` (see the module docstring); returns the written paths.

    Figs. 6, 8, 9, 11 and the pointing comparison use ``variant``; Figs. 6, 9, 11 are drawn only
    when their controller (pid, fuzzy_pd, fuzzy_smc) was run.
    """
    out_dir = os.fspath(out_dir)
    runs = study.runs[variant]
    sc = study.variants[variant]
    files: list[str] = []
    spec = (("pid", "fig6_pid.png", True, "Fig. 6 (PID, §9.1)"),
            ("fuzzy_pd", "fig9_fuzzy_pd.png", False, "Fig. 9 (fuzzy PD, §9.2)"),
            ("fuzzy_smc", "fig11_fuzzy_smc.png", False, "Fig. 11 (fuzzy sliding mode, §9.3)"))
    for c, name, legs, fig_title in spec:
        if c in runs:
            files += euler_error_figure(runs[c], os.path.join(out_dir, name), legs=legs,
                                        title=f"{fig_title}: errors against the aim reference, {variant} intruder")
    files += ground_map_figure(runs, os.path.join(out_dir, "fig8_ground_map.png"), scenario=sc,
                               title=f"Fig. 8: intruder's path (Tab. 2) at {sc.speed:g} m/s and the aim points "
                                     f"({variant})")
    files += pointing_comparison_figure(runs, os.path.join(out_dir, "pointing_error.png"),
                                        waypoint_times=tab2_path(sc.speed).waypoint_times,
                                        title=f"Pointing error, {variant} intruder (numbers: Tab. 2 points)")
    files += variant_comparison_figure(study, os.path.join(out_dir, "variants.png"))
    return files


# ---------------------------------------------------------------------------- targets
def targets(study) -> dict:
    """The sentry's targets (:data:`TARGETS`) measured on the study: key -> dict.

    Each entry: ``description``, ``threshold`` and ``unit``, ``controller`` (the best one, see
    :func:`best_controller`), ``variant`` (for ``limits`` the list of variants judged: all of them),
    ``measured`` (None when not measured) and ``passed`` (True, False, or
    None when the variant was not run).  ``limits`` also lists ``all_runs_exceeding`` ("variant/controller").
    """
    out = {}
    w = study.runs.get("walking")
    r = study.runs.get("running")
    bw = best_controller(w) if w else None
    br = best_controller(r) if r else None

    def entry(key, variant, controller, measured, passed):
        desc, thr, unit = TARGETS[key]
        return {"description": desc, "threshold": thr, "unit": unit, "variant": variant, "controller": controller,
                "measured": measured, "passed": passed}

    m = w[bw].metrics if bw else {}
    v = m.get("rms_pointing_error_deg")
    out["walking_rms"] = entry("walking_rms", "walking", bw, v, None if not w else (v is not None and v <= 0.1))
    mr = r[br].metrics if br else {}
    v = mr.get("rms_pointing_error_deg")
    out["running_rms"] = entry("running_rms", "running", br, v, None if not r else (v is not None and v <= 0.5))
    v = m.get("acquisition_time_s")
    out["acquisition"] = entry("acquisition", "walking", bw, v, None if not w else (v is not None and v < 1.0))
    judged = [vn for vn in study.variants if vn in study.runs]
    exceeding = [f"{vn}/{c}" for vn, runs in study.runs.items() for c, x in runs.items()
                 if not (x.metrics.get("force_limit_respected", False)
                         and x.metrics.get("speed_limit_respected", False))]
    e = entry("limits", judged, bw, {"runs_exceeding": exceeding}, not exceeding if study.runs else None)
    e["all_runs_exceeding"] = exceeding
    out["limits"] = e
    return out


# ---------------------------------------------------------------------------- HTML report
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1150px;
       color: #222; line-height: 1.45; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.86em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.55em; text-align: right; }
th { background: #eef; } td.l, th.l { text-align: left; }
.pass { background: #d8f5d8; font-weight: bold; } .fail { background: #f8d4d4; font-weight: bold; }
.na { background: #eee; color: #666; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.88em; color: #444; }
code { background: #f4f4f4; padding: 0 0.2em; }
.small { font-size: 0.85em; color: #555; }
"""


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _table(header: Sequence[str], rows: Sequence[Sequence], *, left: int = 1, cls: Sequence[Sequence] | None = None
           ) -> str:
    """An HTML table; the first ``left`` columns left-aligned; ``cls[i][j]`` an optional cell class."""
    h = "".join(f'<th class="l">{_e(c)}</th>' if j < left else f"<th>{_e(c)}</th>" for j, c in enumerate(header))
    body = []
    for i, r in enumerate(rows):
        cells = []
        for j, c in enumerate(r):
            k = [] if j >= left else ["l"]
            if cls is not None and cls[i][j]:
                k.append(cls[i][j])
            attr = f' class="{" ".join(k)}"' if k else ""
            cells.append(f"<td{attr}>{_e(c)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _metrics_rows(runs: Mapping[str, ScenarioRun]):
    header = ["controller", "acquisition (s)", "RMS after acq. (mrad)", "RMS after acq. (deg)",
              "max after acq. (mrad)", "max after acq. (deg)", "RMS at turns (mrad)", "max at turns (deg)",
              "in FOV, whole run", "in FOV, after acq.", "peak force (N)", "peak command (N)",
              "peak leg speed (m/s)", "limits respected", "worst cond. J after acq.", "status"]
    rows, cls = [], []
    for c, run in runs.items():
        m = run.metrics
        mx = m.get("max_pointing_error_deg")
        lim = (m.get("force_limit_respected"), m.get("speed_limit_respected"))
        lim_ok = None if None in lim else bool(lim[0] and lim[1])
        lim_txt = "n/a" if lim_ok is None else ("yes" if lim_ok else
                                               "NO (" + ", ".join(n for n, ok in zip(("force", "speed"), lim)
                                                                  if not ok) + ")")
        rows.append([c, _fmt(m.get("acquisition_time_s"), ".3f", "never"), _fmt(m.get("rms_pointing_error_mrad")),
                     _fmt(m.get("rms_pointing_error_deg")), _fmt(None if mx is None else mx * _MRAD_PER_DEG),
                     _fmt(mx), _fmt(m.get("rms_error_at_turns_mrad")), _fmt(m.get("max_error_at_turns_deg")),
                     _fmt(m.get("fov_fraction"), ".4f"), _fmt(m.get("fov_fraction_after_acquisition"), ".4f"),
                     _fmt(m.get("peak_leg_force_N"), ".4g"), _fmt(m.get("peak_command_N"), ".4g"),
                     _fmt(m.get("peak_leg_speed_m_s"), ".3f"), lim_txt,
                     _fmt(m.get("worst_condition_number_after_acquisition"), ".3g"), run.status])
        cls.append([None] * 13 + [None if lim_ok is None else ("pass" if lim_ok else "fail"), None, None])
    return header, rows, cls


def _scenario_html(study, design: Design) -> str:
    sc = study.variants.get("walking", next(iter(study.variants.values())))
    tp = tab2_path(sc.speed)
    pts = tp.points
    g = design.gravity
    parts = [
        "<p>The sentry of paper §9.2: the 3-SPS-1S wrist carries a camera / barrel on its platform <code>u</code> "
        "axis and aims it at an intruder walking the path of Tab. 2. Everything is simulated with the full "
        "rigid-body dynamics as the plant (legs, platform, payload), sampled-data control with actuator "
        "limits.</p>",
        "<h3>Device</h3>",
        _table(["quantity", "value"], [
            ["design", f"{design.name} (GA result of §5.1, used by §9)"],
            ["h, r_b, r_p", f"{design.h:g} m, {design.rb:g} m, {design.rp:g} m"],
            ["platform twist delta", f"{design.delta:g} rad"],
            ["leg stroke", f"[{design.stroke[0]:g}, {design.stroke[1]:g}] m"],
            ["actuator limits", f"{design.max_force:g} N force, {design.max_speed:g} m/s speed"],
            ["payload (camera)", f"{design.payload_mass:g} kg point mass at "
                                 f"({', '.join(f'{v:g}' for v in design.payload_com)}) m in the platform frame"],
            ["bodies", f"aluminium ({design.density:g} kg/m^3) tube legs and platform disc "
                       f"(thickness {design.platform_thickness:g} m)"],
            ["mount", f"inverted (hanging, like a dome camera): base x = X, y = -Y, z = -Z; rotation centre P at "
                      f"{sc.mount_height:g} m above the ground"],
            ["gravity (base frame)", f"({', '.join(f'{v:g}' for v in g)}) m/s^2"],
            ["aim point", f"{sc.target_height:g} m above the intruder's ground position; line of sight from P "
                          f"(X, -Y, {sc.mount_height - sc.target_height:g}) m in the base frame"],
            ["barrel", "platform u axis through P; pointing error = angle between R(q) e_x and the line of sight"],
            ["initial orientation", f"({', '.join(f'{v:g}' for v in sc.q0)}) rad (roll, pitch, yaw)"],
            ["control / physics period", f"{sc.control_dt:g} s / {sc.physics_dt:g} s"],
            ["camera field of view", f"{math.degrees(FOV_HALF_ANGLE):.1f} deg half-angle "
                                     f"({1e3 * FOV_HALF_ANGLE:.1f} mrad, 30x zoom)"],
        ]),
        "<h3>Path (Tab. 2)</h3>",
        f"<p>The intruder walks the 12 points in order along straight segments, {tp.length:.1f} m at "
        f"{sc.speed:g} m/s (walking), from point 1 at t = 0 to point 12 at t = {tp.duration:.2f} s. Roll about "
        "the barrel is free for aiming: by default a conditioning-aware roll schedule, the paper's constant "
        "0.01 rad in the <code>paper_roll</code> variant.</p>",
        _table(["point", "X (m)", "Y (m)", "reached at (s)"],
               [[k + 1, f"{x:g}", f"{y:g}", f"{tk:.2f}"] for k, ((x, y), tk) in
                enumerate(zip(pts, tp.waypoint_times))]),
        "<h3>Variants</h3>",
        _table(["variant", "speed (m/s)", "fix noise (m)", "fix rate (Hz)", "mass error", "roll", "seed"],
               [[n, f"{s.speed:g}", f"{s.noise:g}", f"{s.fix_rate:g}" if s.noise > 0 else "every step",
                 f"{s.mass_error:+g}", s.roll if isinstance(s.roll, str) else f"{s.roll:g} rad", s.seed]
                for n, s in study.variants.items()]),
        "<p class='small'>Noisy fixes are filtered by a constant-velocity Kalman filter; the mass error scales "
        "the plant's masses and inertias against the controllers' model.</p>",
    ]
    return "\n".join(parts)


_GAIN_UNITS = {
    "kinematic": {"kp": "N/m", "kd": "N s/m", "ki": "N/(m s)", "i_limit": "m s"},
    "pid": {"kp": "N m/rad", "kd": "N m s/rad", "ki": "N m/(rad s)", "i_limit": "rad s"},
    "fuzzy_pd": {"e_scale": "rad", "de_scale": "rad/s", "out_gain": "N m"},
    "fuzzy_smc": {"lam": "1/s", "v_scale": "rad/s", "out_gain": "N m"},
    "computed_torque": {"kp": "1/s^2", "kd": "1/s", "ki": "1/s^3", "i_limit": "rad s"},
}


def _tuning_html(controllers: Sequence[str], design: Design) -> str:
    from ..control.controllers import tuned

    rows = []
    for c in controllers:
        omega = DEFAULT_BANDWIDTH.get(c)
        if omega is None:
            continue
        ctl = tuned(c, design, omega)
        units = _GAIN_UNITS.get(c, {})
        txt = []
        for f in fields(ctl):
            if f.name not in units:
                continue
            v = getattr(ctl, f.name)
            vs = " / ".join(f"{float(x):.4g}" for x in v) if isinstance(v, tuple) else f"{float(v):.4g}"
            txt.append(f"{f.name} = {vs} {units[f.name]}")
        rows.append([c, f"{omega:g}", "; ".join(txt)])
    return "\n".join([
        "<p>The paper tunes its PID by trial and error (§9.1) and its fuzzy PD by first tuning a P fuzzy "
        "controller and then the D part (§9.2). Here the tuning is systematic "
        "(<code>parawrist.control.tuned</code>): the plant is linearised at a nominal pose mid-way along the path "
        "as three decoupled axes with the inertia M_jj(q_nom) of Eq. 18, and every controller is given the same "
        "closed-loop bandwidth omega:</p>",
        "<ul>"
        "<li><b>pid</b>: a triple pole at -omega: kp = 3 m omega^2, kd = 3 m omega, ki = m omega^3 per axis;</li>"
        "<li><b>fuzzy_pd</b> (Tab. 1 rule base): the small-signal slopes of the rule base reproduce the PD part "
        "of that PID; e_scale sets where the fuzzy inputs saturate;</li>"
        "<li><b>fuzzy_smc</b> (Tab. 3): sliding surface v = e_dot + lambda e with lambda = omega and the same "
        "derivative gain as the PD;</li>"
        "<li><b>computed_torque</b> (beyond the paper): error dynamics (s + omega)^3 through the controllers' own "
        "model M, C, K;</li>"
        "<li><b>kinematic</b> (leg servos, §9): the PID design in leg space with the reflected inertia "
        "diag(J_q^-T M J_q^-1).</li></ul>",
        "<p>All controllers are sampled-data (one command per control period, held), saturate the leg-force "
        "command at the force limit (direction-preserving) with anti-windup, and map joint-space forces to legs "
        "through the Euler-rate Jacobian by damped least squares.</p>",
        _table(["controller", "omega (rad/s)", "gains (per axis roll / pitch / yaw where three)"], rows),
    ])


def _targets_html(tg: Mapping) -> str:
    rows, cls = [], []
    for key, t in tg.items():
        thr = "" if t["threshold"] is None else (("<= " if key.endswith("rms") else "< ") + f"{t['threshold']:g} "
                                                 f"{t['unit']}")
        if key == "limits":
            thr = "never exceeded"
            meas = t["measured"]
            mtxt = ("n/a" if meas is None else
                    (f"respected in {', '.join(t['variant'])}" if not meas["runs_exceeding"] else
                     "exceeded in " + ", ".join(meas["runs_exceeding"])))
            others = t.get("all_runs_exceeding") or []
            if others:
                mtxt += f" (runs of any controller and variant exceeding a limit: {', '.join(others)})"
        else:
            v = t["measured"]
            mtxt = "n/a" if v is None else (f"{v:.3g} {t['unit']}" + (f" = {v * _MRAD_PER_DEG:.3g} mrad"
                                                                       if t["unit"] == "deg" else ""))
        p = t["passed"]
        rows.append([t["description"], thr, t["controller"] or "n/a", mtxt,
                     "not run" if p is None else ("PASS" if p else "FAIL")])
        cls.append([None, None, None, None, "na" if p is None else ("pass" if p else "fail")])
    return _table(["target", "threshold", "controller", "measured", "result"], rows, left=1, cls=cls)


def write_html_report(study, path, *, figures: Sequence[str] = (), findings: Sequence[str] = (),
                      targets_: Mapping | None = None, design: Design | None = None, variant: str = "walking",
                      files: Sequence[str] = (), note: str = "") -> str:
    """Write the self-contained HTML report of a study (inline CSS, figures as base64 data URIs).

    Parameters
    ----------
    study : SentryStudy
    path : path-like
    figures : PNG paths to embed (read now), captioned by their file names
    findings : the plain-language findings (:func:`parawrist.sentry.study.findings`)
    targets_ : :func:`targets` of the study (computed when None)
    design : the device (default :func:`sentry_design`)
    variant : the variant of the main metrics table (default walking, else the first run)
    files : names of the other files written with the report, listed at the end
    note : a line added under the title (e.g. how the report was produced)
    """
    design = sentry_design() if design is None else design
    tg = targets(study) if targets_ is None else targets_
    if variant not in study.runs:
        variant = next(iter(study.runs))
    controllers = list(dict.fromkeys(c for v in study.runs for c in study.runs[v]))
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           "<title>parawrist sentry study</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>Sentry study: aiming the 3-SPS-1S wrist at an intruder (paper §9)</h1>"]
    if note:
        out.append(f"<p class='small'>{_e(note)}</p>")
    out += ["<h2>Scenario</h2>", _scenario_html(study, design)]

    out.append(f"<h2>Metrics, {_e(variant)} intruder</h2>")
    header, rows, cls = _metrics_rows(study.runs[variant])
    out.append(_table(header, rows, cls=cls))
    out.append("<p class='small'>Acquisition: the first instant the pointing error enters the 1.1 deg field of "
               "view and stays there for 0.5 s. Tracking metrics (after acquisition) start at the end of that hold. "
               "Turns: within 1 s of Tab. 2 points 2-11. Peak force: the mean applied leg force over a control "
               "period; peak command: the commanded force. Condition number: of the Jacobian J.</p>")

    out.append("<h2>Targets</h2>")
    out.append("<p>The best controller of a variant is the one with the lowest RMS pointing error after "
               "acquisition among those that acquire within 1 s.</p>")
    out.append(_targets_html(tg))

    out.append("<h2>Variants</h2>")
    for vn, runs in study.runs.items():
        out.append(f"<h3>{_e(vn)}</h3>")
        r = []
        for c, run in runs.items():
            m = run.metrics
            r.append([c, _fmt(m.get("rms_pointing_error_mrad")), _fmt(m.get("rms_pointing_error_deg")),
                      _fmt(m.get("acquisition_time_s"), ".3f", "never"), _fmt(m.get("fov_fraction"), ".4f"),
                      _fmt(m.get("peak_leg_speed_m_s"), ".3f"), run.status])
        out.append(_table(["controller", "RMS after acq. (mrad)", "RMS after acq. (deg)", "acquisition (s)",
                           "in FOV, whole run", "peak leg speed (m/s)", "status"], r))

    out.append("<h2>Findings</h2>")
    out.append("<ul>" + "".join(f"<li>{_e(f)}</li>" for f in findings) + "</ul>" if findings else
               "<p>No findings (the variants they need were not run).</p>")

    out.append("<h2>Figures</h2>")
    if figures:
        for fpath in figures:
            with open(fpath, "rb") as fh:
                data = base64.b64encode(fh.read()).decode("ascii")
            name = os.path.basename(fpath)
            out.append(f'<figure><img alt="{_e(name)}" src="data:image/png;base64,{data}">'
                       f"<figcaption>{_e(_CAPTIONS.get(name, name))}</figcaption></figure>")
    else:
        out.append("<p>Figures were not drawn for this report.</p>")

    out.append("<h2>How the controllers were tuned</h2>")
    out.append(_tuning_html(controllers, design))

    if files:
        out.append("<h2>Files</h2><p class='small'>Trajectory CSVs (SI: " +
                   _e(", ".join(f"{k} {u}" for k, u in TRAJECTORY_UNITS.items())) +
                   "; tau_i is the commanded force held until the next row):</p><ul class='small'>" +
                   "".join(f"<li><code>{_e(os.path.basename(f))}</code></li>" for f in files) + "</ul>")
    out.append("</body></html>")
    return write_text(path, "\n".join(out) + "\n")


_CAPTIONS = {
    "fig6_pid.png": "In the manner of Fig. 6: PID, Euler-angle errors (top) and leg-length errors (bottom); "
                    "left the slew onto the target, right the tracking phase.",
    "fig8_ground_map.png": "In the manner of Fig. 8: the intruder's path on the ground map with the 12 points of "
                           "Tab. 2, the mount at the origin and where each controller's barrel points (its "
                           "intersection with the plane of the aim point).",
    "fig9_fuzzy_pd.png": "In the manner of Fig. 9: fuzzy PD, Euler-angle errors ω (roll), φ (pitch), ψ (yaw).",
    "fig11_fuzzy_smc.png": "In the manner of Fig. 11: fuzzy sliding mode, Euler-angle errors.",
    "pointing_error.png": "Pointing error of every controller (log scale) with the field of view, the 0.1 deg "
                          "target and the times the intruder reaches the Tab. 2 points.",
    "variants.png": "RMS pointing error after acquisition per controller per variant (log scale).",
}
