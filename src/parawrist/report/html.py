"""The self-contained HTML report of the sentry study (inline CSS, figures as base64 data URIs).

Formats only: the targets' verdicts and the findings come from :mod:`parawrist.assessment`, the
controllers' gains from :func:`parawrist.sentry.study.tuned_controllers`; nothing is decided or
computed here beyond unit conversions for display.
"""

from __future__ import annotations

import base64
import html
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import Any

import numpy as np

from .._io import atomic_write_text
from ..assessment import ACQUIRE_WITHIN, RealismCost, TargetResult
from ..design import Design
from ..sentry.scenario import FOV_HALF_ANGLE, ScenarioRun, sentry_design
from ..tolerances import CHATTER_LIMIT
from .csv import TRAJECTORY_UNITS
from .text import fmt, verdict_word

__all__ = ["write_html_report", "write_robustness_report"]

_MRAD_PER_DEG = 1e3 * math.pi / 180.0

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
.wide { overflow-x: auto; max-width: 100%; }
"""


def _e(x: Any) -> str:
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


def _metrics_rows(runs: Mapping[str, ScenarioRun]) -> tuple[list[str], list[list], list[list]]:
    header = ["controller", "acquisition (s)", "RMS after acq. (mrad)", "RMS after acq. (deg)",
              "max after acq. (mrad)", "max after acq. (deg)", "RMS at turns (mrad)", "max at turns (deg)",
              "in FOV, whole run", "in FOV, after acq.", "peak force (N)", "peak command (N)",
              "peak leg speed (m/s)", "limits respected", "chatter after acq. (%)", "chatter, whole run (%)"]
    # the reachability metrics, when the runs have them
    extra = [k for k in ("out_of_reach_s", "stroke_respected")
             if any(r.metrics is not None and k in r.metrics for r in runs.values())]
    header += [{"out_of_reach_s": "out of reach (s)", "stroke_respected": "stroke respected"}[k] for k in extra]
    header += ["worst cond. J after acq.", "status"]
    rows: list[list] = []
    cls: list[list] = []
    for c, run in runs.items():
        m = run.metrics
        assert m is not None  # run_scenario always sets the metrics
        mx = m.get("max_pointing_error_deg")
        lim = (m.get("force_limit_respected"), m.get("speed_limit_respected"))
        lim_ok = None if None in lim else bool(lim[0] and lim[1])
        lim_txt = "n/a" if lim_ok is None else ("yes" if lim_ok else
                                               "NO (" + ", ".join(n for n, ok in zip(("force", "speed"), lim)
                                                                  if not ok) + ")")
        cf, cfr = m.get("chatter_fraction"), m.get("chatter_fraction_run")
        row = [c, fmt(m.get("acquisition_time_s"), ".3f", "never"), fmt(m.get("rms_pointing_error_mrad")),
               fmt(m.get("rms_pointing_error_deg")), fmt(None if mx is None else mx * _MRAD_PER_DEG),
               fmt(mx), fmt(m.get("rms_error_at_turns_mrad")), fmt(m.get("max_error_at_turns_deg")),
               fmt(m.get("fov_fraction"), ".4f"), fmt(m.get("fov_fraction_after_acquisition"), ".4f"),
               fmt(m.get("peak_leg_force_N"), ".4g"), fmt(m.get("peak_command_N"), ".4g"),
               fmt(m.get("peak_leg_speed_m_s"), ".3f"), lim_txt,
               fmt(None if cf is None else 100.0 * cf, ".3g"), fmt(None if cfr is None else 100.0 * cfr, ".3g")]
        k = [None] * 13 + [None if lim_ok is None else ("pass" if lim_ok else "fail"),
                           None if cf is None else ("pass" if cf < CHATTER_LIMIT else "fail"), None]
        for key in extra:
            v = m.get(key)
            row.append(fmt(v, ".3f") if key == "out_of_reach_s" else fmt(v))
            k.append(None if key == "out_of_reach_s" or v is None else ("pass" if v else "fail"))
        row += [fmt(m.get("worst_condition_number_after_acquisition"), ".3g"), run.status]
        k += [None, None if run.status == "ok" else "fail"]
        rows.append(row)
        cls.append(k)
    return header, rows, cls


#: Rows of a user's track listed in the report (the rest is summarised).
TRACK_ROWS_SHOWN = 20


def _track_html(sc: Any) -> list[str]:
    """The target's path: Tab. 2 point by point, or a user's track summarised."""
    tp = sc.target_track
    pts = tp.points
    roll = ("Roll about the barrel is free for aiming: by default a conditioning-aware roll schedule, the "
            "paper's constant 0.01 rad in the <code>paper_roll</code> variant.")
    if sc.track is None:
        return [
            "<h3>Path (Tab. 2)</h3>",
            f"<p>The intruder walks the 12 points in order along straight segments, {tp.length:.1f} m at "
            f"{sc.speed:g} m/s (walking), from point 1 at t = 0 to point 12 at t = {tp.duration:.2f} s. {roll}</p>",
            _table(["point", "X (m)", "Y (m)", "reached at (s)"],
                   [[k + 1, f"{x:g}", f"{y:g}", f"{tk:.2f}"] for k, ((x, y), tk) in
                    enumerate(zip(pts, tp.waypoint_times))]),
        ]
    n = len(pts)
    turns = tp.turns(sc.turn_angle_deg)
    rows = [[k + 1, f"{tk:.3f}", f"{x:g}", f"{y:g}"] for k, ((x, y), tk) in
            enumerate(zip(pts[:TRACK_ROWS_SHOWN], tp.waypoint_times[:TRACK_ROWS_SHOWN]))]
    more = f" (the first {TRACK_ROWS_SHOWN} of {n} rows)" if n > TRACK_ROWS_SHOWN else ""
    return [
        f"<h3>Track ({_e(tp.name or 'user track')})</h3>",
        f"<p>The target follows the user's track: {n} timestamped positions, {tp.length:.1f} m from "
        f"t = {tp.start:g} s to t = {tp.end:g} s (mean speed {tp.length / tp.duration:.2f} m/s), linear in time "
        f"between rows; {len(turns)} turns (heading changes above {sc.turn_angle_deg:g} deg). {roll}</p>",
        _table(["row", "t (s)", "X (m)", "Y (m)"], rows),
        f"<p class='small'>{_e(more)}</p>" if more else "",
    ]


def _aim_point_text(sc: Any) -> str:
    """Where the scenario aims: a fixed height above the ground, or the track's own z."""
    z = sc.target_track.z
    if z is None:
        return (f"{sc.target_height:g} m above the intruder's ground position; line of sight from P "
                f"(X, -Y, {sc.mount_height - sc.target_height:g}) m in the base frame")
    return (f"the track's z, {min(z):g} to {max(z):g} m above the ground (linear in time); "
            f"line of sight from P (X, -Y, {sc.mount_height:g} - z) m in the base frame")


