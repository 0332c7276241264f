"""The twist delta on paper-optimized: conditioning at home, singular set, coverage (8 deg grid).

:func:`parawrist.optimize.delta_study` over delta = -60 ... 60 deg, written up by
:func:`parawrist.optimize.delta_finding`.  Quoted in docs/optimize.md ("What delta does").
Full: 15 twists, a few seconds; ``--quick``: delta = 0, 10, 30 deg.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parawrist.optimize import delta_finding, delta_study

from . import Result, Table, study_main


def run(quick: bool = False) -> Result:
    """One row per twist; the finding's paragraph as a note."""
    deltas = np.radians([0.0, 10.0, 30.0]) if quick else None
    s = delta_finding(delta_study(deltas=deltas))
    rows = []
    for i, dd in enumerate(s["delta_deg"]):
        if s["home_inverse_condition"][i] is None:
            rows.append([dd, *[None] * 8])
            continue
        rows.append([dd, s["home_inverse_condition"][i], s["untwist_inverse_condition"][i],
                     s["near_singular_fraction"][i], s["haar_fraction"][i], s["pointing_coverage_sr"][i],
                     " / ".join(f"{v:.1f}" for v in s["D_deg"][i]), s["sentry_path_min_inverse_condition"][i],
                     s["sentry_path_feasible"][i]])
    res = Result(f"Twist delta on {s['design']} ({s['grid_step_deg']:g} deg grid)")
    res.tables.append(Table("Per twist", ["delta (deg)", "home inverse condition", "at (0, 0, -delta)",
                                          f"share < {s['near_singular']:g}", "Haar fraction", "coverage (sr)",
                                          "D roll / pitch / yaw (deg)", "path min inverse condition",
                                          "path feasible"], rows, ".3g"))
    res.notes.append(s["text"])
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies delta_twist [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
