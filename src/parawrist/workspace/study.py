"""Design comparison studies of the workspace (paper §5, §5.1 and Fig. 4).

§5.1 says of the GA result (``paper-optimized``) that "it is clear that the
optimized workspace is bigger than the original" (``paper-initial``).  The paper
does not give every limit it used, so the project measures the claim instead of
assuming it (``docs/conventions.md``):

* :func:`compare_designs` computes every metric of :func:`~.metrics.workspace_metrics`
  for several designs and how each one changes against the first (the baseline);
* :func:`stroke_sensitivity` repeats the volume comparison over a sweep of leg
  stroke limits ``[stroke_min, stroke_max]`` and reports where the claim holds;
* :func:`finding_text` states the measured finding in plain words.

Every number is measured on an Euler grid, recorded in each result (``step``).
The sweep defaults to 2 deg: coarser grids (3-5 deg) cut thin necks of
``paper-initial``'s workspace and flip some of the comparisons
(:data:`DEFAULT_SWEEP_STEP`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from .._validate import bounded, callable_or_none, flag, work_limit
from ..design import Design, as_design
from ..tolerances import DESIGN_LENGTH, MAX_POSE_CHECKS
from .maps import WorkspaceMap, angle_ranges, grid_nodes, map_step, thread_count, walk_poses, workspace_map
from .metrics import VOLUME_METRICS, workspace_metrics

__all__ = [
    "paper_designs", "compare_designs", "metric_changes", "stroke_sensitivity", "adapt_tubes", "finding_text",
    "DEFAULT_STROKE_MIN", "DEFAULT_STROKE_MAX", "DEFAULT_SWEEP_STEP", "HIGHER_IS_BETTER",
]

#: Sweep of the minimum leg length, m.  The defaults span the valid range of the default tubes
#: (>= piston_length 0.16866 m) and go below it with shorter pistons (see :func:`adapt_tubes`);
#: paper-initial needs <= 0.200 m (its home legs), so the sweep stops just short of that.
DEFAULT_STROKE_MIN = (0.13, 0.15, 0.16866, 0.18, 0.19, 0.195, 0.199)
#: Sweep of the maximum leg length, m; paper-optimized needs >= 0.2530 m (its home legs), the
#: default tubes allow <= 0.33732 m (cylinder + piston), beyond that the cylinder is lengthened.
DEFAULT_STROKE_MAX = (0.27, 0.30, 0.33, 0.33732, 0.37, 0.40)
#: Default grid step of the sweep, rad.  2 deg, not coarser: at 3 and 4 deg the grid cuts thin
#: necks of paper-initial's workspace (at stroke [0.19, 0.33] m its home-connected fraction
#: drops from 0.0370 at 2 deg to 0.0263 at 3 deg while its feasible fraction stays 0.037),
#: which flips the comparison; 2 deg agrees with 1 deg to about 1 per cent.
DEFAULT_SWEEP_STEP = math.radians(2.0)

#: Metrics where a larger value means a better (bigger or better-conditioned) workspace.  The
#: others (bookkeeping such as ``step`` and the signed limits ``roll_min`` ...) are not judged.
HIGHER_IS_BETTER = (
    "reachable_fraction", "feasible_fraction", "haar_fraction", "haar_volume", "box_volume",
    "pointing_coverage", "pointing_fraction", "D_roll", "D_pitch", "D_yaw", "D_roll_refined",
    "D_pitch_refined", "D_yaw_refined", "dexterity_mean", "dexterity_min", "dexterity_p10",
    "dexterity_mean_haar", "singular_distance_home", "singular_distance_mean", "singular_clear_fraction",
)
#: Relative change below which a metric counts as unchanged.
_SAME = 1e-9
#: Absolute change below which a metric counts as unchanged (e.g. a dexterity minimum of 1e-17
#: against 2e-17: both designs are singular there, the difference is rounding).
_SAME_ABS = 1e-12


def _design_map(designs: Any) -> dict[str, Design]:
    """``designs`` as a dict name -> Design; else ``TypeError``/``ValueError`` naming ``designs``."""
    if not isinstance(designs, Mapping):
        raise TypeError(f"designs: expected a mapping name -> parawrist.Design, got {type(designs).__name__}")
    out = {}
    for k, v in designs.items():
        if not isinstance(k, str):
            raise ValueError(f"designs: names must be strings, got {k!r}")
        out[k] = as_design(v, f"designs[{k!r}]")
    return out


def _map_step(step: Any) -> float:
    """A map's grid step, rad, in (0, 30 deg] (``EulerGrid.make`` refuses grids too large to hold)."""
    return map_step(step)


