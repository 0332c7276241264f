"""``parawrist workspace``: map, metrics and figures of a design (paper §5, Fig. 4).

``parawrist workspace --design NAME --step-deg S --out DIR [--workers K] [--compare] [--svg] [--json]``

Computes the workspace map of one design preset on an Euler grid of ``S`` deg, its metrics
(:func:`parawrist.workspace.metrics.workspace_metrics`) and the figures
(:mod:`parawrist.report.workspace_figs`), and writes ``metrics.json`` (file names relative to
``DIR``) and the PNGs into ``DIR``, replacing it whole (:class:`parawrist._io.OutputDir`: staged
next to it and swapped in atomically; a failure leaves ``DIR`` as it was).  ``--compare`` adds the paper's comparison of ``paper-initial`` and
``paper-optimized`` (§5, Fig. 4) at the same step.  Progress goes to stderr for maps of more
than two million nodes.  Bad options raise :class:`ValueError` naming the option.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._io import OutputDir, plain, write_json
from ..design import Design
from ..workspace.maps import EulerGrid, workspace_map
from ..workspace.metrics import workspace_metrics
from ..workspace.study import metric_changes, paper_designs
from ._common import (
    DEFAULT_DESIGN,
    ProgressBar,
    add_design,
    add_json,
    add_progress,
    finite,
    integer,
    load_design,
    options,
    show_progress,
)

__all__ = ["add_parser", "run", "command", "WorkspaceOptions", "DEFAULT_STEP_DEG", "MAX_STEP_DEG", "json_key",
           "labelled"]

#: Default grid step, deg: the 1 deg map of the whole box (23.5 million poses) takes 5-10 s on two cores.
DEFAULT_STEP_DEG = 1.0
#: Coarsest step accepted, deg (the grid's own limit, :meth:`EulerGrid.make`).
MAX_STEP_DEG = 30.0
#: Maps with more nodes than this report their progress on stderr.
_PROGRESS_NODES = 2_000_000
_KEYS = ("roll", "pitch", "yaw")
#: The angles (rad) of :func:`workspace_metrics`: in the JSON, beside the ``_deg`` keys, their keys say
#: ``_rad`` (the rule of every command's JSON: a key whose value is not SI says its unit, and so does an
#: angle in radians, in an output that also holds degrees; ``tests/test_cli_units.py``).
RAD_KEYS = frozenset({"step", "clear_angle", "singular_distance_home", "singular_distance_mean",
                      *(f"D_{k}" for k in _KEYS), *(f"D_{k}_refined" for k in _KEYS),
                      *(f"{k}_{end}" for k in _KEYS for end in ("min", "max"))})
#: The measures derived from radians: rad^3 (Euler box, Haar measure of SO(3)) and steradians.
DERIVED_KEYS = {"haar_volume": "haar_volume_rad3", "box_volume": "box_volume_rad3",
                "pointing_coverage": "pointing_coverage_sr"}


@dataclass(frozen=True)
class WorkspaceOptions:
    """The options of ``parawrist workspace`` (defaults as on the command line)."""

    out: str | None = None
    design: str = DEFAULT_DESIGN
    step_deg: Any = DEFAULT_STEP_DEG
    workers: Any = None
    compare: bool = False
    svg: bool = False
    progress: bool | None = None


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``workspace`` subcommand to ``subparsers`` (from ``ArgumentParser.add_subparsers``)."""
    p = subparsers.add_parser(
        "workspace", help="workspace map, metrics and figures of a design (paper §5, Fig. 4)",
        description="Sample the workspace (feasible orientations connected to home) on an Euler grid, "
                    "compute its metrics and write metrics.json and figures into --out.")
    add_design(p)
    p.add_argument("--step-deg", type=finite, default=DEFAULT_STEP_DEG, metavar="S",
                   help=f"grid step on roll, pitch and yaw, deg, in (0, {MAX_STEP_DEG:g}] "
                        f"(default {DEFAULT_STEP_DEG:g})")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for metrics.json and the figures (default: print the metrics, write nothing)")
    p.add_argument("--workers", type=integer, default=None, metavar="K", help="threads (default: every core)")
    p.add_argument("--compare", action="store_true",
                   help="also compare paper-initial with paper-optimized at the same step (§5, Fig. 4)")
    p.add_argument("--svg", action="store_true", help="also write every figure as SVG")
    add_progress(p, "progress bar on stderr (default: on a terminal, for maps of more than "
                    f"{_PROGRESS_NODES:,} poses)")
    add_json(p)
    p.set_defaults(func=command)
    return p


