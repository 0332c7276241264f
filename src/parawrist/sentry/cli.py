"""The ``parawrist sentry`` subcommand: a thin shell over the sentry study (paper §9).

``parawrist sentry --out DIR [--variants NAME ...] [--controllers NAME ...] [--no-figures]
[--progress | --no-progress] [--json]``

Runs every controller (:data:`parawrist.control.controllers.CONTROLLERS`) on every
scenario variant (:data:`parawrist.sentry.study.VARIANTS`), or the ones named, and
writes into ``DIR``:

* ``metrics.json`` -- ``scenario`` {variant: Scenario.summary()}, ``controllers``
  {controller: metrics of the walking variant}, ``variants`` {variant: {controller:
  metrics}}, ``targets``, ``findings``, ``wall_s``, ``csv_columns`` {column: unit}, ``files``;
* ``trajectory_<controller>.csv`` for the walking variant and, with ``--all-trajectories``,
  ``trajectory_<variant>_<controller>.csv`` for the others (SI, control rate, columns
  :data:`parawrist.report.sentry.TRAJECTORY_COLUMNS`);
* the figures (unless ``--no-figures``) and ``report.html`` (self-contained), from
  :mod:`parawrist.report.sentry`.

Nothing is half-written: every file is staged in a hidden temporary directory inside
``DIR`` and moved into place only when all of them are complete; a failure leaves
``DIR`` as it was.  When the walking variant is not run, ``controllers`` holds the
first variant run (``primary_variant`` says which).  Progress (one line per run) goes
to stderr when stderr is a terminal, or with ``--progress``.

Self-contained: :func:`add_parser` registers the subcommand on an ``argparse``
subparsers object and sets ``func`` to :func:`command` (which returns
``(json_object, human_lines)`` like the other ``parawrist`` commands); :func:`run`
does the work on a namespace with ``out`` and optionally ``variants``,
``controllers``, ``figures``, ``progress``, and returns the JSON object.  Bad
options raise :class:`ValueError` with a message naming the option.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

from .._io import ensure_out_dir
from .._io import plain as _plain
from ..control.controllers import CONTROLLERS
from .study import VARIANTS, findings, run_study

__all__ = ["add_parser", "run", "command", "PRIMARY_VARIANT"]

#: The variant whose metrics are the command's ``controllers`` and whose CSVs carry no variant name.
PRIMARY_VARIANT = "walking"


# ---------------------------------------------------------------------------- argparse
def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sentry`` subcommand to ``subparsers`` (from ``ArgumentParser.add_subparsers``)."""
    p = subparsers.add_parser(
        "sentry", help="sentry study: every controller aiming at the Tab. 2 intruder (paper §9)",
        description="Simulate every controller on every scenario variant of the sentry (paper §9.2, Tab. 2) "
                    "and write metrics.json, trajectory CSVs, figures and report.html into --out.")
    p.add_argument("--out", required=True, metavar="DIR", help="directory for the outputs (created if missing)")
    p.add_argument("--variants", nargs="+", default=None, metavar="NAME",
                   help=f"scenario variants to run, of {', '.join(VARIANTS)} (default: all)")
    p.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                   help=f"controllers to run, of {', '.join(CONTROLLERS)} (default: all)")
    p.add_argument("--all-trajectories", action="store_true", default=False,
                   help="also write trajectory_<variant>_<controller>.csv for every variant (about 13 MB each)")
    p.add_argument("--no-figures", dest="figures", action="store_false", default=True,
                   help="skip the figures (metrics.json, the CSVs and report.html are still written)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="one line on stderr per run (default: when stderr is a terminal)")
    # SUPPRESS: a subcommand's default must not overwrite ``parawrist --json sentry``.
    p.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print one JSON object on stdout")
    p.set_defaults(func=command)
    return p


# ---------------------------------------------------------------------------- validation
def _names(value, known, option: str, what: str) -> list[str]:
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


def _check(args):
    variants = _names(getattr(args, "variants", None), tuple(VARIANTS), "--variants", "variant")
    controllers = _names(getattr(args, "controllers", None), CONTROLLERS, "--controllers", "controller")
    out = ensure_out_dir(getattr(args, "out", None))
    show = getattr(args, "progress", None)
    show = bool(getattr(sys.stderr, "isatty", lambda: False)()) if show is None else bool(show)
    return variants, controllers, out, bool(getattr(args, "figures", True)), show


# ---------------------------------------------------------------------------- output helpers


def _csv_name(variant: str, controller: str) -> str:
    return f"trajectory_{controller}.csv" if variant == PRIMARY_VARIANT else f"trajectory_{variant}_{controller}.csv"


class _Progress:
    """One line on stderr per finished run, with its wall time."""

    def __init__(self, stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.last = time.perf_counter()

    def __call__(self, done: int, total: int, label: str) -> None:
        now = time.perf_counter()
        print(f"sentry: {done}/{total} {label} ({now - self.last:.2f} s)", file=self.stream, flush=True)
        self.last = now


# ---------------------------------------------------------------------------- the command
def run(args) -> dict:
    """Run the sentry study and write its outputs into ``args.out``.

    Parameters
    ----------
    args : argparse.Namespace
        ``out`` (directory); optional ``variants`` (names, default all of
        :data:`VARIANTS`), ``controllers`` (names, default all of :data:`CONTROLLERS`),
        ``figures`` (bool, default True), ``progress`` (bool or None = when stderr is a terminal).

    Returns
    -------
    dict
        The content of ``metrics.json``: ``scenario``, ``primary_variant``, ``controllers``
        {name: metrics of the walking variant}, ``variants`` {variant: {name: metrics}},
        ``targets``, ``findings``, ``wall_s``, ``csv_columns``, ``files`` (every path written,
        ``metrics.json`` last).

    Raises
    ------
    ValueError
        Unknown variant or controller, output directory not creatable or not writable.
    """
    t_start = time.perf_counter()
    variants, controllers, out, want_figures, show = _check(args)
    from ..report import sentry as rep  # plotting and formatting only at the edge

    study = run_study({v: VARIANTS[v] for v in variants}, tuple(controllers),
                      progress=_Progress() if show else None)
    t_study = time.perf_counter() - t_start
    primary = PRIMARY_VARIANT if PRIMARY_VARIANT in study.runs else variants[0]
    fnd = findings(study)
    tg = rep.targets(study)

    t_write = time.perf_counter()
    stage = tempfile.mkdtemp(prefix=".sentry-", dir=out)
    try:
        staged: list[str] = []
        for v in variants:
            if v != primary and not getattr(args, "all_trajectories", False):
                continue  # ~13 MB each: the other variants' trajectories only on request
            for c in controllers:
                staged.append(rep.write_trajectory_csv(study.runs[v][c], os.path.join(stage, _csv_name(v, c))))
        figs = rep.study_figures(study, stage, variant=primary) if want_figures else []
        staged += figs
        final = lambda p: os.path.join(out, os.path.basename(p))  # noqa: E731
        files = [final(p) for p in staged] + [os.path.join(out, "report.html"), os.path.join(out, "metrics.json")]
        staged.append(rep.write_html_report(
            study, os.path.join(stage, "report.html"), figures=figs, findings=fnd, targets_=tg, variant=primary,
            files=[f for f in files if f.endswith(".csv")],
            note=f"parawrist sentry: variants {', '.join(variants)}; controllers {', '.join(controllers)}."))
        result = {
            "scenario": {v: study.variants[v].summary() for v in variants},
            "primary_variant": primary,
            "controllers": {c: study.runs[primary][c].metrics for c in controllers},
            "variants": {v: {c: study.runs[v][c].metrics for c in controllers} for v in variants},
            "targets": tg,
            "findings": fnd,
            "wall_s": {
                "runs": study.wall,
                "reference": study.reference_wall,
                "study": t_study,
                "outputs": time.perf_counter() - t_write,
                "total": time.perf_counter() - t_start,
            },
            "csv_columns": dict(rep.TRAJECTORY_UNITS),
            "files": files,
        }
        result = _plain(result)
        staged.append(rep.write_text(os.path.join(stage, "metrics.json"),
                                     json.dumps(result, indent=2, allow_nan=False) + "\n"))
        for p in staged:  # everything is complete: move it into place
            os.replace(p, final(p))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return result


def command(args) -> tuple[dict, list[str]]:
    """:func:`run` in the ``parawrist`` command convention: ``(json_object, human_lines)``."""
    r = run(args)
    pv = r["primary_variant"]
    lines = [f"sentry study, {len(r['variants'])} variant(s) x {len(r['controllers'])} controller(s); "
             f"{pv} intruder:"]

    def f(v, spec, none="n/a"):
        return none if v is None else format(v, spec)

    for c, m in r["controllers"].items():
        lim = m.get("force_limit_respected") and m.get("speed_limit_respected")
        lines.append(f"  {c:16s} acquisition {f(m.get('acquisition_time_s'), '.3f', 'never')} s, "
                     f"RMS {f(m.get('rms_pointing_error_mrad'), '.3g')} mrad "
                     f"({f(m.get('rms_pointing_error_deg'), '.3g')} deg), "
                     f"in FOV {f(m.get('fov_fraction'), '.3f')}, limits {'respected' if lim else 'EXCEEDED'}"
                     + ("" if m.get("status") == "ok" else f" [{m.get('status')}]"))
    for key, t in r["targets"].items():
        res = "not run" if t["passed"] is None else ("PASS" if t["passed"] else "FAIL")
        lines.append(f"  target {key}: {res} ({t['controller'] or 'n/a'})")
    lines.append(f"  wrote {len(r['files'])} files into {os.path.dirname(r['files'][-1])} "
                 f"(metrics.json, report.html, ...) in {r['wall_s']['total']:.1f} s")
    return r, lines