def _check_maps(name: str, maps: int, step: float, what: str) -> None:
    """Refuse a study of ``maps`` whole-box maps (each with its D-range walk) beyond ``MAX_POSE_CHECKS`` poses."""
    per = grid_nodes(step) + walk_poses(step, 1e-6)
    work_limit(name, f"{what}: {maps} maps of {grid_nodes(step):.3g} nodes at {step:.3g} rad", maps * per,
               MAX_POSE_CHECKS, hint=f"at most {max(1, int(MAX_POSE_CHECKS // per))} such maps a call, or a coarser step")


def _strokes(name: str, values: Any) -> list[float]:
    """A non-empty sequence of stroke limits, m, each a real number in (0, 2 * DESIGN_LENGTH max]."""
    if isinstance(values, (str, bytes)) or values is None:
        raise ValueError(f"{name}: expected a sequence of leg lengths in m, got {values!r}")
    try:
        vals = list(values)
    except TypeError as exc:
        raise ValueError(f"{name}: expected a sequence of leg lengths in m, got {values!r}") from exc
    if not vals:
        raise ValueError(f"{name}: need at least one value")
    return [bounded(name, v, 0.0, 2 * DESIGN_LENGTH[1], unit="m", open_lo=True) for v in vals]


def paper_designs(**overrides: Any) -> dict[str, Design]:
    """The paper's comparison of §5 / Fig. 4: ``paper-initial`` (baseline) and ``paper-optimized``."""
    return {n: Design.preset(n, **overrides) for n in ("paper-initial", "paper-optimized")}


def metric_changes(baseline: Mapping, other: Mapping, keys: Sequence[str] = HIGHER_IS_BETTER) -> dict:
    """How each metric of ``other`` compares with ``baseline``.

    Returns
    -------
    dict
        ``{metric: {"baseline", "value", "ratio", "change"}}`` with ``ratio = value / baseline``
        (None when the baseline is 0 or a value is missing) and ``change`` one of
        ``"grows"``, ``"shrinks"``, ``"same"`` (change below 1e-9 relative or 1e-12
        absolute) or ``"n/a"``.
    """
    out = {}
    for k in keys:
        a, b = baseline.get(k), other.get(k)
        if a is None or b is None:
            out[k] = {"baseline": a, "value": b, "ratio": None, "change": "n/a"}
            continue
        a, b = float(a), float(b)
        ratio = b / a if a != 0.0 else None
        scale = max(abs(a), abs(b))
        if scale == 0.0 or abs(b - a) <= max(_SAME * scale, _SAME_ABS):
            change = "same"
        else:
            change = "grows" if b > a else "shrinks"
        out[k] = {"baseline": a, "value": b, "ratio": ratio, "change": change}
    return out


def compare_designs(designs: Mapping[str, Design], step: float, *, workers: int | None = None,
                    keep_maps: bool = False, progress: Callable | None = None) -> dict:
    """Every workspace metric for each design, and how each changes against the first.

    Parameters
    ----------
    designs : mapping name -> Design
        The first entry is the baseline (for the paper: :func:`paper_designs`).
    step : float, rad
        Grid step of the maps.
    workers : int, optional
        Threads per map (default: every core).
    keep_maps : bool
        Also return the :class:`WorkspaceMap` objects (for figures) under ``"maps"``.
    progress : callable(name, done, total), optional
        Forwarded from each map's progress callback.

    Returns
    -------
    dict
        ``step`` (rad), ``baseline`` (name), ``metrics`` {name: metrics dict},
        ``changes`` {name: :func:`metric_changes` against the baseline} for every other design,
        ``maps`` {name: WorkspaceMap} when ``keep_maps``.
    """
    designs = _design_map(designs)
    if not designs:
        raise ValueError("designs: need at least one design")
    step = _map_step(step)
    # each design: its map and its metrics (the det J grid and the distance transform, ~one more pass)
    _check_maps("designs, step", 2 * len(designs), step, f"comparing {len(designs)} designs")
    thread_count(workers)
    keep_maps = flag("keep_maps", keep_maps)
    callable_or_none("progress", progress)
    names = list(designs)
    metrics, maps = {}, {}
    for name in names:
        cb = None if progress is None else (lambda done, total, _n=name: progress(_n, done, total))
        m = workspace_map(designs[name], step, workers=workers, progress=cb)
        metrics[name] = workspace_metrics(m, workers=workers)
        if keep_maps:
            maps[name] = m
    base = names[0]
    out = {
        "step": float(step),
        "baseline": base,
        "metrics": metrics,
        "changes": {n: metric_changes(metrics[base], metrics[n]) for n in names[1:]},
    }
    if keep_maps:
        out["maps"] = maps
    return out