def _scenario_html(study: Any, design: Design) -> str:
    sc = study.variants.get("walking", next(iter(study.variants.values())))
    g = design.gravity
    parts = [
        "<p>The sentry of paper §9.2: the 3-SPS-1S wrist carries a camera / barrel on its platform <code>u</code> "
        f"axis and aims it at an intruder walking {'the path of Tab. 2' if sc.track is None else 'the user' + chr(39) + 's track'}. "
        "Everything is simulated with the full "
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
            ["aim point", _aim_point_text(sc)],
            ["barrel", "platform u axis through P; pointing error = angle between R(q) e_x and the line of sight"],
            ["initial orientation", f"({', '.join(f'{v:g}' for v in sc.q0)}) rad (roll, pitch, yaw)"],
            ["control / physics period", f"{sc.control_dt:g} s / {sc.physics_dt:g} s"],
            ["camera field of view", f"{sc.fov_deg:.1f} deg half-angle "
                                     f"({1e3 * sc.fov:.1f} mrad{', 30x zoom' if sc.fov == FOV_HALF_ANGLE else ''})"],
        ]),
        *_track_html(sc),
        "<h3>Variants</h3>",
        _table(["variant", "speed (m/s)", "fix noise (m)", "fix rate (Hz)", "mass error", "roll", "seed"],
               [[n, f"{s.speed:g}" if s.track is None else "the track's", f"{s.noise:g}", f"{s.fix_rate:g}" if s.noise > 0 else "every step",
                 f"{s.mass_error:+g}", s.roll if isinstance(s.roll, str) else f"{s.roll:g} rad", s.seed]
                for n, s in study.variants.items()]),
        "<p class='small'>Noisy fixes are filtered by a constant-velocity Kalman filter; the mass error scales "
        "the plant's masses and inertias against the controllers' model.</p>",
    ]
    return "\n".join(parts)


