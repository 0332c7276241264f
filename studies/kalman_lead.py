"""Kalman lead: RMS aim error of the filtered target fixes against the prediction lead and accel_psd.

The noisy-fixes variant of the sentry scenario (0.2 m at 25 Hz, walking intruder) filters the
fixes with a constant-velocity Kalman filter (``parawrist.sentry.reference.kalman_track``) that
can predict ``lead`` s ahead.  The aim error here is offline (no plant): the angle, seen from P,
between the line of sight to the filtered (predicted) position and to the true target, RMS from
t = 1 s (after the first slew) over all control instants of all seeds (5 seeds, 0-4).
Quoted in docs/sentry.md ("How the reference is made").  Full: 30-50 s (25 filter runs); ``--quick``: seed 0,
leads 0 and 50 ms only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parawrist.sentry import line_of_sight
from parawrist.sentry.path import tab2_path
from parawrist.sentry.reference import kalman_track, noisy_fixes
from parawrist.sentry.scenario import Scenario

from . import Result, Table, study_main

LEADS_S = (0.0, 0.01, 0.02, 0.05)
ACCEL_PSDS = (0.02, 0.05, 0.1, 0.2, 0.5)


def aim_error_rms(lead: float, accel_psd: float, seeds: Sequence[int], *, t_from: float = 1.0) -> float:
    """Pooled RMS aim error (mrad) over ``seeds`` of the noisy-fixes scenario, from ``t_from`` s on."""
    sc = Scenario(noise=0.2, fix_rate=25.0)
    path = tab2_path(sc.speed)
    t = np.arange(int(np.floor(path.duration / sc.control_dt)) + 1) * sc.control_dt
    true_xy = path.position(t)
    los = line_of_sight(true_xy[:, 0], true_xy[:, 1], mount_height=sc.mount_height, target_height=sc.target_height)
    los = los / np.linalg.norm(los, axis=1, keepdims=True)
    keep = t >= t_from
    sq = []
    for seed in seeds:
        ft, fxy = noisy_fixes(path, rate=sc.fix_rate, sigma=sc.noise, seed=seed)
        xy = kalman_track(ft, fxy, t, sigma=sc.noise, accel_psd=accel_psd, lead=lead).position
        aim = line_of_sight(xy[:, 0], xy[:, 1], mount_height=sc.mount_height, target_height=sc.target_height)
        aim = aim / np.linalg.norm(aim, axis=1, keepdims=True)
        e = np.arccos(np.clip(np.sum(aim * los, axis=1), -1.0, 1.0))
        sq.append(e[keep] ** 2)
    return float(1e3 * np.sqrt(np.mean(np.concatenate(sq))))


def run(quick: bool = False) -> Result:
    """The lead table (accel_psd 0.1) and, in full mode, the accel_psd scan (lead 0)."""
    seeds = range(1) if quick else range(5)
    res = Result("Kalman lead (noisy fixes, 0.2 m at 25 Hz; offline aim error)")
    leads = (0.0, 0.05) if quick else LEADS_S
    rows = [[1e3 * lead, aim_error_rms(lead, 0.1, seeds)] for lead in leads]
    which = "seed 0" if len(seeds) == 1 else f"seeds 0-{len(seeds) - 1}"
    res.tables.append(Table(f"RMS aim error from t = 1 s, accel_psd 0.1 m^2/s^3, {which}",
                            ["lead (ms)", "RMS aim error (mrad)"], rows, ".3g"))
    if not quick:
        rows = [[q, aim_error_rms(0.0, q, seeds)] for q in ACCEL_PSDS]
        res.tables.append(Table("RMS aim error from t = 1 s, lead 0, against the white-acceleration density",
                                ["accel_psd (m^2/s^3)", "RMS aim error (mrad)"], rows, ".3g"))
    return res


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: ``python -m studies kalman_lead [--quick] [--json]``."""
    return study_main(run, __doc__, argv)