def adapt_tubes(design: Design, stroke: tuple[float, float]) -> Design:
    """``design`` with new stroke limits, lengthening or shortening the tubes only as much as needed.

    ``Design`` requires ``piston_length <= stroke_min`` (the piston may not pass the base
    joint) and ``stroke_max <= cylinder_length + piston_length`` (it may not leave the
    cylinder).  The tubes keep their lengths when the new limits allow it; otherwise
    ``piston_length = min(piston_length, stroke_min)`` and
    ``cylinder_length = max(cylinder_length, stroke_max - piston_length)``.  Longer or
    shorter tubes change the collision check too, which the sweep records.

    Raises
    ------
    ValueError
        If the design is invalid with these limits (e.g. its home legs fall outside them).
    """
    lo, hi = float(stroke[0]), float(stroke[1])
    lp = min(design.piston_length, lo)
    lc = max(design.cylinder_length, hi - lp)
    return design.replace(stroke=(lo, hi), piston_length=lp, cylinder_length=lc)


def _volume_metrics(m: WorkspaceMap) -> dict:
    r = angle_ranges(m.design, step=m.grid.step, refine_tol=0.0)
    return {
        "reachable_fraction": m.reachable_fraction,
        "feasible_fraction": float(m.feasible.mean()),
        "haar_fraction": m.haar_fraction,
        "pointing_coverage": m.pointing_coverage,
        "D_roll": r["D"][0], "D_pitch": r["D"][1], "D_yaw": r["D"][2],
    }


