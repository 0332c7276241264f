"""``parawrist sentry``: the sentry study (paper §9), judged and written out.

``parawrist sentry --out DIR [--design NAME|FILE.json] [--track FILE.csv] [--mount-height M] [--target-height H]
[--fov-deg F] [--variants NAME ...] [--controllers NAME ...] [--all-trajectories] [--full-rate] [--no-figures]
[--animate [--animate-controller NAME] [--animate-window T0 T1]] [--progress | --no-progress] [--json]``

``parawrist sentry --study robustness [--design NAME|FILE.json] [--workers K | --scheduler ADDR] [--seed N] [--quick]
[--controllers NAME ...] [--no-figures] --out DIR [--json]`` runs the robustness battery instead
(:func:`run_robustness_study`).

``--variants`` takes the names of :data:`parawrist.sentry.study.VARIANTS` and realism options
(``encoders``, ``friction``, ``latency``, ``CONVENTIONS.md``) joined by ``+``, on the walking
scenario or joined to one variant (``running+encoders``); ``metrics.json`` then has
``realism_costs``: what each such variant costs in RMS pointing error against its base
(:func:`parawrist.assessment.realism_costs`).

``--track FILE.csv`` aims at the target of a track file (:func:`parawrist.sentry.track.read_track_csv`:
header ``t,x,y`` and optionally ``z``) instead of the Tab. 2 intruder; every variant runs on it but
those tied to Tab. 2 (:data:`parawrist.sentry.study.TAB2_ONLY_VARIANTS`: ``running``), and
``walking`` names the nominal run on the track.  ``--mount-height`` (m, P above the ground),
``--target-height`` (m, the aim point above the ground, for a track without ``z``) and
``--fov-deg`` (the camera's half field of view, deg) set the scenario's options on every variant.
A bad track file exits with status 2 and one line naming the file and the row.

Runs every controller (:data:`parawrist.control.controllers.CONTROLLERS`) on every scenario
variant (:data:`parawrist.sentry.study.VARIANTS`), or the ones named
(:func:`parawrist.sentry.study.run_study`), judges it (:func:`parawrist.assessment.assess`) and
writes into ``DIR``:

* ``metrics.json`` -- ``scenario`` {variant: Scenario.summary()}, ``controllers``
  {controller: metrics of the walking variant}, ``variants`` {variant: {controller:
  metrics}}, ``targets``, ``findings``, ``csv_columns`` {column: unit}, ``files`` (names
  relative to ``DIR``, ``metrics.json`` last): the same bytes for the same command;
* ``timings.json`` -- ``wall_s`` (the wall times, s: ``runs`` {variant: {controller: s}},
  ``reference`` {variant: s}, ``study``, ``outputs``, ``total``);
* ``trajectory_<controller>.csv`` for the walking variant and, with ``--all-trajectories``,
  ``trajectory_<variant>_<controller>.csv`` for the others (SI, columns
  :data:`parawrist.report.csv.TRAJECTORY_COLUMNS`; one row every 10 ms,
  :data:`parawrist.report.csv.CSV_DEFAULT_RATE`, or every control period with ``--full-rate``);
* the figures (unless ``--no-figures``, :mod:`parawrist.report.figures`) and ``report.html``
  (self-contained, :mod:`parawrist.report.html`: the summary first);
* with ``--animate``, ``animation.gif`` (:func:`parawrist.report.animation.animate_run`) of the
  ``--animate-controller`` (default: the best of the primary variant,
  :func:`parawrist.assessment.best_controller`), embedded in the report: the first slew and a window
  around the run's worst moment (its largest pointing error after the slew), or with
  ``--animate-window T0 T1`` the run from T0 to T1 s (the track's clock; inside the run, T0 < T1, at most
  60 s = 1200 frames); ``metrics.json`` then has ``animation`` {file, variant, controller[, window_s]} and
  ``timings.json`` ``wall_s.animation``.

``DIR`` is replaced whole (:class:`parawrist._io.OutputDir`): every file is written into a
staging directory next to it, ``.DIR.parawrist-<pid>-<random>/``, which is swapped in as ``DIR``
in one atomic step when all of them are complete; at any instant ``DIR`` holds the previous
complete run or the new one, never a mix.  A failure, or Ctrl-C, leaves ``DIR`` as it was and
removes the staging; staging left by a killed run is removed by the next run.
When the walking variant is not run, ``controllers`` holds the first variant run
(``primary_variant`` says which).  A progress bar (:class:`parawrist.cli._common.ProgressBar`) goes to stderr when stderr is a
terminal, or with ``--progress``.  ``--design`` takes a preset or a design file (default
:func:`parawrist.sentry.scenario.sentry_design`, ``paper-optimized`` hanging inverted); a design file
keeps its own gravity, so give an inverted mount's ``gravity`` ``[0, 0, 9.81]`` in it.  Bad options raise :class:`ValueError` naming the option.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .._io import OutputDir, check_interrupt, plain, write_json
from ..assessment import assess, best_controller, judge_robustness, realism_costs
from ..control.controllers import CONTROLLERS
from ..errors import UnreachableError
from ..report import csv as report_csv
from ..report import html as report_html
from ..report.csv import CSV_DEFAULT_RATE
from ..report.text import findings_text, subject, verdict_word
from ..sentry.reference import start_pose_problem
from ..sentry.scenario import Scenario, sentry_design
from ..sentry.study import (
    TAB2_ONLY_VARIANTS,
    VARIANTS,
    check_study,
    run_study,
    scenario_variants,
    tuned_controllers,
    variant_parts,
)
from ..sentry.track import Track, read_track_csv
from ..tolerances import MAX_LOCAL_WORKERS
from ._common import (
    ProgressBar,
    add_design,
    add_json,
    add_out,
    add_progress,
    check_int,
    finite,
    load_design,
    options,
    show_progress,
)

__all__ = ["add_parser", "run", "command", "SentryOptions", "PRIMARY_VARIANT", "STUDIES", "run_robustness_study",
           "scenario_json"]

#: The variant whose metrics are the command's ``controllers`` and whose CSVs carry no variant name.
PRIMARY_VARIANT = "walking"


@dataclass(frozen=True)
class SentryOptions:
    """The options of ``parawrist sentry`` (defaults as on the command line; None = all / auto)."""

    out: str | None = None
    variants: Sequence[str] | str | None = None
    controllers: Sequence[str] | str | None = None
    all_trajectories: bool = False
    figures: bool = True
    progress: bool | None = None
    track: str | None = None
    mount_height: float | None = None
    target_height: float | None = None
    fov_deg: float | None = None
    study: str | None = None
    workers: Any = None
    scheduler: str | None = None
    connect_timeout: float = 10.0
    seed: Any = 0
    quick: bool = False
    animate: bool = False
    animate_controller: str | None = None
    animate_window: Any = None
    design: str | None = None
    full_rate: bool = False
    noise_scale: float = 1.0
    friction_scale: float = 1.0


#: The studies of ``--study``.
STUDIES = ("robustness",)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sentry`` subcommand to ``subparsers`` (from ``ArgumentParser.add_subparsers``)."""
    p = subparsers.add_parser(
        "sentry", help="sentry study: every controller aiming at the Tab. 2 intruder (paper §9)",
        description="Simulate every controller on every scenario variant of the sentry (paper §9.2, Tab. 2) "
                    "and write metrics.json, trajectory CSVs, figures and report.html into --out.")
    add_out(p, "directory for the outputs (created if missing)")
    p.add_argument("--track", default=None, metavar="FILE.csv",
                   help="the target's track: CSV with a header t,x,y[,z] (s, m in the ground map frame; z the aim "
                        "height, default 1.5 m); default: the Tab. 2 intruder")
    p.add_argument("--mount-height", type=finite, default=None, metavar="M",
                   help="height of the rotation centre P above the ground, m (default 3)")
    p.add_argument("--target-height", type=finite, default=None, metavar="H",
                   help="height of the aim point above the ground, m, for a track without z (default 1.5)")
    p.add_argument("--fov-deg", type=finite, default=None, metavar="F",
                   help="the camera's half field of view, deg (default 1.1, a 30x zoom)")
    p.add_argument("--variants", nargs="+", default=None, metavar="NAME",
                   help=f"scenario variants to run, of {', '.join(VARIANTS)}, or realism options encoders, friction, "
                        "latency joined by '+' (on walking, or joined to one variant: running+encoders) (default: "
                        "the variants above)")
    p.add_argument("--noise-scale", type=finite, default=1.0, metavar="K",
                   help="K times the encoder noise (0.3 um RMS) in every variant with 'encoders' (default 1)")
    p.add_argument("--friction-scale", type=finite, default=1.0, metavar="K",
                   help="K times the legs' friction (5 N Coulomb, 10 N s/m viscous) in every variant with "
                        "'friction' (default 1)")
    p.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                   help=f"controllers to run, of {', '.join(CONTROLLERS)} (default: all)")
    add_design(p, default=None,
               help="the wrist: a preset or a design file (JSON of Design fields; e.g. optimize's design.json); "
                    "default: paper-optimized hanging inverted (gravity +z in its base frame, docs/conventions.md)")
    p.add_argument("--all-trajectories", action="store_true", default=False,
                   help="also write trajectory_<variant>_<controller>.csv for every variant (about 1.3 MB each)")
    p.add_argument("--full-rate", action="store_true", default=False,
                   help=f"write the trajectory CSVs at the full control rate (default {CSV_DEFAULT_RATE:g} Hz, a "
                        "tenth of the size)")
    p.add_argument("--no-figures", dest="figures", action="store_false", default=True,
                   help="skip the figures (metrics.json, the CSVs and report.html are still written)")
    p.add_argument("--animate", action="store_true", default=False,
                   help="also write animation.gif (the wrist and the target, in real time: the first slew and "
                        "the run's worst moment, its largest pointing error after the slew; or --animate-window) "
                        "and show it in report.html")
    p.add_argument("--animate-window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                   help="with --animate: animate the run from T0 to T1 s (on the track's clock; inside the run, "
                        f"T0 < T1, at most {_MAX_FRAMES_S:g} s) instead of the first slew and the worst moment")
    p.add_argument("--animate-controller", default=None, metavar="NAME",
                   help="with --animate: the controller to animate (default: the best of the primary variant by "
                        "RMS pointing error)")
    p.add_argument("--study", default=None, metavar="NAME",
                   help="run a study instead: robustness (a battery of tracks beyond Tab. 2, every controller, with "
                        "and without encoders+friction+latency; writes robustness.json and report.html)")
    p.add_argument("--workers", type=int, default=None, metavar="K",
                   help="--study: run on a local Dask cluster of K worker processes (default: serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="--study: run on a running Dask cluster, e.g. tcp://HOST:8786")
    p.add_argument("--connect-timeout", type=finite, default=10.0, metavar="S",
                   help="with --scheduler: seconds to try to reach it (default 10)")
    p.add_argument("--seed", type=int, default=0, help="--study: seed of the random walks and the encoder noise "
                                                       "(default 0)")
    p.add_argument("--quick", action="store_true", default=False,
                   help="--study: a smoke run (every track cut to 6 s, one random walk)")
    add_progress(p, "one line on stderr per run (default: when stderr is a terminal)")
    add_json(p)
    p.set_defaults(func=command)
    return p


# ---------------------------------------------------------------------------- validation
def _names(value: Sequence[str] | str | None, known: Sequence[str], option: str, what: str) -> list[str]:
    if value is None:
        return list(known)
    if isinstance(value, str):
        value = [value]
    value = list(value)
    if not value:
        raise ValueError(f"{option}: name at least one {what}")
    bad = [v for v in value if v not in known]
    if bad:
        raise ValueError(f"{option}: unknown {what} {', '.join(repr(b) for b in bad)}; choose from "
                         f"{', '.join(known)}")
    return list(dict.fromkeys(value))  # keep the order, drop repeats


#: The command's scenario options: field of Scenario -> option.
_SCENARIO_OPTIONS = {"mount_height": "--mount-height", "target_height": "--target-height", "fov_deg": "--fov-deg"}


def _scenarios(o: SentryOptions) -> tuple[dict, Track | None]:
    """The variants to run (name -> Scenario) on the track of ``--track`` with the scenario options."""
    track = None
    if o.track is not None:
        try:
            track = read_track_csv(o.track)
        except ValueError as e:
            raise ValueError(f"--track: {e}") from None
    known = [v for v in VARIANTS if track is None or v not in TAB2_ONLY_VARIANTS]
    if o.variants is None:
        variants = known
    else:
        variants = [o.variants] if isinstance(o.variants, str) else list(o.variants)
        if not variants:
            raise ValueError("--variants: name at least one variant")
        variants = list(dict.fromkeys(variants))  # keep the order, drop repeats
    if track is not None and o.variants is not None:
        tied = [v for v in variants if v in VARIANTS and variant_parts(v)[0] in TAB2_ONLY_VARIANTS]
        if tied:
            raise ValueError(f"--variants: {', '.join(map(repr, tied))} sets the intruder's speed on Tab. 2 and "
                             f"does not apply to --track (the track's times set the speed); choose from "
                             f"{', '.join(known)}")
    opts = {k: getattr(o, k) for k in _SCENARIO_OPTIONS}
    try:
        return scenario_variants(variants, track=track, noise_scale=o.noise_scale, friction_scale=o.friction_scale,
                                 **opts), track
    except ValueError as e:
        msg = str(e)
        if msg.startswith("variants:"):
            raise ValueError(f"--{msg}") from None
        for field in ("track, control_dt:", "track:", "control_dt:"):  # too short or too long for the sentry
            if track is not None and msg.startswith(field):
                raise ValueError(f"--track {o.track}:{msg[len(field):]}") from None
        for field, option in {**_SCENARIO_OPTIONS, "noise_scale": "--noise-scale",
                              "friction_scale": "--friction-scale"}.items():
            if msg.startswith(f"{field}:"):
                raise ValueError(f"{option}{msg[len(field):]}") from None
        raise


#: The file ``--animate`` writes, and its resolution (dpi: frames 1152 x 403 px, as wide as the report's body;
#: ~0.5 MB and ~3 s for the 122 frames of the first slew and the worst moment at 20 frames a second).
ANIMATION_FILE = "animation.gif"
ANIMATION_DPI = 96


#: The frames a second of the animation (``animate_run``'s default) and the longest ``--animate-window``, s
#: (``parawrist.report.animation.MAX_FRAMES``, 1200 frames, at that rate).
_ANIMATION_FPS = 20.0
_MAX_FRAMES_S = 60.0


def _animate_window(o: SentryOptions, scenarios: dict) -> tuple[float, float] | None:
    """``--animate-window T0 T1`` checked against the run before it runs (s, the track's clock)."""
    if o.animate_window is None:
        return None
    if not o.animate:
        raise ValueError("--animate-window: only with --animate")
    w = [o.animate_window] if isinstance(o.animate_window, (int, float)) else list(o.animate_window)
    if len(w) != 2:
        raise ValueError("--animate-window: give two times, T0 T1 (s)")
    try:
        t0, t1 = float(w[0]), float(w[1])
    except (TypeError, ValueError):
        raise ValueError(f"--animate-window: {w[0]!r} {w[1]!r} are not numbers of seconds") from None
    tp = next(iter(scenarios.values())).target_track
    start, end = float(tp.start), float(tp.end)
    if not (math.isfinite(t0) and math.isfinite(t1)):
        raise ValueError(f"--animate-window: {t0:g} {t1:g} must be finite numbers of seconds")
    if not t0 < t1:
        raise ValueError(f"--animate-window: T0 {t0:g} s must be before T1 {t1:g} s")
    if t0 < start or t1 > end:
        raise ValueError(f"--animate-window: {t0:g} to {t1:g} s is not inside the run, {start:g} to {end:g} s "
                         "(the track's clock)")
    if t1 - t0 > _MAX_FRAMES_S:
        raise ValueError(f"--animate-window: {t1 - t0:g} s is longer than {_MAX_FRAMES_S:g} s "
                         f"({_MAX_FRAMES_S * _ANIMATION_FPS:g} frames at {_ANIMATION_FPS:g} a second)")
    return t0, t1


def _animate(study: Any, variant: str, controller: str, path: str, show: bool,
             window: tuple[float, float] | None = None) -> str:
    """Write the animated GIF of one run (:func:`parawrist.report.animation.animate_run`), with a progress bar."""
    from ..report.animation import animate_run  # matplotlib only when drawing

    run = study.runs[variant][controller]
    sc = study.variants[variant]
    heights = sc.target_track.aim_height(run.t, default=sc.target_height)
    bar = ProgressBar(f"sentry: animation of {variant}/{controller}", unit="frames") if show else None
    try:
        return animate_run(study.design, run, path, mount_height=sc.mount_height, target_height=heights,
                           fov_deg=sc.fov_deg, dpi=ANIMATION_DPI, window=window, progress=bar)
    finally:
        if bar is not None:
            bar.close()


def _csv_every(o: SentryOptions, sc: Any) -> int:
    """Rows kept in a trajectory CSV: all with ``--full-rate``, else one in ``1 / (CSV_DEFAULT_RATE dt)``."""
    return 1 if o.full_rate else max(1, int(round(1.0 / (CSV_DEFAULT_RATE * sc.control_dt))))


def _csv_name(variant: str, controller: str) -> str:
    return f"trajectory_{controller}.csv" if variant == PRIMARY_VARIANT else f"trajectory_{variant}_{controller}.csv"


# ---------------------------------------------------------------------------- the command
def run(args: Any) -> dict:
    """Run the sentry study, judge it and write its outputs into ``args.out``.

    Parameters
    ----------
    args : argparse.Namespace or SentryOptions
        ``out`` (directory); optional ``variants`` (names, default all of :data:`VARIANTS`),
        ``controllers`` (names, default all of :data:`CONTROLLERS`), ``all_trajectories``,
        ``figures`` (bool, default True), ``progress`` (bool or None = when stderr is a terminal),
        ``track`` (a track file, default Tab. 2), ``mount_height``, ``target_height``, ``fov_deg``
        (None = the scenario's defaults).

    Returns
    -------
    dict
        The content of ``metrics.json`` (``scenario``, ``primary_variant``, ``controllers``
        {name: metrics of the walking variant}, ``variants`` {variant: {name: metrics}},
        ``targets``, ``findings``, ``csv_columns``), with ``wall_s`` (of ``timings.json``) and
        ``files`` as absolute paths (every file written, ``metrics.json`` last).

    Raises
    ------
    ValueError
        Unknown variant or controller; a bad track file (naming the file and the row) or scenario
        option; an output directory that cannot be created or written, or that is not empty and
        holds no parawrist run.
    parawrist._io.OutputError
        An output could not be written (a full disk, ...), naming the file; ``DIR`` is left as it was.
    """
    t_start = time.perf_counter()
    o = args if isinstance(args, SentryOptions) else options(SentryOptions, args)
    if o.study is not None:
        return run_robustness_study(o)
    _no_study_options(o)
    scenarios, track = _scenarios(o)
    variants = list(scenarios)
    controllers = _names(o.controllers, CONTROLLERS, "--controllers", "controller")
    window = _animate_window(o, scenarios)
    if o.animate_controller is not None:
        if not o.animate:
            raise ValueError("--animate-controller: only with --animate")
        if o.animate_controller not in controllers:
            raise ValueError(f"--animate-controller: {o.animate_controller!r} is not among the controllers run "
                             f"({', '.join(controllers)})")
    design = sentry_design() if o.design is None else load_design(o.design)
    try:  # the start pose and the memory, before any work (a design whose start is infeasible: at once)
        check_study(scenarios, controllers, design)
    except UnreachableError as e:
        raise UnreachableError(f"--design {o.design}: {e}" if o.design is not None else str(e)) from None
    except ValueError as e:
        msg = str(e)
        if msg.startswith("variants, controllers:"):
            raise ValueError(f"--variants, --controllers:{msg[len('variants, controllers:'):]}") from None
        raise
    show = show_progress(o.progress)
    with OutputDir(o.out) as out:  # swapped in as a whole on success; untouched on a failure
        printer = ProgressBar("sentry", unit="runs", describe=lambda label: f"done {label}") if show else None

        def progress(done: int, total: int, label: str) -> None:
            check_interrupt()  # a Ctrl-C swallowed inside a run stops the study here
            if printer is not None:
                printer(done, total, label)

        try:
            study = run_study(scenarios, tuple(controllers), progress=progress, design=design)
        finally:
            if printer is not None:
                printer.close()
        t_study = time.perf_counter() - t_start
        primary = PRIMARY_VARIANT if PRIMARY_VARIANT in study.runs else variants[0]
        judged = assess(study)
        fnd = findings_text(judged.findings, None if track is None else track.name or "user track")
        costs = realism_costs(study)

        t_write = time.perf_counter()
        stage = out.stage
        staged: list[str] = []
        for v in variants:
            if v != primary and not o.all_trajectories:
                continue  # the other variants' trajectories only on request
            for c in controllers:
                staged.append(report_csv.write_trajectory_csv(study.runs[v][c], os.path.join(stage, _csv_name(v, c)),
                                                              every=_csv_every(o, study.variants[v])))
        figs: list[str] = []
        if o.figures:
            from ..report import figures  # matplotlib only when drawing

            figs = figures.study_figures(study, stage, variant=primary)
        staged += figs
        anim: str | None = None
        animated: str | None = None
        t_anim = 0.0
        if o.animate:
            animated = o.animate_controller or best_controller(study.runs[primary]) or controllers[0]
            t_anim = time.perf_counter()
            anim = _animate(study, primary, animated, os.path.join(stage, ANIMATION_FILE), show, window)
            t_anim = time.perf_counter() - t_anim
            staged.append(anim)
        names = [out.relative(p) for p in staged] + ["report.html", "timings.json", "metrics.json"]
        report_html.write_html_report(
            study, os.path.join(stage, "report.html"), targets=judged.targets, findings=fnd,
            tunings=tuned_controllers(controllers), figures=figs, variant=primary, realism_costs=costs,
            claims=judged.findings, animation=anim, animated=animated, animation_window=window,
            files=[n for n in names if n.endswith(".csv")],
            note=f"parawrist sentry: variants {', '.join(variants)}; controllers {', '.join(controllers)}"
                 + ("." if track is None else f"; track {o.track} ({track.t.size} rows, {track.start:g}-"
                                              f"{track.end:g} s, {track.length:.1f} m)."))
        saved = plain({
            "scenario": {v: scenario_json(study.variants[v].summary()) for v in variants},
            "primary_variant": primary,
            "controllers": {c: study.runs[primary][c].metrics for c in controllers},
            "variants": {v: {c: study.runs[v][c].metrics for c in controllers} for v in variants},
            "targets": judged.targets_dict(),
            "findings": fnd,
            "realism_costs": [c.to_dict() for c in costs],
            "csv_columns": dict(report_csv.TRAJECTORY_UNITS),
            "files": names,
            **({"animation": {"file": ANIMATION_FILE, "variant": primary, "controller": animated,
                              **({} if window is None else {"window_s": list(window)})}} if anim else {}),
        })
        wall = plain({
            "runs": study.wall,
            **({"animation": t_anim} if anim else {}),
            "reference": study.reference_wall,
            "study": t_study,
            "outputs": time.perf_counter() - t_write,
            "total": time.perf_counter() - t_start,
        })
        write_json(os.path.join(stage, "timings.json"), {"wall_s": wall})
        write_json(os.path.join(stage, "metrics.json"), saved)
    result = dict(saved)
    result["wall_s"] = wall
    result["files"] = [os.path.join(out.path, n) for n in names]
    return result


def command(args: Any) -> tuple[dict, list[str]]:
    """:func:`run` in the ``parawrist`` command convention: ``(json_object, human_lines)``."""
    r = run(args)
    if "robustness" in r:
        return _robustness_lines(r)
    pv = r["primary_variant"]
    trk = (r["scenario"].get(pv) or {}).get("track")
    name = None if not trk else (trk.get("name") or "user track")
    lines = [f"sentry study, {len(r['variants'])} variant(s) x {len(r['controllers'])} controller(s); "
             f"{subject(pv, name)}:"]

    def f(v: Any, spec: str, none: str = "n/a") -> str:
        return none if v is None else format(v, spec)

    for c, m in r["controllers"].items():
        lim = m.get("force_limit_respected") and m.get("speed_limit_respected")
        lines.append(f"  {c:16s} acquisition {f(m.get('acquisition_time_s'), '.3f', 'never')} s, "
                     f"RMS {f(m.get('rms_pointing_error_mrad'), '.3g')} mrad "
                     f"({f(m.get('rms_pointing_error_deg'), '.3g')} deg), "
                     f"in FOV {f(m.get('fov_fraction'), '.3f')}, limits {'respected' if lim else 'EXCEEDED'}"
                     + ("" if m.get("status") == "ok" else f" [{m.get('status')}]"))
    for key, t in r["targets"].items():
        if name is not None and t.get("passed") is None and t.get("variant") in TAB2_ONLY_VARIANTS:
            continue  # about a Tab. 2 variant a run on a track cannot have: not "not run"
        lines.append("  " + _target_line(key, t, name))
    for cost in r.get("realism_costs", []):
        lines.append(f"  cost of {cost['variant']} against {cost['base']}: best RMS "
                     f"{f(cost['best_base_rms_deg'], '.3g')} -> {f(cost['best_rms_deg'], '.3g')} deg "
                     f"({f(cost['best_delta_rms_deg'], '+.3g')} deg)")
    lines.append(f"  wrote {len(r['files'])} files into {os.path.dirname(r['files'][-1])} "
                 f"(metrics.json, report.html, ...) in {r['wall_s']['total']:.1f} s")
    return r, lines


#: What each target of :data:`parawrist.assessment.TARGETS` checks, in a few words (the human output).
_TARGET_WORDS = {
    "walking_rms": "walking intruder, best controller's RMS pointing error",
    "running_rms": "running intruder, best controller's RMS pointing error",
    "acquisition": "walking intruder, best controller's acquisition time",
    "limits": "actuator force and speed limits (and the stroke), every run",
    "no_aborts": "every run ok (no abort, no tracking failure), every run",
    "chatter": "chatter below 1 % of the control steps, every run",
}


def _target_line(key: str, t: Mapping[str, Any], track: str | None = None) -> str:
    """One target in words: what it checks, the verdict, and the controller only where the target is about one;
    ``track``: the name of the user's track the run was on (its words instead of the walking intruder's)."""
    what = _TARGET_WORDS.get(key, t.get("description") or key)
    if track is not None and what.startswith("walking intruder"):
        what = f"your track {track!r}" + what[len("walking intruder"):]
    thr, unit, meas = t.get("threshold"), t.get("unit") or "", t.get("measured")
    verdict = verdict_word(t.get("passed"))
    if t.get("passed") is None:
        return f"{what}: {verdict}"
    if isinstance(t.get("variant"), str):  # about the best controller of one variant
        val = "" if not isinstance(meas, (int, float)) else f"{meas:.3g} {unit}".rstrip()
        lim = "" if thr is None else f" (target {'<=' if key != 'acquisition' else '<'} {thr:g} {unit})".replace(" )", ")")
        return f"{what}: {verdict}, {t.get('controller') or 'none'} {val}{lim}"
    bad = t.get("all_runs_exceeding") or []
    if key == "chatter" and isinstance(meas, (int, float)):
        return (f"{what}: {verdict} (worst {t.get('controller')}, {100 * meas:.3g} %"
                + (f"; above: {', '.join(bad)}" if bad else "") + ")")
    return f"{what}: {verdict}" + (f" ({', '.join(bad[:6])}{', ...' if len(bad) > 6 else ''})" if bad else "")


# ---------------------------------------------------------------------------- the robustness study
#: Options that only ``--study`` takes, with their defaults (given without ``--study``: an error).
_STUDY_ONLY = {"workers": None, "scheduler": None, "seed": 0, "quick": False}
#: Options that ``--study robustness`` does not take (the battery sets the tracks and variants).
_NOT_WITH_STUDY = {"track": "--track", "variants": "--variants", "all_trajectories": "--all-trajectories",
                   "animate": "--animate", "animate_controller": "--animate-controller",
                   "animate_window": "--animate-window",
                   "mount_height": "--mount-height", "target_height": "--target-height", "fov_deg": "--fov-deg",
                   "full_rate": "--full-rate"}


def scenario_json(summary: dict) -> dict:
    """``Scenario.summary()`` as the JSON writes it: its angles in radians say so (``q0`` -> ``q0_rad``;
    ``roll``, ``"schedule"`` or rad -> ``roll_rad``), as every key that is not SI with radians says its unit."""
    return {{"q0": "q0_rad", "roll": "roll_rad"}.get(k, k): v for k, v in summary.items()}


def _no_study_options(o: SentryOptions) -> None:
    for k, default in _STUDY_ONLY.items():
        if getattr(o, k) != default:
            raise ValueError(f"--{k}: only with --study (e.g. --study robustness)")



def run_robustness_study(o: SentryOptions) -> dict:
    """``parawrist sentry --study robustness``: run the battery (:func:`parawrist.sentry.robustness.run_robustness`),
    judge it (:func:`parawrist.assessment.judge_robustness`) and write into ``o.out``:

    * ``robustness.json`` -- ``battery`` {track: Track.summary() and ``pace``}, ``realisms``,
      ``controllers``, ``seed``, ``quick``, ``runs`` {track: {realism: {controller: {status, metrics}}}},
      ``summary``, ``table`` (one row per run), ``targets``, ``evaluation`` {mode, workers}, ``files``
      (relative, ``robustness.json`` last): the same bytes for the same command, serial or distributed;
    * ``timings.json`` -- ``wall_s`` (``runs`` per track/realism/controller, ``study``, ``total``) and
      the cluster's address;
    * ``robustness_tracks.png`` (unless ``--no-figures``) and ``report.html`` (self-contained).

    Returns the JSON object: ``robustness`` (summary, table, targets), ``evaluation``, ``wall_s`` and
    ``files`` (absolute).  Bad options raise ValueError naming the option (before any cluster starts).
    """
    from ..sentry.robustness import robustness_summary, run_robustness, track_pace

    t_start = time.perf_counter()
    if o.study not in STUDIES:
        raise ValueError(f"--study: unknown study {o.study!r}; choose from {', '.join(STUDIES)}")
    for k, flag in _NOT_WITH_STUDY.items():
        if getattr(o, k) not in (None, False):
            raise ValueError(f"{flag}: not with --study {o.study} (the battery sets the tracks and variants)")
    for k, flag in (("noise_scale", "--noise-scale"), ("friction_scale", "--friction-scale")):
        if getattr(o, k) != 1.0:
            raise ValueError(f"{flag}: not with --study {o.study} (the battery runs the conventions' realism)")
    controllers = _names(o.controllers, CONTROLLERS, "--controllers", "controller")
    check_int("--seed", o.seed, 0, 2**32)
    if o.workers is not None:
        check_int("--workers", o.workers, 1, MAX_LOCAL_WORKERS + 1)
    if o.workers is not None and o.scheduler is not None:
        raise ValueError("--workers, --scheduler: give one or the other (a scheduler brings its own workers)")
    if o.scheduler is not None:
        from .._cluster import check_address
        try:  # a bad address is refused before the output directory is staged
            check_address(o.scheduler)
        except ValueError as exc:
            raise ValueError(f"--{exc}") from None
    if not (isinstance(o.connect_timeout, (int, float)) and o.connect_timeout > 0):
        raise ValueError(f"--connect-timeout: must be a positive number of seconds, got {o.connect_timeout!r}")
    design = None if o.design is None else load_design(o.design)
    if design is not None:  # the battery's scenarios start at the default q0: refuse an infeasible start at once
        problem = start_pose_problem(design, Scenario().q0)
        if problem is not None:
            raise UnreachableError(f"--design {o.design}: {problem}")
    show = show_progress(o.progress)
    with OutputDir(o.out) as out:
        printer = ProgressBar(f"sentry --study {o.study}", unit="tasks") if show else None

        def progress(done: int, total: int, label: str) -> None:
            check_interrupt()
            if printer is not None:
                printer(done, total, label)

        try:
            study = run_robustness(controllers=tuple(controllers), seed=o.seed, quick=bool(o.quick),
                                   workers=o.workers, scheduler=o.scheduler, connect_timeout=o.connect_timeout,
                                   progress=progress, design=design)
        except ValueError as e:
            msg = str(e)
            for k in ("scheduler", "workers"):
                if msg.startswith(f"{k}:"):
                    raise ValueError(f"--{msg}") from None
            raise
        finally:
            if printer is not None:
                printer.close()
        t_study = time.perf_counter() - t_start
        summary = robustness_summary(study)
        judged = judge_robustness(summary)
        targets = {k: r.to_dict() for k, r in judged.items()}
        stage = out.stage
        figs: list[str] = []
        if o.figures:
            from ..report import figures  # matplotlib only when drawing

            figs = figures.battery_figure(study, os.path.join(stage, "robustness_tracks.png"))
        names = [out.relative(p) for p in figs] + ["report.html", "timings.json", "robustness.json"]
        report_html.write_robustness_report(
            study, os.path.join(stage, "report.html"), summary=summary, targets=judged, figures=figs,
            note=f"parawrist sentry --study {o.study}: {len(study.tracks)} tracks x {len(study.realisms)} realism "
                 f"option sets x {len(controllers)} controllers, seed {o.seed}" + (" (quick)." if o.quick else "."))
        table = study.table()
        saved = plain({
            "battery": {n: {**tr.summary(), "pace": track_pace(tr)} for n, tr in study.tracks.items()},
            "realisms": list(study.realisms),
            "controllers": list(study.controllers),
            "seed": study.seed,
            "quick": study.quick,
            "runs": {tn: {r: {c: {"status": study.status[tn][r][c], "metrics": study.metrics[tn][r][c]}
                              for c in study.controllers} for r in study.realisms} for tn in study.tracks},
            "summary": summary,
            "table": table,
            "targets": targets,
            "evaluation": {"mode": study.evaluation.get("mode")},
            "files": names,
        })
        wall = plain({"runs": study.wall, "study": t_study, "total": time.perf_counter() - t_start})
        write_json(os.path.join(stage, "timings.json"), {"wall_s": wall, "evaluation": study.evaluation})
        write_json(os.path.join(stage, "robustness.json"), saved)
    return {"robustness": {"summary": saved["summary"], "table": saved["table"], "targets": saved["targets"]},
            "evaluation": plain(study.evaluation), "wall_s": wall,
            "files": [os.path.join(out.path, n) for n in names]}


def _robustness_lines(r: dict) -> tuple[dict, list[str]]:
    rb = r["robustness"]
    s = rb["summary"]
    lines = [f"robustness study: {s['runs']} runs ({r['evaluation'].get('mode')}, "
             f"{r['evaluation'].get('workers')} worker(s)); aborted {len(s['aborted'])}, limit violations "
             f"{len(s['limit_violations'])}, not run {len(s['not_run'])}"]
    for tn, by_r in s["best"].items():
        parts = []
        for realism, b in by_r.items():
            v = b["rms_pointing_error_deg"]
            parts.append(f"{realism} {'n/a' if v is None else format(v, '.3g')} deg ({b['controller'] or 'none'})")
        lines.append(f"  {tn:16s} best RMS: " + "; ".join(parts))
    for key, t in rb["targets"].items():
        m = t.get("measured")
        meas = (f"{m:.3g} {t.get('unit') or ''}".rstrip() if isinstance(m, (int, float)) and not isinstance(m, bool)
                else str(m))
        lines.append(f"  {t.get('description') or key}: {verdict_word(t['passed'])} (measured {meas})")
    lines.append(f"  wrote {len(r['files'])} files into {os.path.dirname(r['files'][-1])} in "
                 f"{r['wall_s']['total']:.1f} s")
    return r, lines
