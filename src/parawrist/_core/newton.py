"""Inverse kinematics and the damped Newton solver on SO(3) behind every forward kinematics (internal).

Hand-written because the per-pose work is a few dozen flops on 3x3 matrices: NumPy's per-call
and temporary-array overhead dominates at that size, and no library offers a batched Newton
solver on SO(3).  Kernels take flat ``(N, 3)`` arrays, a geometry pack ``geom`` and a Newton
options pack ``opt`` (:mod:`.layout`); the public functions reshape and validate.
"""

from __future__ import annotations

import math

import numpy as np

from ..tolerances import MAX_GUESS
from .jit import njit
from .layout import MAX_ITER, MAX_STEP, MU0, SING_TOL, TOL, geometry
from .legs import leg_jacobian, leg_lengths
from .so3 import cayley_left, euler_to_matrix, matrix_to_euler, solve3

#: Rows of the Newton work buffer ``(NEWTON_WORK_ROWS, 3)``: vectors r, g, dphi, rn, then the
#: 3x3 blocks J, A, Rn, Jn (see :func:`newton_so3`).
NEWTON_WORK_ROWS = 16


@njit
def ik_batch(q, geom, out):
    """Leg lengths (Eq. 2) of ``q`` (N, 3) into ``out`` (N, 3)."""
    a, b, p = geometry(geom)
    for k in range(q.shape[0]):
        leg_lengths(q[k, 0], q[k, 1], q[k, 2], a, b, p, out[k])


@njit
def _residual_and_jacobian(R, a, b, p, target, r, J):
    """Residual ``r_i = d_i(R) - target_i`` and Jacobian rows ``(R b_i) x s_i``."""
    leg_jacobian(R, a, b, p, J, r)
    for i in range(3):
        r[i] -= target[i]


@njit
def newton_so3(R, target, geom, opt, W):
    """Damped Newton on SO(3) for ``d(R) = target``; updates ``R`` in place.

    Plain Newton steps (``J dphi = -r``) while ``|det J| / rp^3 > opt[SING_TOL]``; near a
    singularity, or when a step does not reduce the residual, Levenberg-Marquardt steps
    ``(J^T J + mu I) dphi = -J^T r`` with ``mu`` growing x10 on rejection and shrinking /10 on
    success.  Steps are capped at ``opt[MAX_STEP]`` rad.  ``W`` is a ``(NEWTON_WORK_ROWS, 3)``
    work buffer (one per thread, reused across solves).

    Returns ``(converged, iterations, max-norm residual)``.
    """
    a, b, p = geometry(geom)
    tol, max_iter, max_step = opt[TOL], int(opt[MAX_ITER]), opt[MAX_STEP]
    sing_tol, mu0 = opt[SING_TOL], opt[MU0]
    r, g, dphi, rn = W[0], W[1], W[2], W[3]
    J, A, Rn, Jn = W[4:7], W[7:10], W[10:13], W[13:16]
    rp2 = 0.0
    for i in range(3):
        rp2 = max(rp2, b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2])
    rp3 = rp2 ** 1.5
    mu_base = mu0 * rp2
    mu = 0.0
    it = 0
    _residual_and_jacobian(R, a, b, p, target, r, J)
    res = max(abs(r[0]), abs(r[1]), abs(r[2]))
    res2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    while res > tol and it < max_iter:
        it += 1
        det = 0.0
        if mu == 0.0:
            g[0] = -r[0]
            g[1] = -r[1]
            g[2] = -r[2]
            det = solve3(J, g, dphi)
            if abs(det) < sing_tol * rp3:
                mu = mu_base
        if mu > 0.0:
            for i in range(3):
                g[i] = -(J[0, i] * r[0] + J[1, i] * r[1] + J[2, i] * r[2])
                for j in range(3):
                    A[i, j] = J[0, i] * J[0, j] + J[1, i] * J[1, j] + J[2, i] * J[2, j]
                A[i, i] += mu
            det = solve3(A, g, dphi)
            if det == 0.0:
                mu *= 10.0
                continue
        nrm = math.sqrt(dphi[0] * dphi[0] + dphi[1] * dphi[1] + dphi[2] * dphi[2])
        if nrm > max_step:
            sc = max_step / nrm
            dphi[0] *= sc
            dphi[1] *= sc
            dphi[2] *= sc
        cayley_left(dphi[0], dphi[1], dphi[2], R, Rn)
        _residual_and_jacobian(Rn, a, b, p, target, rn, Jn)
        new_res = max(abs(rn[0]), abs(rn[1]), abs(rn[2]))
        new_res2 = rn[0] * rn[0] + rn[1] * rn[1] + rn[2] * rn[2]
        if new_res2 < res2 or new_res <= tol:
            for i in range(3):
                r[i] = rn[i]
                for j in range(3):
                    R[i, j] = Rn[i, j]
                    J[i, j] = Jn[i, j]
            res, res2 = new_res, new_res2
            if mu > 0.0:
                mu *= 0.1
                if mu < 1e-3 * mu_base:
                    mu = 0.0
        elif mu == 0.0:
            mu = mu_base
        else:
            mu *= 10.0
    return res <= tol, it, res


