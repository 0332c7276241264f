"""Stroke sensitivity: under which leg-stroke limits "the optimised workspace is bigger" (§5.1) holds.

:func:`parawrist.workspace.stroke_sensitivity` gives both presets the same stroke ``[lo, hi]``
(tubes adapted by ``parawrist.workspace.study.adapt_tubes``) on a 2 deg grid and compares the
three volume metrics (reachable fraction, Haar fraction, pointing coverage).  Then the cells where
the claim holds are re-measured at 1 deg, and the grid-step check of docs/workspace.md
(``paper-initial`` at stroke [0.19, 0.33] m on 3, 2 and 1 deg grids).  Quoted in
docs/workspace.md ("Stroke limits and the claim").  Full: 3-4 minutes (84 maps at 2 deg, 10 at
1 deg); ``--quick``: 4 deg, a 2 x 2 sweep, no 1 deg checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import parawrist as pw
from parawrist.workspace import paper_designs, stroke_sensitivity
from parawrist.workspace.study import adapt_tubes

from . import Result, Table, study_main

VOLUME = ("reachable_fraction", "haar_fraction", "pointing_coverage")
#: The cells the docs re-measure at 1 deg.
CHECK_CELLS = ((0.199, 0.30), (0.195, 0.33), (0.199, 0.33), (0.16866, 0.40))


def volumes(design: pw.Design, step: float) -> dict:
    """Feasible, reachable, Haar fractions and pointing coverage (sr) of one map."""
    m = pw.workspace_map(design, step)
    return {"feasible_fraction": float(m.feasible.mean()), "reachable_fraction": m.reachable_fraction,
            "haar_fraction": m.haar_fraction, "pointing_coverage": m.pointing_coverage}


def run(quick: bool = False) -> Result:
    """The sweep table, the ratios where the claim holds, the 1 deg checks and the grid-step check."""
    step_deg = 4.0 if quick else 2.0
    if quick:
        s = stroke_sensitivity(step=math.radians(step_deg), full_default=False, stroke_min=(0.16866, 0.199),
                               stroke_max=(0.33, 0.40))
    else:
        s = stroke_sensitivity(step=math.radians(step_deg), full_default=False)
    lows = sorted({r["stroke_min"] for r in s["sweep"]})
    highs = sorted({r["stroke_max"] for r in s["sweep"]})
    cell = {(r["stroke_min"], r["stroke_max"]): r for r in s["sweep"]}

    def smallest(r):
        if not r["valid"]:
            return "invalid"
        v = min(r["ratio"][k] for k in VOLUME)
        return f"{v:.3f}{'*' if r['claim_holds'] else ''}"

    res = Result(f"Stroke sensitivity of the workspace comparison ({step_deg:g} deg grid)")
    res.tables.append(Table("Smallest of the three volume ratios (optimized / initial); * = the claim holds",
                            ["stroke_min \\ stroke_max (m)", *[f"{h:g}" for h in highs]],
                            [[f"{lo:g}", *[smallest(cell[(lo, hi)]) for hi in highs]] for lo in lows]))
    held = [r for r in s["sweep"] if r["claim_holds"]]
    res.tables.append(Table(f"Ratios reachable / Haar / pointing where the claim holds, {step_deg:g} deg",
                            ["stroke (m)", *VOLUME], [[f"[{r['stroke_min']:g}, {r['stroke_max']:g}]",
                                                      *[r["ratio"][k] for k in VOLUME]] for r in held], ".3f"))
    b0 = cell[(0.16866, 0.33)]["baseline"] if (0.16866, 0.33) in cell else None
    b1 = cell[(0.16866, 0.33732)]["baseline"] if (0.16866, 0.33732) in cell else None
    if b0 and b1:
        res.values["paper-initial reachable fraction at [0.16866, 0.33] / [0.16866, 0.33732]"] = (
            f"{b0['reachable_fraction']:.4f} / {b1['reachable_fraction']:.4f}")
    if not quick:
        designs = paper_designs()
        rows = []
        for lo, hi in CHECK_CELLS:
            vb = volumes(adapt_tubes(designs["paper-initial"], (lo, hi)), math.radians(1.0))
            vc = volumes(adapt_tubes(designs["paper-optimized"], (lo, hi)), math.radians(1.0))
            rows.append([f"[{lo:g}, {hi:g}]", *[vc[k] / vb[k] for k in VOLUME], vb["reachable_fraction"],
                         vb["feasible_fraction"]])
        res.tables.append(Table("1 deg checks: ratios and paper-initial's reachable / feasible fraction",
                                ["stroke (m)", *VOLUME, "initial reachable", "initial feasible"], rows, ".4g"))
        rows = []
        init = adapt_tubes(designs["paper-initial"], (0.19, 0.33))
        opt = adapt_tubes(designs["paper-optimized"], (0.19, 0.33))
        for sd in (3.0, 2.0, 1.0):
            vb, vc = volumes(init, math.radians(sd)), volumes(opt, math.radians(sd))
            rows.append([sd, vb["reachable_fraction"], vb["feasible_fraction"],
                         min(vc[k] / vb[k] for k in VOLUME)])
        res.tables.append(Table("Grid-step check, stroke [0.19, 0.33] m",
                                ["step (deg)", "initial reachable", "initial feasible", "smallest volume ratio"],
                                rows, ".4g"))
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies stroke_sensitivity [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
