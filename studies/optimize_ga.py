"""Eq. 3 and the paper's GA (§5.1): the presets' fitness and the GA's optimum over seeds.

``parawrist.optimize.fitness`` and ``angle_ranges`` of the presets under the default limits, and
:func:`parawrist.optimize.paper_ga` (population 3, 200 generations) for seeds 0-29: the best
design of seeds 0-2 and the spread of the 30 optima.  Quoted in docs/optimize.md.  Full: 30 GA
runs, about 20 s; ``--quick``: seeds 0-2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import parawrist as pw
from parawrist.optimize import paper_ga

from . import Result, Table, study_main


def run(quick: bool = False) -> Result:
    """Presets and GA seeds 0-2 as rows; the spread over seeds 0-29 as values."""
    rows = []
    for name in ("paper-initial", "paper-optimized"):
        d = pw.Design.preset(name)
        D = np.degrees(pw.angle_ranges(d)["D"])
        rows.append([name, f"{d.h:.4g}, {d.rb:.4g}, {d.rp:.4g}", " / ".join(f"{v:.1f}" for v in D),
                     float(pw.optimize.fitness(d))])
    seeds = range(3) if quick else range(30)
    runs = {s: paper_ga(seed=s) for s in seeds}
    for s in range(3):
        r = runs[s]
        rows.append([f"our GA, seed {s}", f"{r.x[0]:.4f}, {r.x[1]:.4f}, {r.x[2]:.4f}",
                     " / ".join(f"{v:.1f}" for v in np.degrees(r.D)), float(r.fitness)])
    res = Result("Eq. 3 under the default limits (stroke [0.170, 0.330] m, beta = 90 deg)")
    res.tables.append(Table("Presets and the GA's optimum", ["design", "h, r_b, r_p (m)",
                                                             "D roll / pitch / yaw (deg)", "Eq. 3"], rows, ".1f"))
    fit = np.array([runs[s].fitness for s in seeds])
    good = fit > 850.0
    res.values[f"seeds 0-{len(fit) - 1}: optima above 850"] = int(good.sum())
    res.values["range of those optima"] = f"{fit[good].min():.1f} - {fit[good].max():.1f}" if good.any() else "n/a"
    res.values["seeds below 850 (fitness)"] = ", ".join(f"{s} ({runs[s].fitness:.1f})" for s in seeds
                                                         if runs[s].fitness <= 850.0) or "none"
    res.values["r_p of the optima, median (cm)"] = float(100 * np.median([runs[s].x[2] for s in seeds]))
    res.values["r_b of the optima, median (cm)"] = float(100 * np.median([runs[s].x[1] for s in seeds]))
    res.values["pitch_min of seed 0 (deg)"] = float(math.degrees(runs[0].ranges[1, 0]))
    res.values["GA wall time, seed 0 (s)"] = float(runs[0].elapsed)
    res.values["GA evaluations, seed 0"] = int(runs[0].n_evals)
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies optimize_ga [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