# ---------------------------------------------------------------------------- validation and output
def _check(o: WorkspaceOptions) -> tuple[Design, float, int | None]:
    design = load_design(o.design)
    try:
        step_deg = float(o.step_deg)
    except (TypeError, ValueError):
        raise ValueError(f"--step-deg: expected a number, got {o.step_deg!r}") from None
    if not (math.isfinite(step_deg) and 0.0 < step_deg <= MAX_STEP_DEG):
        raise ValueError(f"--step-deg: must lie in (0, {MAX_STEP_DEG:g}] deg, got {step_deg:g}")
    workers = o.workers
    if workers is not None:
        if isinstance(workers, bool) or int(workers) != workers or int(workers) < 1:
            raise ValueError(f"--workers: must be an integer >= 1, got {workers!r}")
        workers = int(workers)
    try:
        EulerGrid.make(math.radians(step_deg))  # refuses grids too large to hold
    except ValueError as exc:
        raise ValueError(f"--step-deg: {str(exc).split(': ', 1)[-1]}") from None
    return design, step_deg, workers


def _deg(v: float | None) -> float | None:
    """rad -> deg, rounded to 1e-9 deg (a range walked at 1 deg reads 82.0, not 82.00000000000007)."""
    return None if v is None else round(math.degrees(v), 9)


def json_key(key: str) -> str:
    """The JSON key of the :func:`workspace_metrics` key ``key``: with its unit when it is an angle in
    radians (``D_roll`` -> ``D_roll_rad``) or a measure of them (``pointing_coverage`` ->
    ``pointing_coverage_sr``); other keys (fractions, counts, dexterity) as they are."""
    return f"{key}_rad" if key in RAD_KEYS else DERIVED_KEYS.get(key, key)


def labelled(metrics: Mapping) -> dict:
    """``metrics`` (the SI dict of :func:`workspace_metrics`) with the JSON keys of :func:`json_key`,
    in the same order and with the same values."""
    return {json_key(k): v for k, v in metrics.items()}


def _summary(metrics: Mapping) -> dict:
    """The JSON view of one design's metrics (degrees labelled ``_deg``; the SI dict under ``metrics``, its
    angles labelled ``_rad``: :func:`labelled`)."""
    return {
        "reachable_fraction": metrics["reachable_fraction"],
        "range_deg": {k: _deg(metrics[f"D_{k}"]) for k in _KEYS},
        "limits_deg": {k: [_deg(metrics[f"{k}_min"]), _deg(metrics[f"{k}_max"])] for k in _KEYS},
        "range_refined_deg": {k: _deg(metrics[f"D_{k}_refined"]) for k in _KEYS},
        "feasible_fraction": metrics["feasible_fraction"],
        "haar_fraction": metrics["haar_fraction"],
        "haar_volume_rad3": metrics["haar_volume"],
        "pointing_coverage_sr": metrics["pointing_coverage"],
        "pointing_fraction": metrics["pointing_fraction"],
        "dexterity_mean": metrics["dexterity_mean"],
        "dexterity_min": metrics["dexterity_min"],
        "dexterity_p10": metrics["dexterity_p10"],
        "singular_distance_home_deg": _deg(metrics["singular_distance_home"]),
        "singular_distance_mean_deg": _deg(metrics["singular_distance_mean"]),
        "singular_clear_fraction": metrics["singular_clear_fraction"],
        "metrics": labelled(metrics),
    }


# ---------------------------------------------------------------------------- the command
def run(args: Any) -> dict:
    """Compute the map, metrics and figures of ``args.design`` and write them into ``args.out``.

    Parameters
    ----------
    args : argparse.Namespace or WorkspaceOptions
        ``design`` (preset name), ``step_deg`` (deg), ``out`` (directory), ``workers``
        (int or None), ``compare`` (bool), ``svg`` (bool); missing ones take their defaults.

    Returns
    -------
    dict
        ``design``, ``step_deg``, ``reachable_fraction`` (home-connected share of the whole
        roll x pitch x yaw box), ``range_deg`` {roll, pitch, yaw} (the D ranges of Eq. 3 walked
        at this step, deg), ``limits_deg``, ``range_refined_deg``, the volume, pointing,
        dexterity and singularity metrics (``*_deg`` in degrees, ``haar_volume_rad3``,
        ``pointing_coverage_sr``, the rest as in :func:`workspace_metrics`), ``metrics`` (the SI dict,
        its angles ``*_rad`` and measures ``*_rad3`` / ``*_sr``: :func:`json_key`), ``comparison`` (with
        ``--compare``; ``changes`` keyed by :func:`json_key` too) and ``files`` (every path written, absolute, ``metrics.json`` last; the
        file holds the same object with the names relative to ``DIR``).

    Raises
    ------
    ValueError
        Unknown design, step outside (0, 30] deg, bad workers, output directory not writable (or not
        empty and holding no parawrist run).
    parawrist._io.OutputError
        An output could not be written (a full disk, ...), naming the file; ``DIR`` is left as it was.
    """
    o = args if isinstance(args, WorkspaceOptions) else options(WorkspaceOptions, args)
    design, step_deg, workers = _check(o)
    if o.out is None:
        return _compute(o, design, step_deg, workers, None)
    out = OutputDir(o.out)  # checks --out and makes the staging directory
    with out:
        result = _compute(o, design, step_deg, workers, out)
    return result