_GAIN_UNITS = {
    "kinematic": {"kp": "1/s^2", "kd": "1/s", "ki": "1/s^3", "i_limit": "m s"},  # the scheduled servo of tuned()
    "pid": {"kp": "N m/rad", "kd": "N m s/rad", "ki": "N m/(rad s)", "i_limit": "rad s"},
    "fuzzy_pd": {"e_scale": "rad", "de_scale": "rad/s", "out_gain": "N m"},
    "fuzzy_smc": {"lam": "1/s", "v_scale": "rad/s", "out_gain": "N m"},
    "computed_torque": {"kp": "1/s^2", "kd": "1/s", "ki": "1/s^3", "i_limit": "rad s"},
}


def _tuning_html(tunings: Mapping[str, tuple[float, Any]]) -> str:
    rows = []
    for c, (omega, ctl) in tunings.items():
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
        "<li><b>kinematic</b> (leg servos, §9): error dynamics (s + omega)^3 of every leg length, the gains "
        "scheduled on the pose's reflected inertia J^-T M J^-1.</li></ul>",
        "<p>All controllers are sampled-data (one command per control period, held), saturate the leg-force "
        "command at the force limit (direction-preserving) with anti-windup, and map joint-space forces to legs "
        "through the Euler-rate Jacobian by damped least squares.</p>",
        _table(["controller", "omega (rad/s)", "gains (per axis roll / pitch / yaw where three)"], rows),
    ])


def _targets_html(tg: Mapping[str, TargetResult]) -> str:
    rows, cls = [], []
    for r in tg.values():
        t = r.target
        if t.comparison == "never":
            thr = "never exceeded"
            meas = r.measured
            mtxt = ("n/a" if meas is None else
                    (f"respected in {', '.join(r.variant or [])}" if not meas["runs_exceeding"] else
                     "exceeded in " + ", ".join(meas["runs_exceeding"])))
            others = r.all_runs_exceeding or []
            if others:
                mtxt += f" (runs of any controller and variant exceeding a limit: {', '.join(others)})"
        elif t.key == "chatter":
            thr = f"{t.comparison} {100.0 * (t.threshold or 0.0):g} %"
            v = r.measured
            mtxt = "n/a" if v is None else f"{100.0 * v:.3g} %"
            if r.all_runs_exceeding:
                mtxt += f" (above: {', '.join(r.all_runs_exceeding)})"
        else:
            thr = f"{t.comparison} {t.threshold:g} {t.unit}"
            v = r.measured
            mtxt = "n/a" if v is None else (f"{v:.3g} {t.unit}" + (f" = {v * _MRAD_PER_DEG:.3g} mrad"
                                                                   if t.unit == "deg" else ""))
            if t.unit == "runs" and r.all_runs_exceeding:
                mtxt += f" ({', '.join(r.all_runs_exceeding[:12])}" + (", ..." if len(r.all_runs_exceeding) > 12
                                                                      else "") + ")"
            elif t.unit == "deg" and r.all_runs_exceeding:
                mtxt += f" (over: {', '.join(r.all_runs_exceeding)})"
        p = r.passed
        rows.append([t.description, thr, r.controller or "n/a", mtxt, verdict_word(p)])
        cls.append([None, None, None, None, "na" if p is None else ("pass" if p else "fail")])
    return _table(["target", "threshold", "controller", "measured", "result"], rows, left=1, cls=cls)


