"""NSGA-II over (h, r_b, r_p, delta): the front's best design by Eq. 3 and its coverage.

:func:`parawrist.optimize.nsga2` with its defaults (seed 0, 24 designs x 25 generations, 8 deg
maps), and the coverage of paper-optimized on the same 8 deg map.  Quoted in docs/optimize.md
("Beyond the paper").  Full: about 20-40 s; ``--quick``: 8 designs x 3 generations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

import parawrist as pw
from parawrist.optimize import nsga2

from . import Result, Table, study_main


def run(quick: bool = False) -> Result:
    """The front's best member by Eq. 3 and by coverage; paper-optimized's coverage for scale."""
    r = nsga2(seed=0, pop_size=8, generations=3) if quick else nsga2(seed=0)
    res = Result(f"NSGA-II front (seed 0, {r.pop_size} designs x {r.generations} generations, "
                 f"{math.degrees(r.grid_step):g} deg maps)")
    rows = []
    if r.x.shape[0]:
        for label, i in (("best Eq. 3", int(np.argmax(r.eq3_fitness))), ("best coverage", int(np.argmax(r.coverage)))):
            rows.append([label, float(r.eq3_fitness[i]), math.degrees(r.x[i, 3]), float(r.coverage[i]),
                         float(r.dexterity[i]), f"{r.x[i, 0]:.4f}, {r.x[i, 1]:.4f}, {r.x[i, 2]:.4f}"])
    res.tables.append(Table("Members of the front", ["member", "Eq. 3", "delta (deg)", "coverage (sr)", "dexterity",
                                                     "h, r_b, r_p (m)"], rows, ".4g"))
    ref = pw.workspace_map(pw.Design.preset("paper-optimized"), r.grid_step)
    res.values["front size"] = int(r.x.shape[0])
    res.values["paper-optimized coverage on the same grid (sr)"] = ref.pointing_coverage
    res.values["NSGA-II wall time (s)"] = float(r.elapsed)
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies nsga2_front [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
