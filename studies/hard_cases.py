"""Hard cases of the sentry (issue 18, "What it must show"): a target circling the mount, a walk under it,
a GPS glitch and a design 1.3 times taller, every controller, ideal and ``encoders+friction+latency``.

The cases (each run by :func:`parawrist.sentry.scenario.run_scenario` on the sentry design, one reference per
case shared by the controllers and variants; the metrics are the scenario's, :func:`scenario_metrics`):

* ``circle_6``, ``circle_2``: a target circling the foot of the mount at 3 m radius, at 6 m/s and at 2 m/s
  (rows every 20 ms).  At 3 m it is in reach over about 100 deg of bearing in front only (0.9 s of a lap at
  6 m/s): the aim must wait where it comes back (the ``anticipating`` samples) and re-acquire within 1 s of
  each return;
* ``under``: a walk straight under the mount, ``t,x,y`` rows ``0,10,0`` and ``10,-10,0`` (2 m/s): the instant
  under the mount is out of reach, not an error; out of reach the aim follows the reach boundary;
* ``glitch``: a 10 Hz track of noisy fixes (0.2 m) of a walk 16 m in front of the mount with one fix 20 m off
  (4 s after the start), against the same fixes without the glitch (``clean``): the Kalman filter's
  innovation gate refuses it (``rejected_fixes``) and the lock costs no more than on the clean track;
* ``tall``: the sentry design with ``h`` 1.3 times the default (``{"h": 0.32721}``): the sentry refuses it
  with a message naming the stroke, the safe set's margin, the home pose's legs and what to change.  The stroke
  set exactly as the message says (its maximum to the value given) is accepted, but its home pose then sits on
  the safe set's edge and the design reaches almost none of Tab. 2 (its fraction in reach is reported; its aim
  reference takes ~70 ms per control sample, so it is not run); the design with the stroke moved up with the
  home pose's legs (the default's travel about home kept, the maximum above the message's bound, the
  cylinder and piston lengthened to hold it) tracks Tab. 2 walking.

Per run (the JSON summary ``summary.json`` and the table): the status, the acquisition and worst
re-acquisition time (s), the chatter fraction after acquisition, the boundary gap (deg; the metrics'
``out_of_reach_error_gap_deg``: the largest ``|pointing error - distance to the reach boundary|`` out of reach
after acquisition, the settling after each exit and the flagged departures (``aim_jump``) left out), the
number of flagged departures, the lost lock (s), the time out of reach (s) and the rejected fixes.  One
figure per case (``FIGURES``): the pointing error against time per controller, the out-of-reach intervals
shaded and the ``anticipating`` samples marked; a top view of the track and the aim for the circles and the
walk under the mount, the fixes with the refused ones marked for the glitch
(:mod:`parawrist.report.hard_cases`).

The glitch is put into the scenario's fixes by replacing :func:`parawrist.sentry.scenario.noisy_fixes` for the
duration of those runs (:func:`glitch_in_fixes`; the scenario has no option for fixes of one's own), as
``tests/test_gating.py`` does.

Full: circles of 5 laps (15.7 s) and 3 laps (28.3 s), the 10 s walk under the mount, the glitch with seeds 0-2,
the tall design on the whole of Tab. 2 (55 s): 100 runs, about 2-3 min on 2 loaded cores.  ``--quick``: 2 laps
and 1.25 laps, seed 0, the first 12 s of Tab. 2: 60 runs, about 40 s.  Outputs (figures, ``summary.json``)
in ``--out DIR`` (default ``out/hard_cases``; ``--quick``: ``out/hard_cases_quick``).  Progress on stderr.
Quoted in issue 18 ("What it must show") and ``tests/test_hard_cases.py``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any
from unittest import mock

import numpy as np

from parawrist.aiming import line_of_sight
from parawrist.control.controllers import CONTROLLERS
from parawrist.design import Design
from parawrist.errors import UnreachableError
from parawrist.sentry import scenario as scenario_module
from parawrist.sentry.path import tab2_path
from parawrist.sentry.reference import check_start_pose, kalman_track, noisy_fixes
from parawrist.sentry.scenario import Scenario, ScenarioRun, build_reference, run_scenario, sentry_design
from parawrist.sentry.track import Track
from parawrist.workspace.reach import reachable

from . import Result, Table, study_main

#: The loop variants: label -> the scenario's ``realism`` ("" is the ideal loop).
VARIANTS = {"ideal": "", "encoders+friction+latency": "encoders+friction+latency"}
#: m, the circles' radius about the foot of the mount (issue 18: just outside the reach but in front).
CIRCLE_RADIUS = 3.0
#: s, the circles' row spacing (a CSV-like track, as ``tests/test_anticipation.py``).
CIRCLE_STEP = 0.02
#: The walk under the mount: the issue's ``t,x,y`` rows (2 m/s, straight through the foot of the mount).
UNDER_ROWS = ((0.0, 10.0, 0.0), (10.0, -10.0, 0.0))
#: The glitch case (``tests/test_gating.py``): a 10 Hz walk 16 m in front of the mount, 0.2 m fixes, one fix
#: ``GLITCH_JUMP`` m off along X, ``GLITCH_AT`` s after the start.
GLITCH_WALK = ((16.0, 8.0), (16.0, -8.0))
GLITCH_SPEED = 1.4
GLITCH_RATE = 10.0
GLITCH_NOISE = 0.2
GLITCH_AT = 4.0
GLITCH_JUMP = 20.0
#: The tall design: the sentry design with ``h`` 1.3 times the default (0.2517 m), issue 18.
TALL_OVERRIDE = {"h": 0.32721}
#: s, the part of Tab. 2 the quick run walks with the changed tall design.
QUICK_TAB2 = 12.0
#: The figures' file names, per case.
FIGURES = {"circle_6": "circle_6.png", "circle_2": "circle_2.png", "under": "under.png", "glitch": "glitch.png",
           "tall": "tall.png"}
SUMMARY = "summary.json"
#: Where the outputs go by default (``--out``).
DEFAULT_OUT = os.path.join("out", "hard_cases")
#: The message's instruction: which end of the stroke to move, and to where (``start_pose_problem``).
_STROKE_ADVICE = re.compile(r"make the stroke's (minimum|maximum) (?:at most|at least) ([0-9.]+) m")
_TRACK_ADVICE = re.compile(r"stroke \[([0-9.]+), ([0-9.]+)\] m, with cylinder_length ([0-9.]+) m and "
                           r"piston_length ([0-9.]+) m")


# ---------------------------------------------------------------------------- the tracks
def circle_track(speed: float, *, laps: float, radius: float = CIRCLE_RADIUS, step: float = CIRCLE_STEP,
                 name: str | None = None) -> Track:
    """A target circling the foot of the mount anticlockwise from (``radius``, 0) m at ``speed`` m/s for ``laps``
    laps, one row every ``step`` s (as a CSV track would be)."""
    t = np.arange(0.0, laps * 2.0 * math.pi * radius / speed + 1e-9, step)
    a = speed / radius * t
    return Track(t=t, xy=np.c_[radius * np.cos(a), radius * np.sin(a)], name=name or f"circle {speed:g} m/s")


def under_track() -> Track:
    """The issue's walk straight under the mount: rows ``0,10,0`` and ``10,-10,0`` (t s, x m, y m)."""
    rows = np.asarray(UNDER_ROWS)
    return Track(t=rows[:, 0], xy=rows[:, 1:], name="under the mount")