def write_html_report(study: Any, path: str | os.PathLike, *, targets: Mapping[str, TargetResult],
                      findings: Sequence[str] = (), tunings: Mapping[str, tuple[float, Any]] | None = None,
                      figures: Sequence[str] = (), design: Design | None = None, variant: str = "walking",
                      files: Sequence[str] = (), note: str = "",
                      realism_costs: Sequence[RealismCost] = ()) -> str:
    """Write the self-contained HTML report of a study (inline CSS, figures as base64 data URIs).

    Parameters
    ----------
    study : SentryStudy
    path : path-like
    targets : the judged targets (:func:`parawrist.assessment.judge`), key -> TargetResult
    findings : the findings as sentences (:func:`parawrist.report.text.findings_text`)
    tunings : controller -> (bandwidth, rad/s; tuned controller), from
        :func:`parawrist.sentry.study.tuned_controllers` (the gains table; empty when None)
    figures : PNG paths to embed (read now), captioned by their file names
    design : the device (default :func:`sentry_design`)
    variant : the variant of the main metrics table (default walking, else the first run)
    files : names of the other files written with the report, listed at the end
    note : a line added under the title (e.g. how the report was produced)
    realism_costs : what each realism variant costs against its base
        (:func:`parawrist.assessment.realism_costs`); a table when there are any
    """
    design = sentry_design() if design is None else design
    if variant not in study.runs:
        variant = next(iter(study.runs))
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           "<title>parawrist sentry study</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>Sentry study: aiming the 3-SPS-1S wrist at an intruder (paper §9)</h1>"]
    if note:
        out.append(f"<p class='small'>{_e(note)}</p>")
    out += ["<h2>Scenario</h2>", _scenario_html(study, design)]

    out.append(f"<h2>Metrics, {_e(variant)} intruder</h2>")
    header, rows, cls = _metrics_rows(study.runs[variant])
    out.append(f"<div class='wide'>{_table(header, rows, cls=cls)}</div>")
    out.append("<p class='small'>Acquisition: the first instant the pointing error enters the camera's field of "
               "view and stays there for 0.5 s. Tracking metrics (after acquisition) start at the end of that hold. "
               "Turns: within 1 s of the instants where the track's heading changes by more than the turn angle "
               "(20 deg by default; on Tab. 2, points 2, 3, 4, 7, 8 and 9). Peak force: the mean applied leg force over a control "
               "period; peak command: the commanded force. Condition number: of the Jacobian J.</p>")

    out.append("<h2>Targets</h2>")
    out.append("<p>The best controller of a variant is the one with the lowest RMS pointing error after "
               f"acquisition among those that acquire within {ACQUIRE_WITHIN:g} s.</p>")
    out.append(_targets_html(targets))

    out.append("<h2>Variants</h2>")
    for vn, runs in study.runs.items():
        out.append(f"<h3>{_e(vn)}</h3>")
        r = []
        for c, run in runs.items():
            m = run.metrics
            r.append([c, fmt(m.get("rms_pointing_error_mrad")), fmt(m.get("rms_pointing_error_deg")),
                      fmt(m.get("acquisition_time_s"), ".3f", "never"), fmt(m.get("fov_fraction"), ".4f"),
                      fmt(m.get("peak_leg_speed_m_s"), ".3f"), run.status])
        out.append(_table(["controller", "RMS after acq. (mrad)", "RMS after acq. (deg)", "acquisition (s)",
                           "in FOV, whole run", "peak leg speed (m/s)", "status"], r))

    if realism_costs:
        out.append("<h2>Cost of each realism option</h2>")
        out.append(_costs_html(realism_costs))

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
    out.append(_tuning_html(tunings or {}))

    if files:
        out.append("<h2>Files</h2><p class='small'>Trajectory CSVs (SI: " +
                   _e(", ".join(f"{k} {u}" for k, u in TRAJECTORY_UNITS.items())) +
                   "; tau_i is the commanded force held until the next row):</p><ul class='small'>" +
                   "".join(f"<li><code>{_e(os.path.basename(f))}</code></li>" for f in files) + "</ul>")
    out.append("</body></html>")
    return atomic_write_text(path, "\n".join(out) + "\n")