@njit
def fk_batch(legs, guess, geom, opt, q_out, conv, iters, resid):
    """Local forward kinematics for every row of ``legs`` (N, 3) from ``guess`` (N, 3)."""
    W = np.empty((NEWTON_WORK_ROWS, 3))
    R = np.empty((3, 3))
    qk = np.empty(3)
    for k in range(legs.shape[0]):
        euler_to_matrix(guess[k, 0], guess[k, 1], guess[k, 2], R)
        ok, it, res = newton_so3(R, legs[k], geom, opt, W)
        matrix_to_euler(R, guess[k, 0], guess[k, 2], qk)
        q_out[k, 0] = qk[0]
        q_out[k, 1] = qk[1]
        q_out[k, 2] = qk[2]
        conv[k] = ok
        iters[k] = it
        resid[k] = res


@njit
def polish_batch(Rs, legs, geom, opt, conv, resid):
    """Newton-polish the rotation matrices ``Rs`` (N, 3, 3) in place against ``legs`` (N, 3)."""
    W = np.empty((NEWTON_WORK_ROWS, 3))
    for k in range(Rs.shape[0]):
        ok, it, res = newton_so3(Rs[k], legs[k], geom, opt, W)
        conv[k] = ok
        resid[k] = res


@njit
def fk_track(legs, q0, q1, geom, opt, q_out, conv, iters, resid):
    """Sequential local FK along a leg-length time series ``legs`` (n, 3).

    The guess of step k is the linear extrapolation ``2 q_{k-1} - q_{k-2}`` of the two
    previous solutions (``q0``, ``q1`` seed it), which carries the solve across a singular
    surface where the two assembly modes meet: the leg lengths alone cannot tell the
    branches apart there, the motion can.
    """
    W = np.empty((NEWTON_WORK_ROWS, 3))
    R = np.empty((3, 3))
    qk = np.empty(3)
    pm2 = q0.copy()
    pm1 = q1.copy()
    for k in range(legs.shape[0]):
        g0 = 2.0 * pm1[0] - pm2[0]
        g1 = 2.0 * pm1[1] - pm2[1]
        g2 = 2.0 * pm1[2] - pm2[2]
        euler_to_matrix(g0, g1, g2, R)
        ok, it, res = newton_so3(R, legs[k], geom, opt, W)
        matrix_to_euler(R, g0, g2, qk)
        for j in range(3):
            q_out[k, j] = qk[j]
            pm2[j] = pm1[j]
            pm1[j] = qk[j]
        conv[k] = ok
        iters[k] = it
        resid[k] = res


@njit
def fk_one_checked(legs, guess, geom, opt, q):
    """One local solve on (3,) arrays (the low-overhead path of ``fk``), validating its own input.

    Writes the angles into ``q`` (3,) and returns ``(status, iterations, residual)``: status 0
    converged, 1 not converged, -1 input for the checked path (a guess beyond ``MAX_GUESS``
    or non-finite, non-positive or non-finite legs; nothing written).
    """
    for i in range(3):
        if not (legs[i] > 0.0 and legs[i] < np.inf and abs(guess[i]) <= MAX_GUESS):
            return -1, 0, 0.0
    W = np.empty((NEWTON_WORK_ROWS, 3))
    R = np.empty((3, 3))
    euler_to_matrix(guess[0], guess[1], guess[2], R)
    ok, it, res = newton_so3(R, legs, geom, opt, W)
    matrix_to_euler(R, guess[0], guess[2], q)
    return 0 if ok else 1, it, res