def glitch_walk() -> Track:
    """The glitch case's walk: 16 m in front of the mount, from Y = 8 to -8 m at 1.4 m/s (11.4 s)."""
    return Track.from_waypoints(GLITCH_WALK, GLITCH_SPEED, name="walk 16 m in front")


def tab2_head(duration: float | None) -> Track:
    """Tab. 2 walked at 1.4 m/s, whole (``duration`` None) or its first ``duration`` s (cut at that time)."""
    full = tab2_path(1.4)
    if duration is None or duration >= full.duration:
        return full
    keep = full.t < duration
    t = np.r_[full.t[keep], duration]
    return Track(t=t, xy=np.vstack([full.xy[keep], full.position(duration)]), name=f"tab2, first {duration:g} s")


def glitchy_fixes(path: Track, *, rate: float = 25.0, sigma: float = 0.2,
                  seed: int | np.random.Generator = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~parawrist.sentry.reference.noisy_fixes` with the fix nearest after ``GLITCH_AT`` s moved
    ``GLITCH_JUMP`` m along X: times (m,) s, positions (m, 2) m."""
    t, xy = noisy_fixes(path, rate=rate, sigma=sigma, seed=seed)
    xy = xy.copy()
    xy[np.searchsorted(t, path.start + GLITCH_AT), 0] += GLITCH_JUMP
    return t, xy


@contextlib.contextmanager
def glitch_in_fixes() -> Iterator[None]:
    """Within the block, every scenario's noisy fixes carry the glitch (:func:`glitchy_fixes`)."""
    with mock.patch.object(scenario_module, "noisy_fixes", glitchy_fixes):
        yield


def scenario_fixes(scenario: Scenario, *, glitch: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fixes a noisy scenario's target filter gets (with or without the glitch) and which of them its
    innovation gate refuses: times (m,) s, positions (m, 2) m, refused (m,) bool (as ``run_scenario`` counts)."""
    make = glitchy_fixes if glitch else noisy_fixes
    t, xy = make(scenario.target_track, rate=scenario.fix_rate, sigma=scenario.noise, seed=scenario.seed)
    k = scenario.kalman
    kt = kalman_track(t, xy, t[-1:], sigma=max(scenario.noise, 1e-3) if k.sigma is None else k.sigma,
                      accel_psd=k.accel_psd, lead=k.lead)
    return t, xy, np.asarray(kt.rejected, dtype=bool)


# ---------------------------------------------------------------------------- the tall design
def tall_design() -> Design:
    """The sentry design with ``TALL_OVERRIDE`` (``h`` 1.3 times the default)."""
    return sentry_design().replace(**TALL_OVERRIDE)


def refusal(design: Design, scenario: Scenario | None = None) -> str | None:
    """The sentry's refusal of ``design`` (the :class:`~parawrist.errors.UnreachableError` of the start-pose check
    every sentry entry point makes before any work, :func:`~parawrist.sentry.reference.check_start_pose`), None if
    it is accepted."""
    try:
        check_start_pose(design, (Scenario() if scenario is None else scenario).q0)
    except UnreachableError as e:
        return str(e)
    return None


def as_advised(design: Design, message: str) -> Design:
    """``design`` with its stroke changed exactly as the refusal ``message`` says ("make the stroke's maximum at
    least X m": the maximum set to X); ``ValueError`` if the message gives no such advice."""
    m = _STROKE_ADVICE.search(message)
    if m is None:
        raise ValueError(f"message: no advice on the stroke in {message!r}")
    lo, hi = design.stroke
    end, value = m.group(1), float(m.group(2))
    return design.replace(stroke=(lo, value) if end == "maximum" else (value, hi))


def as_advised_to_track(design: Design, message: str) -> Design:
    """``design`` changed as the refusal ``message`` advises for tracking ("stroke [a, b] m, with
    cylinder_length c m and piston_length p m"); ``ValueError`` if the message gives no such advice."""
    m = _TRACK_ADVICE.search(message)
    if m is None:
        raise ValueError(f"message: no advice on tracking in {message!r}")
    lo, hi, cyl, pis = (float(x) for x in m.groups())
    return design.replace(stroke=(lo, hi), cylinder_length=cyl, piston_length=pis)


def moved_with_home(design: Design, base: Design) -> Design:
    """``design`` with the stroke of ``base`` moved by the growth of the home pose's legs (``base``'s travel
    about home kept; the maximum then satisfies the refusal's "at least"), the cylinder and the piston
    lengthened in proportion to hold it (``Design`` refuses a stroke longer than cylinder + piston)."""
    grow = design.home_leg_length - base.home_leg_length
    lo, hi = base.stroke
    scale = (hi + grow) / hi
    return design.replace(stroke=(round(lo + grow, 5), round(hi + grow, 5)),
                          cylinder_length=round(base.cylinder_length * scale, 5),
                          piston_length=round(base.piston_length * scale, 5))


def reachable_fraction(design: Design, track: Track, *, every: float, scenario: Scenario | None = None) -> float:
    """The fraction of ``track``'s lines of sight, sampled every ``every`` s, that ``design`` can reach (any roll,
    the safe set's margin): :func:`parawrist.workspace.reach.reachable`."""
    sc = Scenario(track=track) if scenario is None else scenario
    t = np.arange(track.start, track.end + 1e-9, every)
    xy = track.position(t)
    los = line_of_sight(xy[:, 0], xy[:, 1], mount_height=sc.mount_height,
                        target_height=track.aim_height(t, default=sc.target_height))
    return float(np.mean(reachable(design, los).ok))


# ---------------------------------------------------------------------------- one case
@dataclass
class Case:
    """One hard case: its runs (variant label -> controller -> ScenarioRun), their rows, and what the figure
    needs."""

    name: str
    title: str
    scenario: Scenario
    runs: dict[str, dict[str, ScenarioRun]] = field(default_factory=dict)
    rows: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)


def run_row(run: ScenarioRun) -> dict[str, Any]:
    """The summary of one run: status, acquisition and re-acquisition (s), chatter fraction, boundary gap (deg)
    and flagged departures, lost lock and time out of reach (s), rejected fixes, the limits respected."""
    m = run.metrics
    assert m is not None  # run_scenario sets them
    ref = run.reference
    return {"status": run.status, "acquisition_time_s": m.acquisition_time_s,
            "reacquisition_time_s": m.reacquisition_time_s, "chatter_fraction": m.chatter_fraction,
            "boundary_gap_deg": m.out_of_reach_error_gap_deg, "departures_flagged": int(np.count_nonzero(ref.aim_jump)),
            "anticipating_s": float(np.count_nonzero(ref.anticipating) * (ref.t[1] - ref.t[0])),
            "lost_lock_s": m.lost_lock_s, "out_of_reach_s": m.out_of_reach_s, "rejected_fixes": m.rejected_fixes,
            "max_pointing_error_deg": m.max_pointing_error_deg,
            "limits_respected": bool(m.stroke_respected and m.force_limit_respected and m.speed_limit_respected)}


Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    pass


def run_case(name: str, title: str, scenario: Scenario, *, design: Design | None = None,
             controllers: Sequence[str] = CONTROLLERS, variants: Mapping[str, str] = VARIANTS,
             progress: Progress = _quiet) -> Case:
    """Every controller on ``scenario`` (``design``: default the sentry's) in every variant, one reference."""
    design = sentry_design() if design is None else design
    case = Case(name, title, scenario)
    t0 = time.perf_counter()
    ref = build_reference(design, scenario)
    progress(f"{name}: reference of {scenario.target_track.duration:.1f} s in {time.perf_counter() - t0:.1f} s")
    for label, realism in variants.items():
        sc = replace(scenario, realism=realism)
        case.runs[label], case.rows[label] = {}, {}
        for c in controllers:
            t1 = time.perf_counter()
            run = run_scenario(c, sc, design=design, reference=ref)
            case.runs[label][c] = run
            case.rows[label][c] = run_row(run)
            r = case.rows[label][c]
            progress(f"{name} / {label} / {c}: {r['status']}, chatter {100 * r['chatter_fraction']:.2f} %, "
                     f"{time.perf_counter() - t1:.1f} s")
    return case


def circling(speed: float, *, laps: float, progress: Progress = _quiet, **kw: Any) -> Case:
    """The target circling the mount at ``speed`` m/s for ``laps`` laps (:func:`circle_track`)."""
    tr = circle_track(speed, laps=laps, name=f"circle_{speed:g}")
    return run_case(f"circle_{speed:g}", f"A target circling the mount at {CIRCLE_RADIUS:g} m radius, {speed:g} m/s, "
                    f"{laps:g} laps", Scenario(track=tr), progress=progress, **kw)


def under(*, progress: Progress = _quiet, **kw: Any) -> Case:
    """The walk straight under the mount (:func:`under_track`)."""
    return run_case("under", "A walk straight under the mount (t,x,y: 0,10,0 / 10,-10,0)",
                    Scenario(track=under_track()), progress=progress, **kw)


def glitch(seed: int = 0, *, progress: Progress = _quiet, **kw: Any) -> tuple[Case, Case]:
    """The glitch case and its clean twin (the same noisy fixes without the glitch), seed ``seed``."""
    sc = Scenario(track=glitch_walk(), noise=GLITCH_NOISE, fix_rate=GLITCH_RATE, seed=seed)
    what = (f"a {GLITCH_RATE:g} Hz track of {GLITCH_NOISE:g} m fixes, seed {seed}")
    clean = run_case(f"clean_seed{seed}", f"The clean track: {what}", sc, progress=progress, **kw)
    with glitch_in_fixes():
        bad = run_case(f"glitch_seed{seed}", f"One fix {GLITCH_JUMP:g} m off at {GLITCH_AT:g} s in {what}", sc,
                       progress=progress, **kw)
    for case, g in ((clean, False), (bad, True)):
        case.extra["fixes"] = scenario_fixes(sc, glitch=g)
    return bad, clean


def tall(*, quick: bool, progress: Progress = _quiet, **kw: Any) -> Case:
    """The tall design: its refusal; the design with the stroke's end set exactly as the refusal says (accepted,
    and how much of Tab. 2 it can reach); then the design changed as the refusal advises for tracking (the
    stroke moved up with the home pose's legs, :func:`as_advised_to_track`, :func:`moved_with_home`) on Tab. 2
    walking.""" 
    design = tall_design()
    track = tab2_head(QUICK_TAB2 if quick else None)
    message = refusal(design, Scenario(track=track))
    if message is None:
        raise RuntimeError("the tall design was not refused: the case no longer shows what it should")
    progress(f"tall: refused: {message}")
    minimal = as_advised(design, message)
    minimal_refusal = refusal(minimal, Scenario(track=track))
    minimal_reach = reachable_fraction(minimal, track, every=2.0 if quick else 0.5)
    progress(f"tall: the stroke {minimal.stroke} m as advised: "
             f"{'accepted' if minimal_refusal is None else 'refused'}, {100 * minimal_reach:.0f} % of the track in reach")
    changed = as_advised_to_track(design, message)
    if changed != moved_with_home(design, sentry_design()):
        raise RuntimeError("the refusal's advice for tracking is not the preset's travel moved with the home legs")
    case = run_case("tall", f"The tall design (h = {TALL_OVERRIDE['h']:g} m), the stroke moved up with the home legs to "
                    f"[{changed.stroke[0]:g}, {changed.stroke[1]:g}] m, Tab. 2 walking ({track.duration:.1f} s)",
                    Scenario(track=track), design=changed, progress=progress, **kw)
    case.extra.update(refusal=message, design=design, minimal=minimal, minimal_refusal=minimal_refusal,
                      minimal_reachable_fraction=minimal_reach, changed=changed)
    return case


def hard_cases(quick: bool, *, progress: Progress = _quiet, **kw: Any) -> dict[str, Case]:
    """Every case (the glitch's clean twins too), by name."""
    cases: dict[str, Case] = {}
    for speed, laps in ((6.0, 2.0 if quick else 5.0), (2.0, 1.25 if quick else 3.0)):
        c = circling(speed, laps=laps, progress=progress, **kw)
        cases[c.name] = c
    cases["under"] = under(progress=progress, **kw)
    for seed in ((0,) if quick else (0, 1, 2)):
        bad, clean = glitch(seed, progress=progress, **kw)
        cases[bad.name], cases[clean.name] = bad, clean
    cases["tall"] = tall(quick=quick, progress=progress, **kw)
    return cases


# ---------------------------------------------------------------------------- outputs
def write_outputs(cases: Mapping[str, Case], out: str | os.PathLike) -> list[str]:
    """The figures (:data:`FIGURES`) and ``summary.json`` of ``cases`` in ``out``; the written paths."""
    from parawrist.report import hard_cases as figs

    written: list[str] = []
    for name in ("circle_6", "circle_2", "under"):
        if name in cases:
            c = cases[name]
            written += figs.case_figure(c.runs, os.path.join(out, FIGURES[name]), scenario=c.scenario, title=c.title)
    glitches = sorted(n for n in cases if n.startswith("glitch_seed"))
    if glitches:
        bad, clean = cases[glitches[0]], cases["clean" + glitches[0][len("glitch"):]]
        t, xy, rejected = bad.extra["fixes"]
        written += figs.glitch_figure(bad.runs, clean.runs, os.path.join(out, FIGURES["glitch"]),
                                      fixes=(t, xy), rejected=rejected, track=bad.scenario.target_track,
                                      glitch_time=bad.scenario.target_track.start + GLITCH_AT, title=bad.title)
    if "tall" in cases:
        c = cases["tall"]
        written += figs.case_figure(c.runs, os.path.join(out, FIGURES["tall"]), scenario=c.scenario, title=c.title,
                                    top_view=False, note="Refused first: " + c.extra["refusal"])
    written.append(figs.write_summary(os.path.join(out, SUMMARY), summary(cases)))
    return written


def summary(cases: Mapping[str, Case]) -> dict[str, Any]:
    """The JSON summary: per case its title, track, rows (variant -> controller -> :func:`run_row`) and, for the
    tall design, the refusal and the strokes."""
    out: dict[str, Any] = {}
    for name, c in cases.items():
        d: dict[str, Any] = {"title": c.title, "track": c.scenario.target_track.summary(), "runs": c.rows}
        if "refusal" in c.extra:
            d.update(refusal=c.extra["refusal"], stroke_before_m=list(c.extra["design"].stroke),
                     stroke_as_advised_m=list(c.extra["minimal"].stroke),
                     as_advised_refusal=c.extra["minimal_refusal"],
                     as_advised_reachable_fraction=c.extra["minimal_reachable_fraction"],
                     stroke_after_m=list(c.extra["changed"].stroke),
                     cylinder_piston_after_m=[c.extra["changed"].cylinder_length, c.extra["changed"].piston_length])
        if "fixes" in c.extra:
            d["refused_fix_times_s"] = [float(x) for x in c.extra["fixes"][0][c.extra["fixes"][2]]]
        out[name] = d
    return out


def _pct(v: float | None) -> float | None:
    return None if v is None else 100.0 * v


def run(quick: bool = False, *, out: str | os.PathLike | None = None, progress: bool = True) -> Result:
    """Every hard case, the figures and ``summary.json`` written to ``out`` (default :data:`DEFAULT_OUT`, with
    ``_quick`` for a quick run); progress on stderr with ``progress``."""
    out = (DEFAULT_OUT + ("_quick" if quick else "")) if out is None else out
    say: Progress = (lambda s: print(f"[hard_cases {time.strftime('%H:%M:%S')}] {s}", file=sys.stderr, flush=True)) \
        if progress else _quiet
    cases = hard_cases(quick, progress=say)
    written = write_outputs(cases, out)
    say(f"wrote {len(written)} files to {out}")
    res = Result("Hard cases of the sentry: circling, under the mount, a glitch, a tall design (issue 18)")
    rows = []
    for name, c in cases.items():
        for label, by_c in c.rows.items():
            for ctrl, r in by_c.items():
                rows.append([name, label, ctrl, r["status"], r["acquisition_time_s"], r["reacquisition_time_s"],
                             _pct(r["chatter_fraction"]), r["boundary_gap_deg"], r["departures_flagged"],
                             r["lost_lock_s"], r["out_of_reach_s"], r["rejected_fixes"]])
    res.tables.append(Table("Per case, variant and controller (chatter: % of control steps after acquisition; "
                            "gap: the largest |pointing error - distance to the reach boundary| out of reach, deg, "
                            "flagged departures left out)",
                            ["case", "variant", "controller", "status", "acquisition (s)", "re-acquisition (s)",
                             "chatter (%)", "boundary gap (deg)", "flagged departures", "lost lock (s)",
                             "out of reach (s)", "rejected fixes"], rows, spec=".3g"))
    allr = [r for c in cases.values() for by_c in c.rows.values() for r in by_c.values()]
    res.values["runs"] = len(allr)
    res.values["runs_not_ok"] = sum(r["status"] != "ok" for r in allr)
    res.values["runs_chattering"] = sum(r["chatter_fraction"] >= 0.01 for r in allr)
    res.values["worst_chatter_percent"] = max(100.0 * r["chatter_fraction"] for r in allr)
    res.values["outputs"] = os.fspath(out)
    tc = cases["tall"].extra
    res.notes.append("The tall design's refusal: " + tc["refusal"])
    res.notes.append(f"With the stroke set as it advises, {list(tc['minimal'].stroke)} m, the design is "
                     f"{'accepted' if tc['minimal_refusal'] is None else 'still refused'} but reaches "
                     f"{100 * tc['minimal_reachable_fraction']:.0f} % of the track (the home pose sits on the safe "
                     f"set's edge); the runs above use the stroke moved up with the home legs, "
                     f"{list(tc['changed'].stroke)} m, cylinder and piston {tc['changed'].cylinder_length:g} m.")
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies hard_cases [--quick] [--json] [--out DIR]``."""
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--out", default=None, help="where the figures and summary.json go")
    args, rest = ap.parse_known_args(list(sys.argv[1:] if argv is None else argv))
    return study_main(lambda quick: run(quick, out=args.out), __doc__, rest)


if __name__ == "__main__":
    sys.exit(main())
