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
from ..assessment import ACQUIRE_WITHIN, PaperClaim, RealismCost, TargetResult, best_controller
from ..design import Design
from ..sentry.scenario import FOV_HALF_ANGLE, ScenarioRun, is_abort
from ..sentry.study import TAB2_ONLY_VARIANTS
from ..tolerances import CHATTER_LIMIT
from .csv import TRAJECTORY_UNITS
from .text import fmt, subject, verdict_word

__all__ = ["write_html_report", "write_robustness_report"]

_MRAD_PER_DEG = 1e3 * math.pi / 180.0

_CSS = """
* { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.2em auto; max-width: 1150px;
       color: #222; line-height: 1.45; padding: 0 1em; overflow-wrap: break-word; }
h1 { font-size: 1.5em; margin: 0.3em 0; } h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
.tw { overflow-x: auto; max-width: 100%; margin: 0.6em 0 1.2em; }
table { border-collapse: collapse; font-size: 0.86em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; text-align: right; }
th { background: #eef; font-weight: 600; } td.l, th.l { text-align: left; }
.pass { background: #d8f5d8; font-weight: bold; } .fail { background: #f8d4d4; font-weight: bold; }
.na { background: #eee; color: #666; } .nw { white-space: nowrap; }
td.best { font-weight: bold; text-decoration: underline; text-decoration-color: #4a7; text-underline-offset: 2px; }
#summary { background: #f6f8fc; border: 1px solid #cfd8ea; border-radius: 6px; padding: 0.2em 1em 0.6em; }
#summary h2 { margin-top: 0.4em; border: none; }
#summary p { margin: 0.4em 0; }
#best td { white-space: nowrap; }
#summary .tw { display: inline-block; vertical-align: top; margin: 0.3em 1.2em 0.3em 0; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.88em; color: #444; }
code { background: #f4f4f4; padding: 0 0.2em; }
.small { font-size: 0.85em; color: #555; }
.wide { overflow-x: auto; max-width: 100%; }
.model { columns: 2 24em; } .model li { break-inside: avoid; }
@media (max-width: 640px) {
  body { font-size: 14px; padding: 0 0.6em; margin-top: 0.6em; }
  h1 { font-size: 1.3em; } h2 { font-size: 1.15em; }
  #summary { padding: 0.1em 0.6em 0.4em; }
  th, td { padding: 0.2em 0.35em; }
}
"""


_VIEWPORT = '<meta name="viewport" content="width=device-width, initial-scale=1">'
_MIME = {".png": "image/png", ".gif": "image/gif"}


#: matplotlib's tab10 colours (the controllers', the legs') and the mount's purple, as RGB.
_SWATCHES = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
             (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207))


