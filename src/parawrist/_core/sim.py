"""The sampled trajectory record and the open-loop whole-horizon simulation (internal).

:class:`Trace` holds the samples every time-response kernel fills (the convention of
:class:`parawrist.sim.TimeResponse`): states at the ``n + 1`` control instants ``t_0 .. t_n``,
the inputs of the ``n`` control periods in between.  Kernels return ``(status, m)``, ``m`` the
number of completed periods; on a failure the samples after state ``m`` are not written.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..tolerances import STROKE_TOL
from .dynamics import TAU_MEAN_, new_dyn_work, rk4_step
from .jit import njit
from .legs import leg_lengths

#: Kernel status: the whole horizon was simulated.
OK = 0
#: Kernel status: the state became non-finite during period ``m``.
DIVERGED = 1
#: Kernel status: a leg of state ``m`` is outside the stroke.
LEFT_STROKE = 2


class Trace(NamedTuple):
    """Samples of one run (SI): ``q``, ``qd`` (n + 1, 3) rad, rad/s and ``legs`` (n + 1, 3) m at the
    control instants; ``command``, ``tau`` (n, 3) N (held command, mean applied force) and
    ``saturated`` (n,) bool per period."""

    q: np.ndarray
    qd: np.ndarray
    legs: np.ndarray
    command: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray


def new_trace(n: int) -> Trace:
    """A zeroed :class:`Trace` for ``n`` control periods."""
    return Trace(np.zeros((n + 1, 3)), np.zeros((n + 1, 3)), np.zeros((n + 1, 3)), np.zeros((n, 3)),
                 np.zeros((n, 3)), np.zeros(n, dtype=np.bool_))


@njit
def record_state(plant, q, qd, k, check, out):
    """Store state ``k`` (q, qd and its leg lengths) in ``out``; False if ``check`` and a leg is
    outside the stroke (by more than ``STROKE_TOL``)."""
    legs = out.legs[k]
    for i in range(3):
        out.q[k, i] = q[i]
        out.qd[k, i] = qd[i]
    leg_lengths(q[0], q[1], q[2], plant.geo.a, plant.geo.b, plant.geo.p, legs)
    if check:
        for i in range(3):
            if legs[i] < plant.dmin - STROKE_TOL or legs[i] > plant.dmax + STROKE_TOL:
                return False
    return True


@njit
def finite(q, qd):
    """True if every entry of the (3,) arrays ``q`` and ``qd`` is finite."""
    for i in range(3):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            return False
    return True


@njit
def run_series(plant, q0, qd0, dt, n_sub, check, out):
    """Simulate the command series ``out.command`` (n, 3), each held for ``n_sub`` RK4 steps of ``dt``.

    Fills ``out`` from the state ``(q0, qd0)`` and returns ``(status, m)`` (module docstring); with
    ``check`` a leg outside the stroke ends the run.
    """
    ws = new_dyn_work()
    qc = q0.copy()
    vc = qd0.copy()
    record_state(plant, qc, vc, 0, False, out)
    n = out.command.shape[0]
    for k in range(n):
        out.saturated[k] = rk4_step(plant, qc, vc, out.command[k], dt, n_sub, ws)
        if not finite(qc, vc):
            return DIVERGED, k
        for i in range(3):
            out.tau[k, i] = ws.vec[TAU_MEAN_, i]
        if not record_state(plant, qc, vc, k + 1, check, out):
            return LEFT_STROKE, k + 1
    return OK, n


@njit
def advance(plant, qc, vc, k, dt, n_sub, check, out):
    """Period ``k`` of a Python-driven run: hold ``out.command[k]`` over ``n_sub`` RK4 steps of ``dt``
    from ``(qc, vc)`` (updated in place), store the mean force and state ``k + 1``; returns the status."""
    ws = new_dyn_work()
    out.saturated[k] = rk4_step(plant, qc, vc, out.command[k], dt, n_sub, ws)
    if not finite(qc, vc):
        return DIVERGED
    for i in range(3):
        out.tau[k, i] = ws.vec[TAU_MEAN_, i]
    if not record_state(plant, qc, vc, k + 1, check, out):
        return LEFT_STROKE
    return OK
