"""Trajectory CSVs of the sentry study (SI units, one row per control period)."""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt

from .._io import atomic_write_text
from ..sentry.scenario import ScenarioRun

__all__ = ["TRAJECTORY_COLUMNS", "TRAJECTORY_UNITS", "CSV_FORMAT", "CSV_EXACT_FORMAT", "CSV_DEFAULT_RATE",
           "trajectory_table", "write_trajectory_csv", "column_formats"]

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
    "anticipating": "1/0",
}
TRAJECTORY_COLUMNS = tuple(TRAJECTORY_UNITS)
#: Rows per second of the sentry command's trajectory CSVs by default, Hz: a tenth of the 1 kHz control
#: rate keeps every transient a plot can show (the slew takes ~0.5 s, turns ~1 s) at a tenth of the size
#: (about 1.3 MB instead of 13 MB per controller on Tab. 2); ``--full-rate`` writes every control period.
CSV_DEFAULT_RATE = 100.0

#: Number format of the CSVs (9 significant digits: below 1e-9 relative, under the integrator's error).
CSV_FORMAT = "%.9g"
#: The format of the time column where 9 digits would not keep its rows apart (:func:`column_formats`):
#: 17 significant digits, which give back every float64 exactly (issue 17: a track of epoch times,
#: t ~ 1.7e9 s, kept 3 distinct ``t`` in 1,601 rows with 9 digits).
CSV_EXACT_FORMAT = "%.17g"
#: How close to its value a time must read back, as a fraction of the smallest step between rows (issue 17):
#: 1 %.  With 9 digits a 1 ms step is resolved to 5e-8 s at t ~ 55 s (Tab. 2) and 5e-6 s at t ~ 1 h, but not
#: at all at t ~ 1.7e9 s (epoch times), which then take :data:`CSV_EXACT_FORMAT`.  The other columns need no
#: such rule: angles (rad, within the reach), legs (m), forces (N), rates, the pointing error and the target's
#: position in the mount's ground frame are all resolved by 9 digits to 1e-9 of their size, far below the
#: simulation's error (a position's relative error is the same angle error at any range).
TIME_RESOLUTION = 0.01


def trajectory_table(run: ScenarioRun) -> npt.NDArray[np.float64]:
    """The run as an ``(n, 21)`` array in the order of :data:`TRAJECTORY_COLUMNS` (SI units).

    ``tau_i`` is the commanded leg force ``run.command`` (N), held from this row's instant to the
    next; ``leg_i`` the leg lengths (m); ``ref_*`` the aim reference (rad); ``target_x``,
    ``target_y`` the true ground position of the intruder (m, X forward, Y left);
    ``target_reachable`` 1 where the true target is within the wrist's reach at that instant (some
    feasible orientation, any roll, points at it; ``AimReference.reachable``), else 0; ``anticipating``
    1 where the aim waits at the point where the target's predicted path re-enters the reach instead of
    following the boundary (``AimReference.anticipating``; left out of the boundary-distance measures).
    """
    ref = run.reference
    return np.column_stack([run.t, run.q, run.qd, run.command, run.legs, ref.q, ref.target_xy, run.pointing_error,
                            ref.reachable[:run.t.size].astype(np.float64),
                            ref.anticipating[:run.t.size].astype(np.float64)])


def column_formats(table: npt.NDArray[np.float64]) -> list[str]:
    """The number format of each column of a trajectory table (n, 21): :data:`CSV_FORMAT` (9 significant
    digits), but :data:`CSV_EXACT_FORMAT` (17, exact) for ``t`` when 9 digits would put a time further than
    :data:`TIME_RESOLUTION` of the smallest step from its value (times far from 0, such as epoch times)."""
    fmts = [CSV_FORMAT] * table.shape[1]
    t = table[:, 0]
    if t.size > 1:
        back = np.array([float(CSV_FORMAT % v) for v in t.tolist()])
        if not np.max(np.abs(back - t)) <= TIME_RESOLUTION * float(np.min(np.diff(t))):
            fmts[0] = CSV_EXACT_FORMAT
    return fmts


def write_trajectory_csv(run: ScenarioRun, path: str | os.PathLike, *, every: int = 1) -> str:
    """Write :func:`trajectory_table` as CSV (header ``t,roll,...``, ``%.9g``) atomically; return the path.

    ``every`` keeps one row in ``every`` (1: every control period; the sentry command writes
    :data:`CSV_DEFAULT_RATE` Hz unless asked for the full rate), always starting at the first row.
    The times are written with 17 digits where 9 would not resolve their step (:func:`column_formats`: e.g.
    epoch times), so that every time reads back as it is, distinct from the others.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every: expected an integer >= 1, got {every!r}")
    table = trajectory_table(run)[::every]
    row = ",".join(column_formats(table))
    body = "\n".join(row % tuple(r) for r in table.tolist())
    text = ",".join(TRAJECTORY_COLUMNS) + "\n" + (body + "\n" if body else "")
    return atomic_write_text(path, text)