def _palette_png(raw: bytes) -> bytes:
    """``raw`` (a PNG) re-encoded with a 256-colour palette when that is smaller (line plots on white lose
    nothing visible; the report is ~2.5 x smaller); ``raw`` itself otherwise."""
    import io

    from PIL import Image

    try:
        im = Image.open(io.BytesIO(raw)).convert("RGB")
        # the palette from a third-size copy (4 x faster) plus swatches of the plotting colours (so that a
        # small marker keeps its own colour), applied to the full image
        small = im.reduce(3)
        w, h = small.size
        probe = Image.new("RGB", (w, h + max(h // 2, 1)), "white")
        probe.paste(small, (0, 0))
        sw = max(w // len(_SWATCHES), 1)
        for k, c in enumerate(_SWATCHES):
            probe.paste(c, (k * sw, h, (k + 1) * sw, h + max(h // 2, 1)))
        palette = probe.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        q = im.quantize(palette=palette, dither=Image.Dither.NONE)
        buf = io.BytesIO()
        q.save(buf, format="PNG")
    except (OSError, ValueError):  # not an image Pillow reads: embed it as it is
        return raw
    return buf.getvalue() if buf.tell() < len(raw) else raw


def _embed(path: str, caption: str) -> str:
    """A figure with the image at ``path`` inline (a base64 data URI; a PNG with a palette) and its caption."""
    name = os.path.basename(path)
    mime = _MIME.get(os.path.splitext(name)[1].lower(), "image/png")
    with open(path, "rb") as fh:
        raw = fh.read()
    data = base64.b64encode(_palette_png(raw) if mime == "image/png" else raw).decode("ascii")
    return (f'<figure><img alt="{_e(name)}" src="data:{mime};base64,{data}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


class _Html(str):
    """A table cell already in HTML (its parts escaped by whoever built it): :func:`_table` does not escape it."""


def _table(header: Sequence[str], rows: Sequence[Sequence], *, left: int = 1, cls: Sequence[Sequence] | None = None,
           id: str | None = None) -> str:
    """An HTML table in a box that scrolls sideways when the table is wider than the page; the first ``left``
    columns left-aligned; ``cls[i][j]`` an optional cell class; ``id`` the box's."""
    h = "".join(f'<th class="l">{_e(c)}</th>' if j < left else f"<th>{_e(c)}</th>" for j, c in enumerate(header))
    body = []
    for i, r in enumerate(rows):
        cells = []
        for j, c in enumerate(r):
            k = [] if j >= left else ["l"]
            if cls is not None and cls[i][j]:
                k.append(cls[i][j])
            attr = f' class="{" ".join(k)}"' if k else ""
            cells.append(f"<td{attr}>{c if isinstance(c, _Html) else _e(c)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    box = f"<div class='tw' id='{_e(id)}'>" if id else "<div class='tw'>"
    return f"{box}<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"


def _best_marks(values: Sequence[Any], *, lower: bool = True) -> list[bool]:
    """Which of ``values`` (numbers or None) are the best of the column: the lowest (or highest) one and
    any equal to it; nothing marked when fewer than two values are known."""
    known = [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)
             and math.isfinite(float(v))]
    if len(known) < 2:
        return [False] * len(values)
    best = min(known) if lower else max(known)
    tol = 1e-12 * max(1.0, abs(best))
    if all(abs(v - best) <= tol for v in known):  # all alike: nothing stands out
        return [False] * len(values)
    return [isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))
            and abs(float(v) - best) <= tol for v in values]


def _add_best(cls: list[list], col: int, values: Sequence[Any], *, lower: bool = True,
              among: Sequence[bool] | None = None) -> None:
    """Add the class ``best`` to column ``col`` of the rows whose value is the best (:func:`_best_marks`),
    counting only the rows where ``among`` holds (default all)."""
    if among is not None:
        values = [v if ok else None for v, ok in zip(values, among)]
    for row, mark in zip(cls, _best_marks(values, lower=lower)):
        if mark:
            row[col] = f"{row[col]} best" if row[col] else "best"


def _quick(ms: Sequence[Mapping[str, Any]]) -> list[bool]:
    """Which runs acquire within :data:`~parawrist.assessment.ACQUIRE_WITHIN` (all, when none does): the
    pool the best controller and the best accuracy values are taken from."""
    ok = [m.get("acquisition_time_s") is not None and m["acquisition_time_s"] < ACQUIRE_WITHIN for m in ms]
    return ok if any(ok) else [True] * len(ms)


def _metrics_tables(runs: Mapping[str, ScenarioRun]) -> str:
    """The metrics of one variant as two tables that fit the page: pointing, then effort and health.

    The best value of each column where lower (or higher) is better is marked (class ``best``).
    """
    names = list(runs)
    ms: list[Mapping[str, Any]] = [runs[c].metrics or {} for c in names]
    # ---- pointing
    p_head = ["controller", "acquisition (s)", "RMS after acq. (mrad)", "RMS after acq. (deg)",
              "max after acq. (mrad)", "max after acq. (deg)", "RMS at turns (mrad)", "max at turns (deg)",
              "in FOV, whole run", "in FOV, after acq."]
    extra_p = [k for k in ("out_of_reach_s", "reacquisition_time_s", "out_of_reach_error_gap_deg", "lost_lock_s")
               if any(k in m for m in ms)]
    p_head += [{"out_of_reach_s": "out of reach (s)", "reacquisition_time_s": "re-acq. (s)",
                "out_of_reach_error_gap_deg": "gap, out of reach (deg)",
                "lost_lock_s": "lost lock in reach (s)"}[k] for k in extra_p]
    p_rows: list[list] = []
    for c, m in zip(names, ms):
        mx = m.get("max_pointing_error_deg")
        row = [c, fmt(m.get("acquisition_time_s"), ".3f", "never"), fmt(m.get("rms_pointing_error_mrad")),
               fmt(m.get("rms_pointing_error_deg")), fmt(None if mx is None else mx * _MRAD_PER_DEG),
               fmt(mx), fmt(m.get("rms_error_at_turns_mrad")), fmt(m.get("max_error_at_turns_deg")),
               fmt(m.get("fov_fraction"), ".4f"), fmt(m.get("fov_fraction_after_acquisition"), ".4f")]
        row += [fmt(m.get(k), ".3f") for k in extra_p]
        p_rows.append(row)
    p_cls: list[list] = [[None] * len(p_head) for _ in names]
    quick = _quick(ms)
    best = best_controller(runs)
    for i, c in enumerate(names):
        if c == best:
            p_cls[i][0] = "best"
    _add_best(p_cls, 1, [m.get("acquisition_time_s") for m in ms])
    for col, key, lower in ((2, "rms_pointing_error_mrad", True), (3, "rms_pointing_error_deg", True),
                            (4, "max_pointing_error_deg", True), (5, "max_pointing_error_deg", True),
                            (6, "rms_error_at_turns_mrad", True), (7, "max_error_at_turns_deg", True),
                            (9, "fov_fraction_after_acquisition", False)):
        _add_best(p_cls, col, [m.get(key) for m in ms], lower=lower, among=quick)
    _add_best(p_cls, 8, [m.get("fov_fraction") for m in ms], lower=False)
    # ---- effort and health
    e_head = ["controller", "peak force (N)", "peak command (N)", "peak leg speed (m/s)", "limits respected"]
    extra_e = [k for k in ("stroke_respected",) if any(k in m for m in ms)]
    e_head += ["stroke respected" for _ in extra_e]
    e_head += ["chatter after acq. (%)", "chatter, whole run (%)", "worst cond. J after acq.", "status"]
    e_rows: list[list] = []
    e_cls: list[list] = []
    for c, m in zip(names, ms):
        run = runs[c]
        lim = (m.get("force_limit_respected"), m.get("speed_limit_respected"))
        lim_ok = None if None in lim else bool(lim[0] and lim[1])
        lim_txt = "n/a" if lim_ok is None else ("yes" if lim_ok else
                                               "NO (" + ", ".join(n for n, ok in zip(("force", "speed"), lim)
                                                                  if not ok) + ")")
        cf, cfr = m.get("chatter_fraction"), m.get("chatter_fraction_run")
        row = [c, fmt(m.get("peak_leg_force_N"), ".4g"), fmt(m.get("peak_command_N"), ".4g"),
               fmt(m.get("peak_leg_speed_m_s"), ".3f"), lim_txt]
        k: list = [None] * 4 + [None if lim_ok is None else ("pass" if lim_ok else "fail")]
        for key in extra_e:
            v = m.get(key)
            row.append(fmt(v))
            k.append(None if v is None else ("pass" if v else "fail"))
        row += [fmt(None if cf is None else 100.0 * cf, ".3g"), fmt(None if cfr is None else 100.0 * cfr, ".3g"),
                fmt(m.get("worst_condition_number_after_acquisition"), ".3g"), run.status]
        k += [None if cf is None else ("pass" if cf < CHATTER_LIMIT else "fail"), None, None,
              None if run.status == "ok" else "fail"]
        e_rows.append(row)
        e_cls.append(k)
    n0 = 5 + len(extra_e)
    for col, key in ((n0, "chatter_fraction"), (n0 + 1, "chatter_fraction_run"),
                     (n0 + 2, "worst_condition_number_after_acquisition")):
        _add_best(e_cls, col, [m.get(key) for m in ms])
    return "\n".join([
        "<h3>Pointing</h3>", _table(p_head, p_rows, cls=p_cls, id="metrics-pointing"),
        "<h3>Effort and health</h3>", _table(e_head, e_rows, cls=e_cls, id="metrics-effort")])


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
        f"<p>The target follows your track: {n} timestamped positions, {tp.length:.1f} m from "
        f"t = {tp.start:g} s to t = {tp.end:g} s (mean speed {tp.length / tp.duration:.2f} m/s), linear in time "
        f"between rows; {len(turns)} turns (heading changes above {sc.turn_angle_deg:g} deg). {roll}</p>",
        _table(["row", "t (s)", "X (m)", "Y (m)"], rows),
        f"<p class='small'>{_e(more)}</p>" if more else "",
    ]


def _aim_point_text(sc: Any) -> str:
    """Where the scenario aims: a fixed height above the ground, or the track's own z."""
    z = sc.target_track.z
    if z is None:
        return (f"{sc.target_height:g} m above the {'intruder' if sc.track is None else 'target'}'s ground position; "
                f"line of sight from P "
                f"(X, -Y, {sc.mount_height - sc.target_height:g}) m in the base frame")
    return (f"the track's z, {min(z):g} to {max(z):g} m above the ground (linear in time); "
            f"line of sight from P (X, -Y, {sc.mount_height:g} - z) m in the base frame")


def _scenario_html(study: Any, design: Design) -> str:
    sc = study.variants.get("walking", next(iter(study.variants.values())))
    g = design.gravity
    parts = [
        "<p>The sentry of paper §9.2: the 3-SPS-1S wrist carries a camera / barrel on its platform <code>u</code> "
        "axis and aims it at " + ("an intruder walking the path of Tab. 2" if sc.track is None else
                                  f"a target moving along {_e(subject('walking', _track_name(study)))}") + ". "
        "Everything is simulated with the full "
        "rigid-body dynamics as the plant (legs, platform, payload), sampled-data control with actuator "
        "limits.</p>",
        "<h3>Device</h3>",
        _table(["quantity", "value"], [
            ["design", f"{design.name} (GA result of §5.1, used by §9)" if design.name == "paper-optimized" else design.name],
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
        _table(["variant", "speed (m/s)", "fix noise (m)", "fix rate (Hz)", "mass error", "roll", "realism", "seed"],
               [[n, f"{s.speed:g}" if s.track is None else "the track's", f"{s.noise:g}",
                 f"{s.fix_rate:g}" if s.noise > 0 else "every step", f"{s.mass_error:+g}",
                 s.roll if isinstance(s.roll, str) else f"{s.roll:g} rad", s.loop_realism.label, s.seed]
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


def _targets_html(tg: Mapping[str, TargetResult], track: str | None = None) -> str:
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
        rows.append([_track_words(t.description, track), thr, r.controller or "n/a", mtxt, verdict_word(p)])
        cls.append([None, None, None, None, "na" if p is None else ("pass" if p else "fail")])
    return _table(["target", "threshold", "controller", "measured", "result"], rows, left=1, cls=cls)


def _claim_word(outcome: str) -> str:
    return {"holds": "holds", "tie": "a tie", "does not hold": "does not hold"}.get(outcome, outcome)


def _track_name(study: Any) -> str | None:
    """The name of the user's track the study ran on (``"user track"`` when it has none); None on Tab. 2."""
    sc = study.variants.get("walking", next(iter(study.variants.values())))
    return None if sc.track is None else (sc.target_track.name or "user track")


def _on(variant: str, track: str | None) -> str:
    """``"the walking intruder"`` on Tab. 2, ``"your track 'NAME'"`` (and the variant) on a user's track."""
    return f"the {variant} intruder" if track is None else subject(variant, track)


def _shown_targets(targets: Mapping[str, TargetResult], track: str | None) -> Mapping[str, TargetResult]:
    """The targets a report lists: on a user's track not those about a variant tied to Tab. 2
    (``TAB2_ONLY_VARIANTS``), which such a run cannot have (they are not "not run")."""
    if track is None:
        return targets
    return {k: r for k, r in targets.items()
            if not (r.passed is None and isinstance(r.target.variant, str) and r.target.variant in TAB2_ONLY_VARIANTS)}


def _track_words(text: str, track: str | None) -> str:
    """A target's Tab. 2 words ("walking intruder (1.4 m/s)") as the user's track's on a track run."""
    if track is None:
        return text
    mine = subject("walking", track)
    return text.replace("walking intruder (1.4 m/s)", mine).replace("walking intruder", mine)


def _summary_html(study: Any, targets: Mapping[str, TargetResult], claims: Sequence[Any], variant: str) -> str:
    """The answer first (``id="summary"``): one paragraph, the best controller per variant, the paper's claim
    per variant and the targets' verdicts, all read from the judged results."""
    trk = _track_name(study)
    rms_target = {r.target.variant: r for r in targets.values()
                  if r.target.metric == "rms_pointing_error_deg" and isinstance(r.target.variant, str)}
    rows, cls = [], []
    for vn, runs in study.runs.items():
        c = best_controller(runs)
        m = (runs[c].metrics or {}) if c else {}
        tr = rms_target.get(vn)
        thr = tr.target.threshold if tr is not None else None
        v = m.get("rms_pointing_error_deg")
        ok = None if thr is None or v is None else v <= thr
        oor = _out_of_reach_words(_longest(runs))
        st = str(runs[c].status) if c else "; ".join(dict.fromkeys(str(r.status) for r in runs.values())) or "n/a"
        rows.append([vn, c or "none acquired", fmt(v), fmt(m.get("rms_pointing_error_mrad")),
                     fmt(m.get("acquisition_time_s"), ".3f", "never"), oor,
                     "n/a" if thr is None else f"<= {thr:g} deg", "n/a" if ok is None else verdict_word(ok), st])
        marks: list[str | None] = [None] * 7
        cls.append(marks + ["na" if ok is None else ("pass" if ok else "fail"),
                            None if st in ("ok", "n/a") else "fail"])
    passed = [r for r in targets.values() if r.passed is True]
    failed = [r for r in targets.values() if r.passed is False]
    b = best_controller(study.runs[variant]) if study.runs.get(variant) else None
    head = []
    if b:
        m = study.runs[variant][b].metrics or {}
        tr = rms_target.get(variant)
        head.append(f"Best on {_e(_on(variant, trk))}: <b>{_e(b)}</b>, RMS pointing error after acquisition "
                    f"{fmt(m.get('rms_pointing_error_deg'))} deg ({fmt(m.get('rms_pointing_error_mrad'))} mrad)"
                    + (f" against the {tr.target.threshold:g} deg target" if tr is not None else "")
                    + f", acquired in {fmt(m.get('acquisition_time_s'), '.3f', 'never')} s.")
    if study.runs.get(variant):
        head.append(f"The target was out of reach for {_out_of_reach_words(_longest(study.runs[variant]))} of the "
                    + (f"{_e(variant)} run." if trk is None else f"run on {_e(_on(variant, trk))}."))
    failing = [f"{_e(vn)}/{_e(c)}: {_e(r.status)}" for vn, runs in study.runs.items() for c, r in runs.items()
               if r.status != "ok"]
    head.append(f"Runs not ok ({len(failing)}): {'; '.join(failing)}." if failing else
                "Every run is ok (ran to the end, acquired within "
                f"{ACQUIRE_WITHIN:g} s of the target's first instant in reach, kept the lock).")
    pc = [f for f in claims if isinstance(f, PaperClaim)]
    claim_table = ""
    if pc:
        held = sum(v.outcome == "holds" for f in pc for v in f.verdicts)
        n = sum(len(f.verdicts) for f in pc)
        head.append(f"The paper's claim (§10): {held} of its {n} parts hold on the "
                    + (f"{' and '.join(_e(f.variant) for f in pc)} intruder{'s' if len(pc) > 1 else ''}" if trk is None
                       else ' and '.join(_e(_on(f.variant, trk)) for f in pc)) + " (table below).")
        crow: list[list] = []
        ccls: list[list] = []
        for j, v0 in enumerate(pc[0].verdicts):
            row: list[str] = [_CLAIM_NAMES.get(v0.claim, v0.claim)]
            k: list[str | None] = [None]
            for f in pc:
                v = f.verdicts[j]
                row.append(_claim_word(v.outcome) + ("" if v.outcome == "holds" or not v.winner else
                                                     f" ({_CLAIM_WINNER.get(v.claim, 'measured')}: {v.winner})"))
                k.append({"holds": "pass", "does not hold": "fail"}.get(v.outcome, "na"))
            crow.append(row)
            ccls.append(k)
        claim_table = _table(["the paper's claim (§10)", *[_on(f.variant, trk).removeprefix("the ") for f in pc]],
                             crow, cls=ccls,
                             left=len(pc) + 1, id="claims")
    if targets:
        head.append(f"Targets: {len(passed)} of {len(targets)} pass"
                    + (f"; failing: {', '.join(_e(_target_name(r.target.key, trk)) for r in failed)}"
                       if failed else "") + ".")
    tg = "".join(
        f"<span class='{'na' if r.passed is None else ('pass' if r.passed else 'fail')}' "
        f"style='display:inline-block;margin:0.15em 0.3em 0.15em 0;padding:0 0.4em;border-radius:3px'>"
        f"{_e(_target_name(k, trk))}: {verdict_word(r.passed)}</span>" for k, r in targets.items())
    return "\n".join([
        "<section id='summary'><h2>Summary</h2>",
        "<p>" + " ".join(head) + "</p>",
        _table(["variant", "best controller", "RMS (deg)", "RMS (mrad)", "acquisition (s)", "out of reach",
                "RMS target", "verdict", "status"], rows, cls=cls, left=2, id="best"),
        claim_table,
        f"<p>{tg}</p>" if tg else "",
        "<p class='small'>Best: the lowest RMS pointing error after acquisition among the controllers that "
        f"acquire within {ACQUIRE_WITHIN:g} s. Details: <a href='#metrics'>metrics</a>, "
        "<a href='#targets'>targets</a>, <a href='#findings'>findings</a>, <a href='#model'>what is modelled</a>"
        ".</p>",
        "</section>"])


def _longest(runs: Mapping[str, Any]) -> Mapping[str, Any]:
    """The metrics of the longest of ``runs`` (controller -> ScenarioRun; {} if none has metrics): the time the
    true target is out of reach is the track's, the same for every run that went to the end."""
    ms = [r.metrics for r in runs.values() if r.metrics]
    return max(ms, key=lambda m: m.get("duration_s") or 0.0) if ms else {}


def _out_of_reach_words(m: Mapping[str, Any]) -> str:
    """``"1.04 s (17 %)"``: a run's time with the target out of reach and its fraction of the run."""
    s, d = m.get("out_of_reach_s"), m.get("duration_s")
    if s is None:
        return "n/a"
    frac = m.get("out_of_reach_fraction")
    if frac is None:
        frac = s / d if d else 0.0
    return f"{fmt(s, '.3g')} s ({100 * frac:.3g} %)"


#: The parts of the paper's claim (§10) in words.
_CLAIM_NAMES = {"pid_poorest": "PID poorest", "fuzzy_pd_fastest": "fuzzy PD fastest",
                "fuzzy_smc_most_accurate_at_turns": "fuzzy sliding mode most accurate at the turns"}
#: What the measured winner of each part of the claim is.
_CLAIM_WINNER = {"pid_poorest": "poorest", "fuzzy_pd_fastest": "fastest",
                 "fuzzy_smc_most_accurate_at_turns": "most accurate"}
#: Short names of the targets in the summary.
_TARGET_NAMES = {"walking_rms": "walking RMS", "running_rms": "running RMS", "acquisition": "acquisition",
                 "limits": "actuator limits (all runs)", "no_aborts": "every run ok: no abort, no tracking failure (all runs)",
                 "chatter": "chatter (all runs)"}


def _target_name(key: str, track: str | None) -> str:
    """A target's short name in the summary; on a user's track "RMS" and not "walking RMS"."""
    name = _TARGET_NAMES.get(key, key)
    return name.removeprefix("walking ") if track is not None else name


def _model_html(study: Any) -> str:
    """What is modelled and what is not: the plant, the realism options used, the idealisations left."""
    used = sorted({p for s in study.variants.values() for p in s.loop_realism.options})
    opts = {"encoders": "encoders: leg lengths quantised to 1 µm with 0.3 µm RMS noise; the controller's orientation "
                        "from forward-kinematics tracking, its rates from a filter",
            "latency": "latency: the encoder readings reach the controller one control period late",
            "friction": "friction: the actuator force lags the command (first order, 2 ms); 5 N Coulomb + "
                        "10 N s/m viscous friction in each leg"}
    used_txt = ("; ".join(_e(opts.get(u, u)) for u in used) if used else
                "none in this report (every variant ran the ideal loop; <code>--variants encoders+friction+latency</code> "
                "adds them)")
    return "\n".join([
        "<h2 id='model'>What is modelled and what is not</h2>",
        "<ul class='model'>",
        "<li><b>Modelled:</b> the full rigid-body dynamics of the legs, platform and payload (the plant), "
        "gravity for the hanging mount, sampled-data control (one command per control period, held), the "
        "actuator force limit (commands saturated) and the speed limit (checked), the leg stroke.</li>",
        f"<li><b>Realism options used:</b> {used_txt}.</li>",
        "<li><b>Ideal:</b> rigid links and platform (no elasticity, no vibration); joints without backlash or "
        "play; no friction in the spherical and universal joints (and none in the legs without "
        "<code>friction</code>); the actuator is a force source (no motor, current loop or supply limits; "
        "without <code>friction</code> the force follows the command at once).</li>",
        "<li><b>Ideal:</b> a perfect mount (rigid, level, at its nominal height) and a geometry known exactly "
        "(no calibration error); the controllers' model equals the plant except in the mass-error variants.</li>",
        "<li><b>Ideal:</b> exact joint state without <code>encoders</code>; no delay between measuring and "
        "commanding without <code>latency</code>.</li>",
        "<li><b>Target model:</b> a point moving linearly between the track's positions ("
        + ("Tab. 2 at a constant speed by default" if _track_name(study) is None else
           "your track's rows, at their times") + "), aimed at a fixed height; its fixes exact at every control step, or noisy at a fix "
        "rate (<code>noisy_fixes</code>, Kalman-filtered); no occlusion, no detection delay, no image "
        "processing.</li>",
        "</ul>"])


def write_html_report(study: Any, path: str | os.PathLike, *, targets: Mapping[str, TargetResult],
                      findings: Sequence[str] = (), tunings: Mapping[str, tuple[float, Any]] | None = None,
                      figures: Sequence[str] = (), design: Design | None = None, variant: str = "walking",
                      files: Sequence[str] = (), note: str = "",
                      realism_costs: Sequence[RealismCost] = (), claims: Sequence[Any] = (),
                      animation: str | None = None, animated: str | None = None,
                      animation_window: tuple[float, float] | None = None) -> str:
    """Write the self-contained HTML report of a study (inline CSS, figures as base64 data URIs).

    The summary comes first (``id="summary"``: the best controller per variant, the paper's claim, the
    targets' verdicts), then what is modelled and what is not, the animation, the scenario and the tables
    (best values marked), the findings and the figures.  The page is responsive: tables scroll inside
    their own box, images scale to the width.

    Parameters
    ----------
    study : SentryStudy
    path : path-like
    targets : the judged targets (:func:`parawrist.assessment.judge`), key -> TargetResult
    findings : the findings as sentences (:func:`parawrist.report.text.findings_text`)
    tunings : controller -> (bandwidth, rad/s; tuned controller), from
        :func:`parawrist.sentry.study.tuned_controllers` (the gains table; empty when None)
    figures : PNG paths to embed (read now), captioned by their file names
    design : the device (default the study's, ``study.design``)
    variant : the variant of the main metrics table (default walking, else the first run)
    files : names of the other files written with the report, listed at the end
    note : a line added under the title (e.g. how the report was produced)
    realism_costs : what each realism variant costs against its base
        (:func:`parawrist.assessment.realism_costs`); a table when there are any
    claims : the findings as data (:attr:`parawrist.assessment.Assessment.findings`); their
        :class:`~parawrist.assessment.PaperClaim` entries are summarised at the top
    animation : path of an animated GIF to embed (:func:`parawrist.report.animation.animate_run`), optional
    animated : the controller the animation shows (for its caption)
    animation_window : (t0, t1) s, the window the animation shows (``--animate-window``; for its caption),
        None for the default (the first slew and the worst moment)
    """
    design = study.design if design is None else design
    if variant not in study.runs:
        variant = next(iter(study.runs))
    trk = _track_name(study)
    targets = _shown_targets(targets, trk)
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">', _VIEWPORT,
           "<title>parawrist sentry study</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>Sentry study: aiming the 3-SPS-1S wrist at an intruder (paper §9)</h1>" if trk is None else
           f"<h1>Sentry study: aiming the 3-SPS-1S wrist along {_e(_on('walking', trk))} (the sentry of paper §9)"
           "</h1>"]
    if note:
        out.append(f"<p class='small'>{_e(note)}</p>")
    out.append(_summary_html(study, targets, claims, variant))
    if animation is not None:
        when = ("the first slew, then a window around the run's worst moment (its largest pointing error after the "
                "slew)" if animation_window is None else
                f"from t = {animation_window[0]:g} s to {animation_window[1]:g} s")
        out.append("<h2 id='animation'>Animation</h2>")
        out.append(_embed(animation, f"{animated or 'one controller'}, {_on(variant, trk).removeprefix('the ')}: "
                                     "the wrist hanging under "
                                     "its mount (legs orange, platform green, barrel blue, line of sight red), the "
                                     "ground map and a close-up around the target with the field of view; "
                                     f"{when}, in real time."))
    out.append(_model_html(study))
    out += ["<h2>Scenario</h2>", _scenario_html(study, design)]

    out.append(f"<h2 id='metrics'>Metrics, {_e(_on(variant, trk).removeprefix('the '))}</h2>")
    out.append("<p class='small'>Bold and underlined: the best controller (its name) and the best value of each "
               f"column; the accuracy columns count only the controllers that acquire within {ACQUIRE_WITHIN:g} s "
               "(a controller that acquires late tracks an easier part of the path).</p>")
    out.append(_metrics_tables(study.runs[variant]))
    out.append("<p class='small'>Acquisition: the first instant the pointing error enters the camera's field of "
               "view and stays there for 0.5 s. Tracking metrics (after acquisition) start at the end of that hold. "
               "Turns: within 1 s of the instants where the track's heading changes by more than the turn angle "
               "(20 deg by default" + ("; on Tab. 2, points 2, 3, 4, 7, 8 and 9" if trk is None else "")
               + "). Peak force: the mean applied leg force over a control "
               "period; peak command: the commanded force. Condition number: of the Jacobian J. Out of reach: the "
               "time the target could not be pointed at by any feasible orientation; re-acq.: the time to re-acquire "
               "it when it returns; gap: the largest difference, while out of reach, between the pointing error and the "
               "least error of a safe aim along the boundary.</p>")

    out.append("<h2 id='targets'>Targets</h2>")
    out.append("<p>The best controller of a variant is the one with the lowest RMS pointing error after "
               f"acquisition among those that acquire within {ACQUIRE_WITHIN:g} s.</p>")
    out.append(_targets_html(targets, trk))

    out.append("<h2>Variants</h2>")
    for vn, runs in study.runs.items():
        out.append(f"<h3>{_e(vn)}</h3>")
        r: list[list] = []
        k: list[list] = []
        ms = [run.metrics or {} for run in runs.values()]
        for (c, run), m in zip(runs.items(), ms):
            r.append([c, fmt(m.get("rms_pointing_error_mrad")), fmt(m.get("rms_pointing_error_deg")),
                      fmt(m.get("acquisition_time_s"), ".3f", "never"), fmt(m.get("fov_fraction"), ".4f"),
                      fmt(m.get("peak_leg_speed_m_s"), ".3f"), run.status])
            k.append([None, None, None, None, None, None, None if run.status == "ok" else "fail"])
        quick = _quick(ms)
        best = best_controller(runs)
        for i, c in enumerate(runs):
            if c == best:
                k[i][0] = "best"
        _add_best(k, 1, [m.get("rms_pointing_error_mrad") for m in ms], among=quick)
        _add_best(k, 2, [m.get("rms_pointing_error_deg") for m in ms], among=quick)
        _add_best(k, 3, [m.get("acquisition_time_s") for m in ms])
        _add_best(k, 4, [m.get("fov_fraction") for m in ms], lower=False)
        out.append(_table(["controller", "RMS after acq. (mrad)", "RMS after acq. (deg)", "acquisition (s)",
                           "in FOV, whole run", "peak leg speed (m/s)", "status"], r, cls=k))

    if realism_costs:
        out.append("<h2>Cost of each realism option</h2>")
        out.append(_costs_html(realism_costs))

    out.append("<h2 id='findings'>Findings</h2>")
    out.append("<ul>" + "".join(f"<li>{_e(f)}</li>" for f in findings) + "</ul>" if findings else
               "<p>No findings (the variants they need were not run).</p>")

    out.append("<h2>Figures</h2>")
    if figures:
        for fpath in figures:
            name = os.path.basename(fpath)
            out.append(_embed(fpath, (_TRACK_CAPTIONS if trk is not None else {}).get(name) or
                              _CAPTIONS.get(name, name)))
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

    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">', _VIEWPORT,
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
                parts = [f"{fmt(v)} deg", f"chatter {fmt(None if cf is None else 100 * cf, '.2g')} %"]
                parts += [] if oor is None else [f"out of reach {oor:.1f} s"]
                parts += [] if lim else ["LIMIT"]
                parts += [] if st == "ok" else ["ABORTED (below)" if is_abort(st) else f"{st.upper()} (below)"]
                # each metric with its unit on one line: the cell breaks only between metrics
                txt = _Html(", ".join(f"<span class='nw'>{_e(x)}</span>" for x in parts))
                bad = (st != "ok" or not lim or (cf is not None and cf >= CHATTER_LIMIT)
                       or (v is not None and t is not None and v > t))
                row.append(txt)
                k.append("fail" if bad else None)
            rows.append(row)
            cls.append(k)
        out.append(_table(header, rows, cls=cls))
    ab = summary["aborted"]
    if ab:
        out.append("<h2>Aborted or failed runs</h2><p class='small'>Status not ok: a simulation abort, or a run "
                   "that ran to the end but did not acquire (<code>not_acquired</code>), acquired more than "
                   f"{ACQUIRE_WITHIN:g} s after the target was first in reach (<code>late_acquisition</code>), lost "
                   "the target while it was in reach (<code>lost_lock</code>) or tracked the wrong assembly mode "
                   "(<code>branch_error</code>).</p><ul class='small'>" +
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
            name = os.path.basename(fpath)
            out.append(_embed(fpath, _CAPTIONS.get(name, name)))
    out.append("</body></html>")
    return atomic_write_text(path, "\n".join(out) + "\n")


_CAPTIONS = {
    "chatter.png": "Chatter of every controller: the fraction of control steps (rolling 1 s window) at which a leg's "
                   "commanded force reverses its change by more than 5 N, with the 1 % line (top), and the largest "
                   "change of a leg's command from one step to the next (bottom).",
    "robustness_tracks.png": "The battery's tracks on the ground map (X forward, Y left) with the mount at the origin.",
    "fig6_pid.png": "In the manner of Fig. 6: PID, Euler-angle errors (top) and leg-length errors (bottom); "
                    "left the slew onto the target (zoomed on the transient), right the tracking phase.",
    "fig8_ground_map.png": "In the manner of Fig. 8: the intruder's path on the ground map with the 12 points of "
                           "Tab. 2, the mount at the origin and where each controller's barrel points (its "
                           "intersection with the plane of the aim point); at this scale the controllers' aim "
                           "points lie on the path, so the right panel shows how far each one's line of fire "
                           "passes from the intruder (range x pointing error, cm, log scale) along the path.",
    "forces.png": "Applied leg forces per controller (one row each) against the 100 N actuator limit (dashed); "
                  "shaded: the control periods whose command was limited. Left the slew, right the whole run.",
    "legs.png": "Leg lengths per controller against the stroke (dashed) and the safe set's 2 mm margin (dotted).",
    "leg_speed.png": "Leg speeds per controller against the 0.5 m/s actuator limit (dashed).",
    "fig9_fuzzy_pd.png": "In the manner of Fig. 9: fuzzy PD, Euler-angle errors ω (roll), φ (pitch), ψ (yaw).",
    "fig11_fuzzy_smc.png": "In the manner of Fig. 11: fuzzy sliding mode, Euler-angle errors.",
    "pointing_error.png": "Pointing error, one panel per controller (log scale; the other controllers in grey "
                          "behind), with the field of view, the 0.1 deg target and the times the intruder reaches "
                          "the Tab. 2 points.",
    "variants.png": "RMS pointing error after acquisition per controller per variant (log scale).",
}


#: The captions that differ on a user's track (no Tab. 2 points, the track's own rows).
_TRACK_CAPTIONS = {
    "fig8_ground_map.png": "In the manner of Fig. 8: your track on the ground map with its rows numbered (a long "
                           "track: one row in k), the mount at the origin and where each controller's barrel points "
                           "(its intersection with the plane of the aim point); the right panel shows how far each "
                           "one's line of fire passes from the target (range x pointing error, cm, log scale) along "
                           "the track.",
    "pointing_error.png": "Pointing error, one panel per controller (log scale; the other controllers in grey "
                          "behind), with the field of view and the 0.1 deg target, on your track.",
}
