"""Compiled whole-horizon loops of the simulator (internal)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .._core.legs import leg_lengths as _legs
from ..dynamics._kernels import rk4_zoh

from .._core.jit import JIT as _JIT



@nb.njit(**_JIT)
def run_series(q0, qd0, cmd, dt, n_sub, a, b, p, mp, fmax, vmax, limit, dmin, dmax, check, q, qd, tau, legs):
    """Simulate the command series ``cmd`` (n, 3) held per period; fill q, qd, legs (n + 1, 3) and tau (n, 3).

    Returns ``(status, k)``: 0 ok, 1 diverged at period k, 2 left the stroke at period k.
    """
    qc = q0.copy()
    vc = qd0.copy()
    tm = np.empty(3)
    dl = np.empty(3)
    for i in range(3):
        q[0, i] = qc[i]
        qd[0, i] = vc[i]
    _legs(qc[0], qc[1], qc[2], a, b, p, dl)
    for i in range(3):
        legs[0, i] = dl[i]
    for k in range(cmd.shape[0]):
        rk4_zoh(qc, vc, cmd[k], dt, n_sub, a, b, p, mp, fmax, vmax, limit, tm)
        for i in range(3):
            if not (math.isfinite(qc[i]) and math.isfinite(vc[i])):
                return 1, k
        _legs(qc[0], qc[1], qc[2], a, b, p, dl)
        for i in range(3):
            q[k + 1, i] = qc[i]
            qd[k + 1, i] = vc[i]
            tau[k, i] = tm[i]
            legs[k + 1, i] = dl[i]
        if check:
            for i in range(3):
                if dl[i] < dmin - 1e-9 or dl[i] > dmax + 1e-9:
                    return 2, k
    return 0, cmd.shape[0]