def _costs_html(costs: Sequence[RealismCost]) -> str:
    """The realism variants against their base variants: the best controller's RMS and each controller's change."""
    controllers = list(dict.fromkeys(c for k in costs for c in k.per_controller))
    rows, cls = [], []
    for k in costs:
        row = [k.variant, k.base, f"{fmt(k.best_base_deg)} ({k.best_base or 'n/a'})",
               f"{fmt(k.best_variant_deg)} ({k.best_variant or 'n/a'})", fmt(k.best_delta_deg, "+.3g")]
        row += [fmt(k.per_controller[c][2], "+.3g") if c in k.per_controller else "n/a" for c in controllers]
        rows.append(row)
        cls.append([None] * len(row))
    return "\n".join([
        "<p>Each realism variant (<code>CONVENTIONS.md</code>, \"Sensing and actuation realism\": encoders, "
        "friction, latency) against the variant it is built on: the RMS pointing error after acquisition (deg) of "
        "the best controller of each, and every controller's change (deg; positive = the option costs "
        "accuracy).</p>",
        _table(["variant", "base", "best RMS, base (deg)", "best RMS, variant (deg)", "change of the best (deg)",
                *[f"{c} change (deg)" for c in controllers]], rows, left=2, cls=cls)])


def write_robustness_report(study: Any, path: str | os.PathLike, *, summary: Mapping[str, Any],
                            targets: Mapping[str, TargetResult], figures: Sequence[str] = (), note: str = "") -> str:
    """Write the self-contained HTML report of a robustness study (inline CSS, figures as data URIs).

    Parameters
    ----------
    study : RobustnessStudy (:func:`parawrist.sentry.robustness.run_robustness`)
    path : path-like
    summary : :func:`parawrist.sentry.robustness.robustness_summary` of ``study``
    targets : :func:`parawrist.assessment.judge_robustness` of ``summary``
    figures : PNG paths to embed, captioned by their file names
    note : a line under the title
    """
    from ..sentry.robustness import track_pace

    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           "<title>parawrist sentry robustness study</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>Sentry robustness study: a battery of tracks beyond Tab. 2</h1>"]
    if note:
        out.append(f"<p class='small'>{_e(note)}</p>")
    out.append("<p>Every controller aims at a target on each track of the battery, on the sentry design and mount of "
               "the walking scenario (P 3 m above the ground, aim 1.5 m above it), with the ideal loop and with the "
               "realism options (" + ", ".join(f"<code>{_e(r)}</code>" for r in study.realisms) + "). "
               "RMS pointing error: after acquisition (the error inside the 1.1 deg field of view for 0.5 s). "
               "Chatter: the fraction of control steps after acquisition at which a leg's commanded force reverses "
               f"its change by more than 5 N (a controller chatters above {100 * CHATTER_LIMIT:g} %).</p>")
    out.append("<h2>Targets</h2>")
    out.append(_targets_html(targets))
    out.append("<h2>Tracks</h2>")
    trows = []
    for n, tr in study.tracks.items():
        rho = np.hypot(*tr.position(np.linspace(tr.start, tr.end, 2001)).T)
        reach = summary["out_of_reach_s"].get(n, {})
        trows.append([n, track_pace(tr), tr.t.size, f"{tr.duration:.1f}", f"{tr.length:.1f}", f"{tr.speed:.2f}",
                      f"{rho.min():.1f}", f"{rho.max():.1f}",
                      "; ".join(f"{r} {fmt(v, '.2f')}" for r, v in reach.items())])
    out.append(_table(["track", "pace", "rows", "duration (s)", "length (m)", "mean speed (m/s)",
                       "closest ground distance (m)", "farthest (m)", "out of reach (s), per realism"], trows))
    out.append("<h2>Best controller per track</h2>")
    brows, bcls = [], []
    thr = {"walking": targets["walking_rms"].target.threshold, "sprint": targets["sprint_rms"].target.threshold}
    for n, by_r in summary["best"].items():
        for r, b in by_r.items():
            v = b["rms_pointing_error_deg"]
            t = thr.get(b["pace"])
            ok = v is not None and t is not None and v <= t
            made = b.get("runs_made", 1) > 0
            brows.append([n, r, b["pace"], b["controller"] or ("none ran to the end" if made else "not run"), fmt(v),
                          fmt(None if v is None else v * _MRAD_PER_DEG), f"<= {t:g}" if t is not None else "n/a"])
            bcls.append([None] * 6 + [("pass" if ok else "fail") if made else "na"])
    out.append(_table(["track", "realism", "pace", "best controller", "RMS after acq. (deg)", "(mrad)",
                       "target (deg)"], brows, left=4, cls=bcls))
    out.append("<h2>Every run</h2>")
    out.append("<p class='small'>Red: a run that aborted, a limit crossed, chatter above 1 %, or an RMS over its "
               "track's target. Grey: not run.</p>")
    for r in study.realisms:
        out.append(f"<h3>{_e(r)}</h3>")
        header = ["track"] + [f"{c}" for c in study.controllers]
        rows, cls = [], []
        for n, tr in study.tracks.items():
            t = thr.get(track_pace(tr))
            row: list[str] = [n]
            k: list[str | None] = [None]
            for c in study.controllers:
                m = study.metrics[n][r][c]
                st = study.status[n][r][c]
                if m is None:
                    row.append("not run")
                    k.append("na")
                    continue
                v = m.get("rms_pointing_error_deg")
                cf = m.get("chatter_fraction")
                lim = all(m.get(x) is not False for x in ("stroke_respected", "force_limit_respected",
                                                          "speed_limit_respected"))
                oor = m.get("out_of_reach_s")
                txt = (f"{fmt(v)} deg, chatter {fmt(None if cf is None else 100 * cf, '.2g')} %"
                       + ("" if oor is None else f", out of reach {oor:.1f} s")
                       + ("" if lim else ", LIMIT") + ("" if st == "ok" else ", ABORTED (below)"))
                bad = (st != "ok" or not lim or (cf is not None and cf >= CHATTER_LIMIT)
                       or (v is not None and t is not None and v > t))
                row.append(txt)
                k.append("fail" if bad else None)
            rows.append(row)
            cls.append(k)
        out.append(f"<div class='wide'>{_table(header, rows, cls=cls)}</div>")
    ab = summary["aborted"]
    if ab:
        out.append("<h2>Aborted runs</h2><ul class='small'>" +
                   "".join(f"<li><code>{_e(k)}</code>: {_e(v)}</li>" for k, v in ab.items()) + "</ul>")
    out.append("<h2>Chatter per controller</h2>")
    out.append(_table(["controller", "largest chatter after acq. (%)", "largest over whole runs (%)"],
                      [[c, fmt(None if v is None else 100 * v, ".3g"),
                        fmt(None if summary["max_chatter_fraction_run"].get(c) is None
                            else 100 * summary["max_chatter_fraction_run"][c], ".3g")]
                       for c, v in summary["max_chatter_fraction"].items()],
                      cls=[[None, None if v is None else ("pass" if v < CHATTER_LIMIT else "fail"), None]
                           for v in summary["max_chatter_fraction"].values()]))
    if figures:
        out.append("<h2>Figures</h2>")
        for fpath in figures:
            with open(fpath, "rb") as fh:
                data = base64.b64encode(fh.read()).decode("ascii")
            name = os.path.basename(fpath)
            out.append(f'<figure><img alt="{_e(name)}" src="data:image/png;base64,{data}">'
                       f"<figcaption>{_e(_CAPTIONS.get(name, name))}</figcaption></figure>")
    out.append("</body></html>")
    return atomic_write_text(path, "\n".join(out) + "\n")


_CAPTIONS = {
    "chatter.png": "Chatter of every controller: the fraction of control steps (rolling 1 s window) at which a leg's "
                   "commanded force reverses its change by more than 5 N, with the 1 % line (top), and the largest "
                   "change of a leg's command from one step to the next (bottom).",
    "robustness_tracks.png": "The battery's tracks on the ground map (X forward, Y left) with the mount at the origin.",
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
