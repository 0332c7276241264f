"""Trajectory CSVs of the sentry study (SI units, one row per control period)."""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt

from .._io import atomic_write_text
from ..sentry.scenario import ScenarioRun

__all__ = ["TRAJECTORY_COLUMNS", "TRAJECTORY_UNITS", "CSV_FORMAT", "CSV_DEFAULT_RATE", "trajectory_table", "write_trajectory_csv"]

#: Columns of a trajectory CSV, in order, and their SI units.
TRAJECTORY_UNITS = {
    "t": "s",
    "roll": "rad", "pitch": "rad", "yaw": "rad",
    "roll_rate": "rad/s", "pitch_rate": "rad/s", "yaw_rate": "rad/s",
    "tau_1": "N", "tau_2": "N", "tau_3": "N",
    "leg_1": "m", "leg_2": "m", "leg_3": "m",
    "ref_roll": "rad", "ref_pitch": "rad", "ref_yaw": "rad",
    "target_x": "m", "target_y": "m",
    "pointing_error": "rad",
    "target_reachable": "1/0",
}
TRAJECTORY_COLUMNS = tuple(TRAJECTORY_UNITS)
#: Rows per second of the sentry command's trajectory CSVs by default, Hz: a tenth of the 1 kHz control
#: rate keeps every transient a plot can show (the slew takes ~0.5 s, turns ~1 s) at a tenth of the size
#: (about 1.3 MB instead of 13 MB per controller on Tab. 2); ``--full-rate`` writes every control period.
CSV_DEFAULT_RATE = 100.0

#: Number format of the CSVs (9 significant digits: below 1e-9 relative, under the integrator's error).
CSV_FORMAT = "%.9g"


def trajectory_table(run: ScenarioRun) -> npt.NDArray[np.float64]:
    """The run as an ``(n, 20)`` array in the order of :data:`TRAJECTORY_COLUMNS` (SI units).

    ``tau_i`` is the commanded leg force ``run.command`` (N), held from this row's instant to the
    next; ``leg_i`` the leg lengths (m); ``ref_*`` the aim reference (rad); ``target_x``,
    ``target_y`` the true ground position of the intruder (m, X forward, Y left);
    ``target_reachable`` 1 where the true target is within the wrist's reach at that instant (some
    feasible orientation, any roll, points at it; ``AimReference.reachable``), else 0.
    """
    ref = run.reference
    return np.column_stack([run.t, run.q, run.qd, run.command, run.legs, ref.q, ref.target_xy, run.pointing_error,
                            ref.reachable[:run.t.size].astype(np.float64)])


def write_trajectory_csv(run: ScenarioRun, path: str | os.PathLike, *, every: int = 1) -> str:
    """Write :func:`trajectory_table` as CSV (header ``t,roll,...``, ``%.9g``) atomically; return the path.

    ``every`` keeps one row in ``every`` (1: every control period; the sentry command writes
    :data:`CSV_DEFAULT_RATE` Hz unless asked for the full rate), always starting at the first row.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every: expected an integer >= 1, got {every!r}")
    table = trajectory_table(run)[::every]
    row = ",".join([CSV_FORMAT] * table.shape[1])
    body = "\n".join(row % tuple(r) for r in table.tolist())
    text = ",".join(TRAJECTORY_COLUMNS) + "\n" + (body + "\n" if body else "")
    return atomic_write_text(path, text)