def stroke_sensitivity(designs: Mapping[str, Design] | None = None, *, step: float = DEFAULT_SWEEP_STEP,
                       stroke_min: Sequence[float] = DEFAULT_STROKE_MIN,
                       stroke_max: Sequence[float] = DEFAULT_STROKE_MAX,
                       workers: int | None = None, full_default: bool = True) -> dict:
    """Does "the optimised workspace is bigger" (§5.1) hold, and under which stroke limits?

    First the two designs are compared with their own (default) limits, every metric
    (:func:`compare_designs`).  Then both get the same stroke ``[lo, hi]`` for every
    ``lo`` in ``stroke_min`` and ``hi`` in ``stroke_max`` (tubes adapted by
    :func:`adapt_tubes`) and the volume metrics (reachable fraction, Haar fraction,
    pointing coverage) and Eq. 3 ranges are measured.  The claim *holds* at a sweep cell
    when the candidate beats the baseline on all three volume metrics.

    Parameters
    ----------
    designs : mapping name -> Design, optional
        Exactly two: baseline first, candidate second (default :func:`paper_designs`).
    step : float, rad
        Grid step of every map.  Default 2 deg (:data:`DEFAULT_SWEEP_STEP`; a 42-cell sweep
        takes about two minutes on two cores); coarser grids can break the connectivity
        of thin parts of a workspace, so check a coarse sweep's ``feasible_fraction``
        against its ``reachable_fraction``.
    stroke_min, stroke_max : sequences of float, m
    workers : int, optional
    full_default : bool
        Compute the full metrics (dexterity, singularity distance) at the default limits.

    Returns
    -------
    dict
        ``step`` (rad), ``baseline``, ``candidate`` (names), ``volume_metrics`` (names),
        ``default``: {``stroke`` (baseline's limits, m), ``metrics``, ``changes``,
        ``grows``, ``shrinks`` (lists of metric names)}, ``sweep``: one row per (lo, hi)
        with ``stroke_min``, ``stroke_max``, ``piston_length``, ``cylinder_length`` (m),
        ``valid``, ``reason`` (why invalid, else None), ``baseline`` / ``candidate``
        (volume metrics and D ranges), ``ratio`` {metric: candidate / baseline},
        ``claim_holds`` (all three volume ratios > 1), ``claim_holds_for`` (the volume
        metrics with ratio > 1); ``claim_cells`` (list of [lo, hi] where it holds),
        ``best`` (the valid row with the largest smallest volume ratio, or None).
    """
    designs = paper_designs() if designs is None else _design_map(designs)
    if len(designs) != 2:
        raise ValueError(f"designs: need exactly two (baseline, candidate), got {len(designs)}")
    step = _map_step(step)
    lows = _strokes("stroke_min", stroke_min)
    highs = _strokes("stroke_max", stroke_max)
    thread_count(workers)
    full_default = flag("full_default", full_default)
    _check_maps("stroke_min, stroke_max, step", (4 if full_default else 2) + 2 * len(lows) * len(highs), step,
                f"a sweep of {len(lows)} x {len(highs)} stroke cells")
    (bname, bdes), (cname, cdes) = designs.items()

    if full_default:
        cmp = compare_designs(designs, step, workers=workers)
        default_metrics = cmp["metrics"]
        changes = cmp["changes"][cname]
    else:
        default_metrics = {n: _volume_metrics(workspace_map(d, step, workers=workers)) for n, d in designs.items()}
        changes = metric_changes(default_metrics[bname], default_metrics[cname],
                                 keys=[k for k in HIGHER_IS_BETTER if k in default_metrics[bname]])
    default = {
        "stroke": list(bdes.stroke),
        "metrics": default_metrics,
        "changes": changes,
        "grows": [k for k, v in changes.items() if v["change"] == "grows"],
        "shrinks": [k for k, v in changes.items() if v["change"] == "shrinks"],
    }

    rows: list[dict[str, Any]] = []
    for lo in lows:
        for hi in highs:
            row: dict[str, Any] = {
                "stroke_min": lo, "stroke_max": hi, "piston_length": None, "cylinder_length": None,
                "valid": False, "reason": None, "baseline": None, "candidate": None, "ratio": None,
                "claim_holds": False, "claim_holds_for": []}
            try:
                b2, c2 = adapt_tubes(bdes, (lo, hi)), adapt_tubes(cdes, (lo, hi))
            except ValueError as exc:
                row["reason"] = str(exc)
                rows.append(row)
                continue
            row["piston_length"], row["cylinder_length"] = b2.piston_length, b2.cylinder_length
            try:
                vb = _volume_metrics(workspace_map(b2, step, workers=workers))
                vc = _volume_metrics(workspace_map(c2, step, workers=workers))
            except ValueError as exc:  # home infeasible (e.g. a collision at home)
                row["reason"] = str(exc)
                rows.append(row)
                continue
            ratio: dict[str, Any] = {k: (vc[k] / vb[k] if vb[k] > 0 else None) for k in vb}  # float or None
            holds_for = [k for k in VOLUME_METRICS if ratio[k] is not None and ratio[k] > 1.0]
            row.update(valid=True, baseline=vb, candidate=vc, ratio=ratio,
                       claim_holds=len(holds_for) == len(VOLUME_METRICS), claim_holds_for=holds_for)
            rows.append(row)

    valid = [r for r in rows if r["valid"]]
    best = max(valid, key=lambda r: min(r["ratio"][k] or 0.0 for k in VOLUME_METRICS), default=None)
    return {
        "step": float(step),
        "baseline": bname,
        "candidate": cname,
        "volume_metrics": list(VOLUME_METRICS),
        "default": default,
        "sweep": rows,
        "claim_cells": [[r["stroke_min"], r["stroke_max"]] for r in rows if r["claim_holds"]],
        "best": best,
    }


# ---------------------------------------------------------------------------- plain words
_LABEL = {
    "reachable_fraction": "reachable fraction of the Euler box",
    "haar_fraction": "Haar (SO(3)) volume fraction",
    "pointing_coverage": "pointing coverage",
    "D_roll": "D_roll", "D_pitch": "D_pitch", "D_yaw": "D_yaw",
}


def _fmt_metric(k: str, v: float | None) -> str:
    if v is None:
        return "n/a"
    if k.startswith("D_") or k.startswith("singular_distance"):
        return f"{math.degrees(v):.1f} deg"
    if k == "pointing_coverage":
        return f"{v:.3f} sr"
    return f"{v:.4f}"


def finding_text(result: Mapping) -> str:
    """The measured finding of :func:`stroke_sensitivity` in plain words, quoting the numbers.

    Raises ``TypeError``/``ValueError`` naming ``result`` if it is not such a result.
    """
    if not isinstance(result, Mapping):
        raise TypeError(f"result: expected the dict of stroke_sensitivity, got {type(result).__name__}")
    try:
        return _finding_text(result)
    except (KeyError, TypeError, IndexError, AttributeError, ValueError) as exc:
        raise ValueError(f"result: not a stroke_sensitivity result ({type(exc).__name__}: {exc})") from None


