"""Bandwidth scan: the search behind ``parawrist.sentry.scenario.DEFAULT_BANDWIDTH``.

For each controller family, :func:`parawrist.sentry.tuning.tune_bandwidth` tunes the controller
by pole placement at each bandwidth of 10-120 rad/s and runs the walking scenario; the RMS
pointing error after acquisition is reported, ``-`` where a limit was exceeded, the loop failed
or (for the families that acquire within 1 s at some bandwidth) acquisition took longer than 1 s.
Quoted in the comment above ``DEFAULT_BANDWIDTH`` and in docs/sentry.md.  Full: 5 families x 8
bandwidths, 20-40 s; ``--quick``: pid at 60 and 120 rad/s.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parawrist.sentry.scenario import DEFAULT_BANDWIDTH, Scenario
from parawrist.sentry.tuning import tune_bandwidth

from . import Result, Table, study_main

OMEGAS = (10.0, 20.0, 30.0, 40.0, 60.0, 80.0, 100.0, 120.0)
FAMILIES = ("kinematic", "pid", "fuzzy_pd", "fuzzy_smc", "computed_torque")


def run(quick: bool = False) -> Result:
    """One row per family: RMS (mrad) at each bandwidth, the chosen one, and DEFAULT_BANDWIDTH."""
    omegas = (60.0, 120.0) if quick else OMEGAS
    families = ("pid",) if quick else FAMILIES
    rows = []
    for name in families:
        scan = tune_bandwidth(name, omegas, Scenario())
        acq = [float(a) for a in scan.acquisition_s if np.isfinite(a)]
        rows.append([name, *[float(v) for v in scan.rms_mrad], f"{scan.best:g}", f"{DEFAULT_BANDWIDTH[name]:g}",
                     f"{min(acq):.3g} - {max(acq):.3g}" if acq else None])
    headers = ["family", *[f"{w:g}" for w in omegas], "best (rad/s)", "DEFAULT_BANDWIDTH",
               "acquisition, all bandwidths (s)"]
    res = Result("Bandwidth scan (walking scenario; RMS pointing error after acquisition, mrad)")
    res.tables.append(Table("RMS pointing error (mrad) at each bandwidth (rad/s); - = limit exceeded / failed / "
                            "acquired later than 1 s", headers, rows, ".2g"))
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies bandwidth_scan [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
