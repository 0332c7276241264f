"""Compiled whole-horizon loops of the simulator (internal)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..dynamics._kernels import rk4_zoh

_JIT = dict(cache=True, nogil=True)


@nb.njit(**_JIT)
def leg_lengths(q, a, b, p, out):
    """Leg lengths at Euler angles ``q`` (3,) into ``out`` (3,)."""
    cr, sr = math.cos(q[0]), math.sin(q[0])
    cp, sp = math.cos(q[1]), math.sin(q[1])
    cy, sy = math.cos(q[2]), math.sin(q[2])
    r00, r10, r20 = cy * cp, sy * cp, -sp
    r01, r11, r21 = cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr
    for i in range(3):
        lx = p[0] + r00 * b[i, 0] + r01 * b[i, 1] - a[i, 0]
        ly = p[1] + r10 * b[i, 0] + r11 * b[i, 1] - a[i, 1]
        lz = p[2] + r20 * b[i, 0] + r21 * b[i, 1] - a[i, 2]
        out[i] = math.sqrt(lx * lx + ly * ly + lz * lz)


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
    leg_lengths(qc, a, b, p, dl)
    for i in range(3):
        legs[0, i] = dl[i]
    for k in range(cmd.shape[0]):
        rk4_zoh(qc, vc, cmd[k], dt, n_sub, a, b, p, mp, fmax, vmax, limit, tm)
        for i in range(3):
            if not (math.isfinite(qc[i]) and math.isfinite(vc[i])):
                return 1, k
        leg_lengths(qc, a, b, p, dl)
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