def _finding_text(result: Mapping) -> str:
    b, c = result["baseline"], result["candidate"]
    step_deg = math.degrees(result["step"])
    d = result["default"]
    mb, mc = d["metrics"][b], d["metrics"][c]
    lo, hi = d["stroke"]
    note = ("" if step_deg <= 2.0 + 1e-9 else
            "; coarser than 2 deg, so thin necks of a workspace may be cut: compare reachable with feasible")
    lines = [
        f"Measured on a {step_deg:.3g} deg Euler grid{note}.",
        f"With the default stroke [{lo:.3f}, {hi:.3f}] m, {c} against {b}:",
    ]
    for k in ("reachable_fraction", "haar_fraction", "pointing_coverage", "D_roll", "D_pitch", "D_yaw"):
        ch = d["changes"].get(k)
        if ch is None:
            continue
        r = ch["ratio"]
        lines.append(f"  {_LABEL[k]}: {_fmt_metric(k, mb.get(k))} -> {_fmt_metric(k, mc.get(k))} "
                     f"({ch['change']}{'' if r is None else f', x{r:.2f}'})")
    vol_shrink = [k for k in VOLUME_METRICS if k in d["shrinks"]]
    others = [k for k in d["grows"] if k not in VOLUME_METRICS]
    if vol_shrink:
        lines.append(f"So under the default limits the optimised workspace is NOT bigger by volume: "
                     f"{', '.join(_LABEL[k] for k in vol_shrink)} shrink(s).")
    else:
        lines.append("So under the default limits the optimised workspace is bigger by every volume metric.")
    if others:
        lines.append(f"What grows: {', '.join(others)}; what shrinks: {', '.join(d['shrinks']) or 'nothing'}.")
    valid = [r for r in result["sweep"] if r["valid"]]
    holds = [r for r in valid if r["claim_holds"]]
    lines.append(f"Stroke sweep: {len(valid)} valid cells (stroke_min in "
                 f"{sorted({r['stroke_min'] for r in valid})} m, stroke_max in "
                 f"{sorted({r['stroke_max'] for r in valid})} m).")
    if holds:
        lines.append(f"The claim (bigger by all three volume metrics) holds in {len(holds)} of them:")
        for r in holds:
            rr = r["ratio"]
            lines.append(f"  stroke [{r['stroke_min']:.3f}, {r['stroke_max']:.3f}] m (tubes {r['piston_length']:.4f} / "
                         f"{r['cylinder_length']:.4f} m): ratios reachable x{rr['reachable_fraction']:.2f}, "
                         f"Haar x{rr['haar_fraction']:.2f}, pointing x{rr['pointing_coverage']:.2f}")
    else:
        lines.append("The claim (bigger by all three volume metrics) holds in none of them.")
    if valid:
        lows = sorted({r["stroke_min"] for r in valid})
        highs = sorted({r["stroke_max"] for r in valid})
        cell = {(r["stroke_min"], r["stroke_max"]): r for r in valid}
        lines.append(f"Smallest of the three volume ratios ({c} / {b}; > 1 = the claim holds), "
                     "rows stroke_min (m), columns stroke_max (m):")
        lines.append("  " + " " * 8 + "".join(f"{h:>9.4g}" for h in highs))
        for lo_ in lows:
            cells = []
            for h in highs:
                r = cell.get((lo_, h))
                if r is None:
                    cells.append(f"{'-':>9}")
                else:
                    v = min(r["ratio"][k] or 0.0 for k in VOLUME_METRICS)
                    cells.append(f"{v:>8.3f}" + ("*" if r["claim_holds"] else " "))
            lines.append(f"  {lo_:<8.4g}" + "".join(cells))
    best = result.get("best")
    if best is not None and not holds:
        rr = best["ratio"]
        lines.append(f"Closest: stroke [{best['stroke_min']:.3f}, {best['stroke_max']:.3f}] m with ratios reachable "
                     f"x{rr['reachable_fraction']:.2f}, Haar x{rr['haar_fraction']:.2f}, "
                     f"pointing x{rr['pointing_coverage']:.2f}.")
    return "\n".join(lines)
