"""``parawrist optimize``: the paper's GA on Eq. 3, or NSGA-II (:mod:`parawrist.optimize`).

``parawrist optimize --method ga|nsga2 --seed N [--workers K] [--scheduler ADDR [--connect-timeout S]] [--pop-size N]
[--generations N] --out DIR [--json]``

Writes into DIR, replacing it whole (:class:`parawrist._io.OutputDir`: staged next to it and
swapped in atomically; a failure leaves DIR as it was): ``result.json`` (best design, fitness,
history, ...; file names relative to DIR; the same bytes for the same command), ``timings.json``
(``elapsed_s``, and ``evaluation`` with the address of a local cluster), ``design.json`` (the best
design as a design file of ``docs/conventions.md``, named ``ga-best`` or ``nsga2-best``: every
command's ``--design`` takes it), for ``ga`` the figure ``convergence.png`` (best fitness per
generation against the paper's designs) and, for ``nsga2``, ``pareto.csv`` and the figure ``pareto.png``
(the reported best ringed).  :func:`run` returns the JSON object (keys
``best``, ``fitness``, ``paper_fitness``, ``initial_fitness``, ``elapsed_s``, ``evaluation``,
``files`` -- absolute paths, ``result.json`` last --, ...).  Lengths are
metres; degrees only where a name says ``_deg``, and the twist of ``best`` in radians says so too
(``delta_rad``, beside its ``range_deg``).  Bad options raise :class:`ValueError`
naming the option.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._io import OutputDir, atomic_write_text, plain, write_json
from ..design import Design
from ._common import ProgressBar, add_json, add_out, add_progress, check_int, finite, options, show_progress, suggest

__all__ = ["add_parser", "run", "command", "OptimizeOptions", "METHODS"]

METHODS = ("ga", "nsga2")


@dataclass(frozen=True)
class OptimizeOptions:
    """The options of ``parawrist optimize`` (defaults as on the command line; None = the method's own)."""

    out: str | None = None
    method: str = "ga"
    seed: Any = 0
    workers: Any = None
    scheduler: str | None = None
    connect_timeout: float = 10.0
    pop_size: Any = None
    generations: Any = None
    h_bounds: Any = None
    rb_bounds: Any = None
    rp_bounds: Any = None
    delta_bounds_deg: Any = None
    grid_step_deg: float | None = None
    progress: bool | None = None
    figure: bool = True


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``optimize`` subcommand to ``subparsers`` (from ``ArgumentParser.add_subparsers``)."""
    p = subparsers.add_parser(
        "optimize", help="optimise the design: the paper's GA on Eq. 3, or NSGA-II (coverage, dexterity, size)")
    p.add_argument("--method", default="ga", metavar="METHOD",
                   help="ga (paper §5.1, Eq. 3) or nsga2 (h, rb, rp, delta; Pareto set) (default ga)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="evaluate on a local Dask cluster of K worker processes (default: serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="evaluate on a running Dask cluster, e.g. tcp://HOST:8786")
    p.add_argument("--connect-timeout", type=finite, default=10.0, metavar="S",
                   help="with --scheduler: seconds for the whole connection, Dask's handshake included "
                   "(default 10)")
    p.add_argument("--pop-size", type=int, default=None,
                   help="population size (default: ga 3 as in the paper, nsga2 24)")
    p.add_argument("--generations", type=int, default=None, help="generations (default: ga 200, nsga2 25)")
    p.add_argument("--h-bounds", nargs=2, type=finite, default=None, metavar=("LO", "HI"),
                   help="bounds of h, m (default 0.15 0.35)")
    p.add_argument("--rb-bounds", nargs=2, type=finite, default=None, metavar=("LO", "HI"),
                   help="bounds of r_b, m (default 0.05 0.25)")
    p.add_argument("--rp-bounds", nargs=2, type=finite, default=None, metavar=("LO", "HI"),
                   help="bounds of r_p, m (default 0.05 0.25)")
    p.add_argument("--delta-bounds-deg", nargs=2, type=finite, default=None, metavar=("LO", "HI"),
                   help="nsga2: bounds of the platform twist delta, deg (default -60 60)")
    p.add_argument("--grid-step-deg", type=finite, default=None,
                   help="nsga2: step of the coarse workspace grid of the objectives, deg (default 8)")
    add_out(p, "directory for result.json (and pareto.csv)")
    add_progress(p, "progress line on stderr per generation (default: when stderr is a terminal)")
    p.add_argument("--figure", action=argparse.BooleanOptionalAction, default=True,
                   help="also write the figure: convergence.png (ga) or pareto.png (nsga2) (default yes)")
    add_json(p)
    p.set_defaults(func=command)
    return p


# ---------------------------------------------------------------------------- files
def _csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(float(v)) if isinstance(v, (float, np.floating)) else v for k, v in r.items()})
    return buf.getvalue()


# ---------------------------------------------------------------------------- run
def _bounds(o: OptimizeOptions) -> Any:
    from ..optimize.bounds import Bounds

    kw = {}
    for name, v in (("h", o.h_bounds), ("rb", o.rb_bounds), ("rp", o.rp_bounds)):
        if v is not None:
            kw[name] = tuple(v)
    if o.delta_bounds_deg is not None:
        if o.method != "nsga2":
            raise ValueError("--delta-bounds-deg: only nsga2 searches the twist (the paper GA keeps delta = 0)")
        kw["delta"] = tuple(math.radians(v) for v in o.delta_bounds_deg)
    return Bounds(**kw)



def _as_flag(fn: Any, *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, its ``ValueError`` about ``scheduler`` / ``workers`` naming the flag
    (``--scheduler: ...``), as ``parawrist sentry`` does."""
    try:
        return fn(*args, **kwargs)
    except ValueError as e:
        msg = str(e)
        if msg.startswith(("scheduler:", "workers:")):
            raise ValueError(f"--{msg}") from None
        raise


def run(args: Any) -> dict:
    """Run ``parawrist optimize`` for parsed ``args`` (a namespace or :class:`OptimizeOptions`); write the
    files; return the JSON object.

    Raises
    ------
    ValueError
        Unknown method, pop size < 2, generations < 1, bad bounds, a bad ``--scheduler`` address, one that
        cannot be reached within ``--connect-timeout`` or that is not a Dask scheduler, ...
    parawrist.errors.ClusterError
        The Dask cluster failed under the run (every worker lost, the scheduler gone): ``DIR`` is left as
        it was.
    """
    o = args if isinstance(args, OptimizeOptions) else options(OptimizeOptions, args)
    method = o.method
    if method not in METHODS:
        near = suggest(str(method), list(METHODS))
        hint = f" (did you mean {near!r}?)" if near else ""
        raise ValueError(f"--method: unknown method {method!r}{hint}; choose one of {', '.join(METHODS)}")
    out_dir = o.out
    if not out_dir:
        raise ValueError("--out: a directory is required")
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise ValueError(f"--out: {out_dir!r} exists and is not a directory")
    kw: dict[str, Any] = dict(seed=o.seed, bounds=_bounds(o))
    if o.pop_size is not None:
        kw["pop_size"] = o.pop_size
    if o.generations is not None:
        kw["generations"] = o.generations
    if o.grid_step_deg is not None:
        if method != "nsga2":
            raise ValueError("--grid-step-deg: only nsga2 uses a workspace grid")
        kw["grid_step"] = math.radians(o.grid_step_deg)
    progress = None
    if show_progress(o.progress):
        describe = ((lambda best: f"best Eq. 3 fitness {best:.4f}") if method == "ga"
                    else (lambda n: f"{n} designs on the front"))
        progress = ProgressBar(f"optimize {method}", unit="generations", describe=describe)

    # Validate the cheap options (with the flags' names) before starting a cluster.
    check_int("--seed", kw["seed"], 0, 2**32)
    if "pop_size" in kw:
        check_int("--pop-size", kw["pop_size"], 2)
    if "generations" in kw:
        check_int("--generations", kw["generations"], 1)
    workers, scheduler = o.workers, o.scheduler
    if workers is not None:
        check_int("--workers", workers, 1)
    if workers is not None and scheduler is not None:
        raise ValueError("--workers, --scheduler: give one or the other (a scheduler brings its own workers)")
    if (isinstance(o.connect_timeout, bool) or not isinstance(o.connect_timeout, (int, float))
            or not math.isfinite(o.connect_timeout) or o.connect_timeout <= 0):
        raise ValueError(f"--connect-timeout: must be a positive number of seconds, got {o.connect_timeout!r}")
    if scheduler is not None:
        from .._cluster import check_address

        _as_flag(check_address, scheduler)  # a bad address is refused before anything starts

    try:
        with OutputDir(out_dir) as od:
            out = _optimize(o, method, kw, progress, workers, scheduler, od)
    finally:
        if progress is not None:
            progress.close()
    return out


def _optimize(o: OptimizeOptions, method: str, kw: dict, progress: Any, workers: Any, scheduler: Any,
              od: OutputDir) -> dict:
    """Run the optimiser and write its files into ``od.stage``; the printed JSON object."""
    from ..optimize.distributed import Evaluator
    from ..optimize.fitness import fitness as eq3_fitness

    out_dir = od.stage
    files: list[str] = []
    with _as_flag(Evaluator, workers, scheduler, connect_timeout=o.connect_timeout) as ev:
        evaluation = {"mode": ev.mode, "workers": ev.n_workers, "scheduler": ev.address}
        if method == "ga":
            from ..optimize.ga import paper_ga

            res = paper_ga(evaluator=ev, progress=progress, **kw)
            out = res.summary()
            # the twist in radians says so beside the _deg ranges (tests/test_cli_units.py)
            out["best"] = {("delta_rad" if k == "delta" else k): v for k, v in out["best"].items()}
            best: Design | None = res.design
            if o.figure:
                from ..report.pareto import plot_convergence  # plotting only at the edge

                files.append(plot_convergence(
                    res.history, os.path.join(out_dir, "convergence.png"),
                    reference={"paper-optimized": res.paper_fitness, "paper-initial": res.initial_fitness},
                    title=f"GA on Eq. 3: seed {res.seed}, {res.generations} generations of {res.pop_size}"))
        else:
            from ..optimize.multiobjective import delta_finding, nsga2, objectives_array

            front = nsga2(evaluator=ev, progress=progress, **kw)
            if len(front) == 0:
                raise ValueError(
                    f"nsga2: no feasible design in {front.generations} generations of {front.pop_size}; widen the "
                    "bounds or run more generations")
            presets = [Design.preset(n) for n in ("paper-optimized", "paper-initial")]
            pf, inf = eq3_fitness(presets)
            out = front.summary()
            i = int(np.argmax(front.eq3_fitness))
            row = front.rows()[i]
            out["best"] = {
                "h": row["h_m"], "rb": row["rb_m"], "rp": row["rp_m"], "delta_rad": float(front.x[i, 3]),
                "delta_deg": row["delta_deg"], "coverage_sr": row["coverage_sr"], "dexterity": row["dexterity"],
                "size_deviation_m": row["size_deviation_m"],
                "range_deg": {"roll": row["D_roll_deg"], "pitch": row["D_pitch_deg"], "yaw": row["D_yaw_deg"]},
                "home_inverse_condition": row["home_inverse_condition"],
                "chosen_by": "highest Eq. 3 fitness in the Pareto set",
            }
            from ..optimize.fitness import designs_from_array

            best = designs_from_array(front.x[i:i + 1])[0]
            out["fitness"] = float(front.eq3_fitness[i])
            out["paper_fitness"] = float(pf)
            out["initial_fitness"] = float(inf)
            ref_x = np.array([[p.h, p.rb, p.rp, p.delta] for p in presets])
            ref = ev.map(objectives_array, ref_x, min_chunk=1, grid_step=front.grid_step,
                         min_yaw_range=front.min_yaw_range)
            out["reference"] = {n: {"coverage_sr": float(v[0]), "dexterity": float(v[1]),
                                    "size_deviation_m": float(v[2])}
                                for n, v in zip(("paper-optimized", "paper-initial"), ref)}
            out["delta_finding"] = delta_finding(grid_step=front.grid_step)
            files.append(atomic_write_text(os.path.join(out_dir, "pareto.csv"), _csv_text(front.rows())))
            if o.figure:
                from ..report.pareto import plot_pareto  # plotting only at the edge

                files.append(plot_pareto(front, os.path.join(out_dir, "pareto.png"), reference=out["reference"]))
    if best is not None:  # the best design as a design file (docs/conventions.md), for every --design
        path = os.path.join(out_dir, "design.json")
        best.replace(name=f"{method}-best").to_json(path)
        files.insert(0, path)
    out["evaluation"] = evaluation
    names = [od.relative(p) for p in files] + ["timings.json", "result.json"]
    saved = {k: v for k, v in out.items() if k != "elapsed_s"}
    # the address of a local cluster differs from run to run: timings.json keeps it
    saved["evaluation"] = {**evaluation, "scheduler": evaluation["scheduler"] if ev.mode == "remote" else None}
    saved["files"] = names
    write_json(os.path.join(out_dir, "timings.json"),
               plain({"elapsed_s": out.get("elapsed_s"), "evaluation": evaluation}))
    write_json(os.path.join(out_dir, "result.json"), plain(saved))
    out["files"] = [os.path.join(od.path, n) for n in names]
    return out


def _sentences(text: str) -> list[str]:
    """``text`` split into sentences (at ". " followed by a capital), without their final full stop."""
    import re

    return [p.rstrip(".") for p in re.split(r"(?<=\.)\s+(?=[A-Z])", text) if p.strip()]


def command(args: Any) -> tuple[dict, list[str]]:
    """:func:`run`, plus human-readable lines: ``(json_object, human_lines)``."""
    out = run(args)
    b = out["best"]
    lines = [
        f"{out['method']}: best h {b['h']:.4f} m, r_b {b['rb']:.4f} m, r_p {b['rp']:.4f} m, "
        f"delta {math.degrees(b['delta_rad']):.2f} deg; Eq. 3 fitness {out['fitness']:.2f}",
        f"  D ranges (deg): roll {b['range_deg']['roll']:.2f}, pitch {b['range_deg']['pitch']:.2f}, "
        f"yaw {b['range_deg']['yaw']:.2f}",
        f"  Eq. 3 of paper-optimized {out['paper_fitness']:.2f}, of paper-initial {out['initial_fitness']:.2f}",
    ]
    if out["method"] == "nsga2":
        lines.append(f"  Pareto set: {len(out['pareto'])} designs; coverage {b['coverage_sr']:.3f} sr, "
                     f"dexterity {b['dexterity']:.3f} for the best by Eq. 3")
        lines.append("  the twist delta (measured on paper-optimized; the whole finding is delta_finding.text in the "
                     "JSON and result.json):")
        short = [x for x in _sentences(out["delta_finding"]["text"])[1:] if len(x) <= 200]  # the gist, not the lists
        lines += [f"    - {x.strip()}." for x in short[:3]]
    lines.append("  wrote " + ", ".join(out["files"]))
    return out, lines