def _map_and_metrics(o: WorkspaceOptions, design: Design, name: str, step: float, step_deg: float,
                     workers: int | None) -> tuple[Any, Any]:
    """One design's map and metrics, with a progress bar when asked (:func:`show_progress`)."""
    nodes = int(np.prod(EulerGrid.make(step).shape))
    bar = show_progress(o.progress) and (o.progress is True or nodes > _PROGRESS_NODES)
    if not bar:
        wmap = workspace_map(design, step, workers=workers)
        return wmap, workspace_metrics(wmap, workers=workers)
    with ProgressBar(f"workspace {name} ({step_deg:g} deg, {nodes:,} poses)", unit="slices") as pb:
        wmap = workspace_map(design, step, workers=workers, progress=pb)
    with ProgressBar(f"workspace {name}: metrics (dexterity, singularity distance)") as pb:
        metrics = workspace_metrics(wmap, workers=workers)
    return wmap, metrics


def _compute(o: WorkspaceOptions, design: Design, step_deg: float, workers: int | None,
             out: OutputDir | None) -> dict:
    """The map, metrics and figures, written into ``out.stage`` (none without ``out``); the printed JSON
    object."""
    from ..report import workspace_figs as figs  # plotting only at the edge

    step = math.radians(step_deg)
    name = design.name
    wmap, metrics = _map_and_metrics(o, design, name, step, step_deg, workers)
    staged: list[str] = []
    if out is not None:
        stage = out.stage
        staged += figs.workspace_3d_figure(wmap, os.path.join(stage, "workspace_3d.png"), metrics=metrics,
                                           svg=o.svg)
        staged += figs.pointing_figure(wmap, os.path.join(stage, "pointing.png"), svg=o.svg)

    result: dict = {"design": name, "step_deg": step_deg, **_summary(metrics)}
    if o.compare:
        designs = paper_designs()
        maps, mets = {}, {}
        for n, d in designs.items():
            if n == name:
                maps[n], mets[n] = wmap, metrics
                continue
            maps[n], mets[n] = _map_and_metrics(o, d, n, step, step_deg, workers)
        base = next(iter(designs))
        result["comparison"] = {
            "baseline": base,
            "designs": {n: _summary(m) for n, m in mets.items()},
            "changes": {n: labelled(metric_changes(mets[base], mets[n])) for n in designs if n != base},
        }
        if out is not None:
            staged += figs.comparison_figure(maps, os.path.join(out.stage, "comparison.png"), metrics=mets,
                                             svg=o.svg)
    if out is None:
        return {**plain(result), "files": []}
    names = [out.relative(p) for p in staged] + ["metrics.json"]
    result["files"] = names
    result = plain(result)
    write_json(os.path.join(out.stage, "metrics.json"), result)
    return {**result, "files": [os.path.join(out.path, n) for n in names]}


def command(args: Any) -> tuple[dict, list[str]]:
    """:func:`run` in the ``parawrist`` command convention: ``(json_object, human_lines)``."""
    r = run(args)
    rd = r["range_deg"]
    lines = [
        f"{r['design']} on a {r['step_deg']:g} deg grid:",
        f"  reachable fraction {r['reachable_fraction']:.4f} of the roll x pitch x yaw box "
        f"(Haar {r['haar_fraction']:.4f} of SO(3))",
        f"  D ranges (Eq. 3): roll {rd['roll']:.1f}, pitch {rd['pitch']:.1f}, yaw {rd['yaw']:.1f} deg",
        f"  pointing coverage {r['pointing_coverage_sr']:.3f} sr ({r['pointing_fraction']:.3f} of the sphere)",
        f"  dexterity mean {r['dexterity_mean']:.3f}, worst {r['dexterity_min']:.3g}, "
        f"10th percentile {r['dexterity_p10']:.3f}",
    ]
    dh = r["singular_distance_home_deg"]
    lines.append("  no singular pose in the box" if dh is None else
                 f"  singularity distance: home {dh:.1f} deg, mean {r['singular_distance_mean_deg']:.1f} deg, "
                 f"{r['singular_clear_fraction']:.3f} of the workspace farther than 5 deg")
    if "comparison" in r:
        c = r["comparison"]
        for n, s in c["designs"].items():
            lines.append(f"  compare {n}: reachable {s['reachable_fraction']:.4f}, Haar {s['haar_fraction']:.4f}, "
                         f"pointing {s['pointing_coverage_sr']:.3f} sr")
    lines += [f"  wrote {f}" for f in r["files"]]
    return r, lines
