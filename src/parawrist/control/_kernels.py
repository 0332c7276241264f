"""Compiled sampled-data controllers and the closed loop (numba, internal).

One control step of every controller kind, and the whole closed-loop run
(controller + plant, physics sub-steps under a zero-order hold) in one call, so
a 55 s scenario at 1 kHz costs no Python per step.  The controllers are
documented in :mod:`parawrist.control.controllers`.

Controller kinds and their packed parameters ``prm``:

====  ================  ==========================================================
kind  name              prm
====  ================  ==========================================================
0     kinematic         [kp, kd, ki, i_limit] (per leg, N/m, N s/m, N/(m s), m s)
1     pid               [kp(3), kd(3), ki(3), i_limit(3)]
2     fuzzy_pd          [e_scale(3), de_scale(3), out_gain(3)] + FIS2 packed in ``fis``
3     fuzzy_smc         [lam(3), v_scale(3), out_gain(3)] + FIS1 packed in ``fis``
4     computed_torque   [kp(3), kd(3), ki(3), i_limit(3)] + the controller's own mass model ``mp_model``
====  ================  ==========================================================

Controller state ``st`` (6,): the integrator (3) and a saturation flag.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..dynamics._kernels import (
    euler_rate,
    euler_rate_dot_times,
    omega_dynamics,
    rk4_zoh,
)
from .._core.legs import leg_jacobian, leg_lengths
from .._core.so3 import euler_to_matrix, solve3
from .fuzzy import fis_eval1, fis_eval2

from .._core.jit import JIT as _JIT

KINEMATIC, PID, FUZZY_PD, FUZZY_SMC, COMPUTED_TORQUE = 0, 1, 2, 3, 4
#: Fraction of the speed limit above which the speed guard acts.
GUARD = 0.7
#: Fraction of the speed limit at which the guard brakes with the full force.
BRAKE_FULL = 1.0
#: Length of the fuzzy engine's scratch array.
FIS_WORK = 64
#: Rows of the controller's (rows, 3) scratch array.
SCRATCH = 55


@nb.njit(**_JIT)
def _jq_and_legs(q, qd, a, b, p, Jq, d, dd, RE):
    """Euler-rate Jacobian J_q = J E at q, leg lengths and speeds (``RE``: (9, 3) scratch)."""
    R, E, J = RE[0:3], RE[3:6], RE[6:9]
    euler_to_matrix(q[0], q[1], q[2], R)
    euler_rate(q, E)
    leg_jacobian(R, a, b, p, J, d)
    for i in range(3):
        for k in range(3):
            Jq[i, k] = J[i, 0] * E[0, k] + J[i, 1] * E[1, k] + J[i, 2] * E[2, k]
    for i in range(3):
        dd[i] = Jq[i, 0] * qd[0] + Jq[i, 1] * qd[1] + Jq[i, 2] * qd[2]


@nb.njit(**_JIT)
def map_to_legs(Jq, u, damping, tau):
    """Leg forces for the generalised force ``u`` (N m): ``J_q^T tau = u`` by damped least squares.

    ``tau = J_q (J_q^T J_q + damping^2 I)^-1 u``: the exact ``J_q^-T u`` away from
    singularities, bounded near them (``damping`` in m/rad).
    """
    A = np.empty((3, 3))
    y = np.empty(3)
    for i in range(3):
        for j in range(3):
            A[i, j] = Jq[0, i] * Jq[0, j] + Jq[1, i] * Jq[1, j] + Jq[2, i] * Jq[2, j]
        A[i, i] += damping * damping
    solve3(A, u, y)  # A = J_q^T J_q + damping^2 I is positive definite
    for i in range(3):
        tau[i] = Jq[i, 0] * y[0] + Jq[i, 1] * y[1] + Jq[i, 2] * y[2]


@nb.njit(**_JIT)
def _saturate(tau, fmax):
    """Scale ``tau`` down uniformly (keeping its direction) to |tau_i| <= fmax; return True if it was."""
    m = max(abs(tau[0]), abs(tau[1]), abs(tau[2]))
    if m > fmax:
        s = fmax / m
        for i in range(3):
            tau[i] = min(max(tau[i] * s, -fmax), fmax)  # the clip removes the last-ulp overshoot
        return True
    return False


@nb.njit(**_JIT)
def _speed_guard(tau, dd, fmax, vmax):
    """Respect the leg-speed limit (applied after the saturation).

    When a leg moves faster than ``GUARD * vmax`` the whole command is scaled down
    (every leg's force drives the others through the platform), tapering to zero at
    ``BRAKE_FULL * vmax``, and that leg brakes, with the full ``fmax`` from
    ``BRAKE_FULL * vmax`` on.  Returns True if it changed the command.
    """
    vg = GUARD * vmax
    top = max(abs(dd[0]), abs(dd[1]), abs(dd[2]))
    if top <= vg:
        return False
    scale = max(0.0, (BRAKE_FULL * vmax - top) / (BRAKE_FULL * vmax - vg))
    for i in range(3):
        tau[i] *= scale
        s = abs(dd[i])
        if s > vg:
            brake = fmax * min(1.0, (s - vg) / ((BRAKE_FULL - GUARD) * vmax))
            tau[i] -= brake if dd[i] > 0.0 else -brake
            tau[i] = min(max(tau[i], -fmax), fmax)
    return True


@nb.njit(**_JIT)
def controller_step(kind, prm, fis, mp_model, a, b, p, st, q, qd, qr, qdr, qddr, dt, damping, fmax, vmax, tau, W,
                    work):
    """One sampled control step: leg forces ``tau`` (N) from the measured state and the reference.

    ``st`` (integrator, saturation flag) is updated in place.  Anti-windup: the
    integrator holds while the previous command was saturated (conditional
    integration) and is clamped to ``i_limit``.  Every command passes the leg-speed guard
    (:func:`_speed_guard`) and the force saturation.  ``W`` (SCRATCH, 3) and ``work``
    (FIS_WORK,) are scratch arrays (no allocation in the loop).
    """
    e, ed, u, d, dd, dr, ddr, w, h, dl, ddl, v, ev = (W[0], W[1], W[2], W[3], W[4], W[5], W[6], W[7], W[8], W[9],
                                                     W[10], W[11], W[12])
    Jq, Jr, R, E, M, J, S = W[13:16], W[16:19], W[19:22], W[22:25], W[25:28], W[28:31], W[31:46]
    for i in range(3):
        e[i] = qr[i] - q[i]
        ed[i] = qdr[i] - qd[i]
    saturated_before = st[3] > 0.5
    _jq_and_legs(q, qd, a, b, p, Jq, d, dd, W[46:55])
    if kind == KINEMATIC:
        _jq_and_legs(qr, qdr, a, b, p, Jr, dr, ddr, W[46:55])
        kp, kd, ki, il = prm[0], prm[1], prm[2], prm[3]
        for i in range(3):
            el = dr[i] - d[i]
            if not saturated_before:
                st[i] = min(max(st[i] + el * dt, -il), il)
            tau[i] = kp * el + kd * (ddr[i] - dd[i]) + ki * st[i]
    else:
        if kind == PID:
            for i in range(3):
                if not saturated_before:
                    st[i] = min(max(st[i] + e[i] * dt, -prm[9 + i]), prm[9 + i])
                u[i] = prm[i] * e[i] + prm[3 + i] * ed[i] + prm[6 + i] * st[i]
        elif kind == FUZZY_PD:
            for i in range(3):
                x1 = min(max(e[i] / prm[i], -1.0), 1.0)
                x2 = min(max(ed[i] / prm[3 + i], -1.0), 1.0)
                u[i] = prm[6 + i] * fis_eval2(fis, x1, x2, work)
        elif kind == FUZZY_SMC:
            for i in range(3):
                v = ed[i] + prm[i] * e[i]
                u[i] = prm[6 + i] * fis_eval1(fis, min(max(v / prm[3 + i], -1.0), 1.0), work)
        else:  # COMPUTED_TORQUE with the controller's own model
            euler_to_matrix(q[0], q[1], q[2], R)
            euler_rate(q, E)
            for i in range(3):
                w[i] = E[i, 0] * qd[0] + E[i, 1] * qd[1] + E[i, 2] * qd[2]
            omega_dynamics(R, w, a, b, p, mp_model, M, h, J, dl, ddl, S)
            for i in range(3):
                if not saturated_before:
                    st[i] = min(max(st[i] + e[i] * dt, -prm[9 + i]), prm[9 + i])
                v[i] = qddr[i] + prm[3 + i] * ed[i] + prm[i] * e[i] + prm[6 + i] * st[i]
            # u = E^T (M_w (E v + E_dot qd) + h_w)
            euler_rate_dot_times(q, qd, ev)
            for i in range(3):
                ev[i] += E[i, 0] * v[0] + E[i, 1] * v[1] + E[i, 2] * v[2]
            for i in range(3):
                dl[i] = M[i, 0] * ev[0] + M[i, 1] * ev[1] + M[i, 2] * ev[2] + h[i]
            for i in range(3):
                u[i] = E[0, i] * dl[0] + E[1, i] * dl[1] + E[2, i] * dl[2]
        map_to_legs(Jq, u, damping, tau)
    st[3] = 1.0 if _saturate(tau, fmax) else 0.0
    if _speed_guard(tau, dd, fmax, vmax):
        st[3] = 1.0


@nb.njit(**_JIT)
def run_loop(kind, prm, fis, mp_model, mp_plant, a, b, p, qr, qdr, qddr, q0, qd0, dt, n_sub, damping, fmax, vmax,
             dmin, dmax, q_out, qd_out, cmd_out, tau_out, legs_out, sat_out):
    """Closed loop over the reference (n, 3): fills q, qd, legs (n, 3) at the control instants and
    cmd, tau (n, 3) (command and mean applied force of each period), sat (n,) flags.

    Returns ``(status, k)``: 0 ok; 1 diverged at step k; 2 a leg left the stroke at step k.
    """
    n = qr.shape[0]
    st = np.zeros(6)
    qc = q0.copy()
    vc = qd0.copy()
    tau = np.empty(3)
    tm = np.empty(3)
    dl = np.empty(3)
    W = np.empty((SCRATCH, 3))
    work = np.empty(FIS_WORK)
    for k in range(n):
        for i in range(3):
            q_out[k, i] = qc[i]
            qd_out[k, i] = vc[i]
        leg_lengths(qc[0], qc[1], qc[2], a, b, p, dl)
        for i in range(3):
            legs_out[k, i] = dl[i]
            if dl[i] < dmin - 1e-9 or dl[i] > dmax + 1e-9:
                return 2, k
        controller_step(kind, prm, fis, mp_model, a, b, p, st, qc, vc, qr[k], qdr[k], qddr[k], dt, damping,
                        fmax, vmax, tau, W, work)
        sat_out[k] = st[3] > 0.5
        rk4_zoh(qc, vc, tau, dt / n_sub, n_sub, a, b, p, mp_plant, fmax, vmax, True, tm)
        for i in range(3):
            cmd_out[k, i] = tau[i]
            tau_out[k, i] = tm[i]
            if not (math.isfinite(qc[i]) and math.isfinite(vc[i])):
                return 1, k
    return 0, n
