"""Studies: scripts that regenerate every measured table and number the docs quote.

Each study is a module of this package with ``run(quick) -> Result`` and ``main(argv)``;
``python -m studies NAME [--quick] [--json]`` runs one, ``python -m studies --list`` lists them.
The findings live in ``docs/*.md``; a study only recomputes the numbers.  Everything is seeded.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["STUDIES", "Result", "Table", "fmt", "study_main"]

#: Study name -> (module, one-line description, where the docs quote it).
STUDIES: dict[str, tuple[str, str, str]] = {
    "bandwidth_scan": ("studies.bandwidth_scan", "RMS error vs bandwidth per controller family (DEFAULT_BANDWIDTH)",
                       "docs/sentry.md; parawrist.sentry.scenario.DEFAULT_BANDWIDTH"),
    "kalman_lead": ("studies.kalman_lead", "aim error of the Kalman-filtered fixes vs lead and accel_psd",
                    "docs/sentry.md"),
    "sentry_scenario": ("studies.sentry_scenario", "every controller on every scenario variant",
                        "docs/sentry.md"),
    "singularity_surface": ("studies.singularity_surface", "the singular surface and how the twist moves it",
                            "docs/singularity.md"),
    "workspace_presets": ("studies.workspace_presets", "workspace metrics of paper-initial vs paper-optimized",
                          "docs/workspace.md"),
    "stroke_sensitivity": ("studies.stroke_sensitivity", "the stroke-limit sweep of the workspace claim (§5.1)",
                           "docs/workspace.md"),
    "optimize_ga": ("studies.optimize_ga", "Eq. 3 of the presets and of the paper's GA over seeds",
                    "docs/optimize.md"),
    "delta_twist": ("studies.delta_twist", "what the twist delta does (inverse condition, coverage)",
                    "docs/optimize.md"),
    "nsga2_front": ("studies.nsga2_front", "best NSGA-II design by Eq. 3", "docs/optimize.md"),
    "dynamics_checks": ("studies.dynamics_checks", "body masses, §8 simplified model deviation, MuJoCo agreement",
                        "docs/dynamics.md"),
    "static_battery": ("studies.static_battery", "static targets: acquisition and the assembly mode, every "
                       "controller, ideal and with realism", "docs/realism.md"),
    "hard_cases": ("studies.hard_cases", "circling, under the mount, a glitch, a tall design: every controller, "
                   "ideal and with realism", "docs/sentry.md"),
}


def fmt(v: Any, spec: str = ".4g") -> str:
    """A table cell: numbers by ``spec``, None / non-finite as ``n/a`` / ``-``."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "-"
        return format(v, spec)
    return str(v)


@dataclass
class Table:
    """One Markdown table: ``headers`` (k,) and ``rows`` (n, k) of plain values (JSON-serialisable)."""

    caption: str
    headers: list[str]
    rows: list[list[Any]]
    spec: str = ".4g"

    def markdown(self) -> str:
        """The table as GitHub Markdown, preceded by its caption."""
        lines = [self.caption, "", "| " + " | ".join(self.headers) + " |", "|" + "---|" * len(self.headers)]
        lines += ["| " + " | ".join(fmt(c, self.spec) for c in r) + " |" for r in self.rows]
        return "\n".join(lines)


@dataclass
class Result:
    """What a study measured: tables, loose values (``name -> number``) and notes (plain text)."""

    title: str
    tables: list[Table] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        """Tables, values and notes as Markdown."""
        parts = [f"## {self.title}"]
        parts += [t.markdown() for t in self.tables]
        if self.values:
            parts.append("\n".join(f"- {k}: {fmt(v)}" for k, v in self.values.items()))
        parts += self.notes
        return "\n\n".join(parts)

    def to_json(self) -> dict:
        """A JSON-serialisable dict (tables as lists of row dicts)."""
        tables = [{"caption": t.caption, "rows": [dict(zip(t.headers, r, strict=True)) for r in t.rows]}
                  for t in self.tables]
        return {"title": self.title, "tables": tables, "values": self.values, "notes": self.notes}


def study_main(run: Callable[[bool], Result], doc: str | None, argv: Sequence[str] | None = None) -> int:
    """Parse ``[--quick] [--json]``, run the study, print Markdown (or one JSON object); return 0."""
    ap = argparse.ArgumentParser(description=(doc or "").splitlines()[0] if doc else None)
    ap.add_argument("--quick", action="store_true", help="smaller grids / fewer seeds: a smoke run of a few seconds")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of Markdown")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run(args.quick)
    wall = time.perf_counter() - t0
    if args.json:
        out = res.to_json()
        out["quick"], out["wall_s"] = args.quick, wall
        print(json.dumps(out, indent=2, default=float))
    else:
        print(res.markdown())
        print(f"\n(wall time {wall:.1f} s{', --quick' if args.quick else ''})")
    sys.stdout.flush()
    return 0
