"""Workspace of the presets: every metric of ``paper-initial`` and ``paper-optimized`` (§5, Fig. 4).

:func:`parawrist.workspace.compare_designs` on :func:`parawrist.workspace.paper_designs` with the
default limits (stroke [0.170, 0.330] m, beta = 90 deg), 1 deg grid.  Quoted in docs/workspace.md
("Measured comparison of the presets") and docs/optimize.md (D ranges).  Full: 1 deg, about 20 s
(two 23.5-million-node maps); ``--quick``: 4 deg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from parawrist.workspace import compare_designs, paper_designs

from . import Result, Table, study_main

#: (metric key, label, scale): the rows of the docs' table; angles reported in degrees.
ROWS = (
    ("reachable_fraction", "reachable fraction of the box", 1.0),
    ("feasible_fraction", "feasible fraction (any component)", 1.0),
    ("haar_fraction", "Haar fraction of SO(3)", 1.0),
    ("haar_volume", "Haar volume (rad^3)", 1.0),
    ("pointing_coverage", "pointing coverage (sr)", 1.0),
    ("pointing_fraction", "pointing coverage / 4 pi", 1.0),
    ("D_roll", "D_roll (deg)", 180 / math.pi),
    ("D_roll_refined", "D_roll refined (deg)", 180 / math.pi),
    ("D_pitch", "D_pitch (deg)", 180 / math.pi),
    ("D_pitch_refined", "D_pitch refined (deg)", 180 / math.pi),
    ("D_yaw", "D_yaw (deg)", 180 / math.pi),
    ("D_yaw_refined", "D_yaw refined (deg)", 180 / math.pi),
    ("roll_min", "roll min (deg)", 180 / math.pi), ("roll_max", "roll max (deg)", 180 / math.pi),
    ("pitch_min", "pitch min (deg)", 180 / math.pi), ("pitch_max", "pitch max (deg)", 180 / math.pi),
    ("yaw_min", "yaw min (deg)", 180 / math.pi), ("yaw_max", "yaw max (deg)", 180 / math.pi),
    ("dexterity_mean", "dexterity mean", 1.0),
    ("dexterity_mean_haar", "dexterity mean (Haar-weighted)", 1.0),
    ("dexterity_p10", "dexterity 10th percentile", 1.0),
    ("dexterity_min", "dexterity worst", 1.0),
    ("singular_distance_home", "singularity distance, home (deg)", 180 / math.pi),
    ("singular_distance_mean", "singularity distance, mean (deg)", 180 / math.pi),
    ("singular_clear_fraction", "share farther than 5 deg from a singularity", 1.0),
)


def run(quick: bool = False) -> Result:
    """One row per metric: both presets and the ratio optimized / initial."""
    step_deg = 4.0 if quick else 1.0
    cmp = compare_designs(paper_designs(), math.radians(step_deg))
    mi, mo = cmp["metrics"]["paper-initial"], cmp["metrics"]["paper-optimized"]

    def scaled(m, key, s):
        return None if m.get(key) is None else float(m[key]) * s

    rows = []
    for key, label, s in ROWS:
        a, b = scaled(mi, key, s), scaled(mo, key, s)
        ratio = b / a if a not in (None, 0.0) and b is not None and not key.endswith(("_min", "_max")) else None
        rows.append([label, a, b, ratio])
    res = Result(f"Workspace of the presets ({step_deg:g} deg grid, default limits)")
    res.tables.append(Table("Every metric (angles in deg)", ["metric", "paper-initial", "paper-optimized",
                                                             "optimized / initial"], rows, ".4g"))
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies workspace_presets [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
