"""Compiled dynamics of the full model (numba), one state at a time (internal).

Hand-written for the same reason as the kinematic kernels: a forward-dynamics
evaluation is a few hundred flops on 3x3 blocks, called four times per RK4
step, tens of thousands of times per simulated minute.  The math is documented
in :mod:`parawrist.dynamics.model`; the NumPy functions there are the
reference these kernels are tested against.

Packed mass parameters ``mp`` (see ``MassModel.packed``):
``[m1, It1, l1, m2, It2, lp2, mP, cP0, cP1, cP2, IP00 .. IP22, g0, g1, g2]``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .._core.legs import leg_jacobian  # noqa: F401
from .._core.so3 import euler_rate, euler_rate_dot_times, euler_to_matrix, solve3, solve_euler_rate

from .._core.jit import JIT as _JIT





@nb.njit(**_JIT)
def omega_dynamics(R, w, a, b, p, mp, M, h, J, d, dd, S):
    """Full-model dynamics in angular-velocity form: ``M_w w_dot + h_w = J^T tau``.

    Writes the 3x3 inertia ``M`` (kg m^2), the bias ``h`` (velocity and gravity
    terms, N m), the leg Jacobian ``J`` (rows ``b_i x s_i``), the leg lengths
    ``d`` and speeds ``dd``.  ``S`` is a (15, 3) scratch array.
    """
    m1, It1, l1 = mp[0], mp[1], mp[2]
    m2, It2, lp2 = mp[3], mp[4], mp[5]
    mP = mp[6]
    g0, g1, g2 = mp[19], mp[20], mp[21]
    It = It1 + It2
    # ---- platform: I_A = R I_B R^T, N_p = I_A w_dot + w x I_A w - (R c) x mP g
    IB = mp[10:19].reshape((3, 3))
    T, G, A1, A2, Aw = S[0:3], S[3:6], S[6:9], S[9:12], S[12:15]
    for i in range(3):
        for j in range(3):
            T[i, j] = R[i, 0] * IB[0, j] + R[i, 1] * IB[1, j] + R[i, 2] * IB[2, j]
    for i in range(3):
        for j in range(3):
            M[i, j] = T[i, 0] * R[j, 0] + T[i, 1] * R[j, 1] + T[i, 2] * R[j, 2]
    Iw0 = M[0, 0] * w[0] + M[0, 1] * w[1] + M[0, 2] * w[2]
    Iw1 = M[1, 0] * w[0] + M[1, 1] * w[1] + M[1, 2] * w[2]
    Iw2 = M[2, 0] * w[0] + M[2, 1] * w[1] + M[2, 2] * w[2]
    rc0 = R[0, 0] * mp[7] + R[0, 1] * mp[8] + R[0, 2] * mp[9]
    rc1 = R[1, 0] * mp[7] + R[1, 1] * mp[8] + R[1, 2] * mp[9]
    rc2 = R[2, 0] * mp[7] + R[2, 1] * mp[8] + R[2, 2] * mp[9]
    h[0] = w[1] * Iw2 - w[2] * Iw1 - mP * (rc1 * g2 - rc2 * g1)
    h[1] = w[2] * Iw0 - w[0] * Iw2 - mP * (rc2 * g0 - rc0 * g2)
    h[2] = w[0] * Iw1 - w[1] * Iw0 - mP * (rc0 * g1 - rc1 * g0)
    for i in range(3):
        bx = R[0, 0] * b[i, 0] + R[0, 1] * b[i, 1] + R[0, 2] * b[i, 2]
        by = R[1, 0] * b[i, 0] + R[1, 1] * b[i, 1] + R[1, 2] * b[i, 2]
        bz = R[2, 0] * b[i, 0] + R[2, 1] * b[i, 1] + R[2, 2] * b[i, 2]
        lx = p[0] + bx - a[i, 0]
        ly = p[1] + by - a[i, 1]
        lz = p[2] + bz - a[i, 2]
        di = math.sqrt(lx * lx + ly * ly + lz * lz)
        s0, s1, s2 = lx / di, ly / di, lz / di
        J[i, 0] = by * s2 - bz * s1
        J[i, 1] = bz * s0 - bx * s2
        J[i, 2] = bx * s1 - by * s0
        # v_B = w x b = G w with G = -[b]x
        G[0, 0] = 0.0
        G[0, 1] = bz
        G[0, 2] = -by
        G[1, 0] = -bz
        G[1, 1] = 0.0
        G[1, 2] = bx
        G[2, 0] = by
        G[2, 1] = -bx
        G[2, 2] = 0.0
        vB0 = w[1] * bz - w[2] * by
        vB1 = w[2] * bx - w[0] * bz
        vB2 = w[0] * by - w[1] * bx
        ddi = s0 * vB0 + s1 * vB1 + s2 * vB2
        d[i] = di
        dd[i] = ddi
        l2 = di - lp2
        # s_dot = P_s v_B / d
        sd0 = (vB0 - ddi * s0) / di
        sd1 = (vB1 - ddi * s1) / di
        sd2 = (vB2 - ddi * s2) / di
        # a_B at w_dot = 0: w x (w x b)
        aB0 = w[1] * vB2 - w[2] * vB1
        aB1 = w[2] * vB0 - w[0] * vB2
        aB2 = w[0] * vB1 - w[1] * vB0
        vv = vB0 * vB0 + vB1 * vB1 + vB2 * vB2
        ddd0 = s0 * aB0 + s1 * aB1 + s2 * aB2 + (vv - ddi * ddi) / di
        # s_ddot at w_dot = 0
        sdd0 = (aB0 - ddd0 * s0 - 2.0 * ddi * sd0) / di
        sdd1 = (aB1 - ddd0 * s1 - 2.0 * ddi * sd1) / di
        sdd2 = (aB2 - ddd0 * s2 - 2.0 * ddi * sd2) / di
        # leg angular acceleration alpha = s x s_ddot
        al0 = s1 * sdd2 - s2 * sdd1
        al1 = s2 * sdd0 - s0 * sdd2
        al2 = s0 * sdd1 - s1 * sdd0
        # required forces on cylinder and piston, torque on the leg
        F10 = m1 * (l1 * sdd0 - g0)
        F11 = m1 * (l1 * sdd1 - g1)
        F12 = m1 * (l1 * sdd2 - g2)
        F20 = m2 * (ddd0 * s0 + 2.0 * ddi * sd0 + l2 * sdd0 - g0)
        F21 = m2 * (ddd0 * s1 + 2.0 * ddi * sd1 + l2 * sdd1 - g1)
        F22 = m2 * (ddd0 * s2 + 2.0 * ddi * sd2 + l2 * sdd2 - g2)
        # velocity maps: J1 = (l1/d) P_s G, J2 = (s s^T + (l2/d) P_s) G, Jw = [s]x G / d
        for k in range(3):
            gx, gy, gz = G[0, k], G[1, k], G[2, k]
            sg = s0 * gx + s1 * gy + s2 * gz
            px, py, pz = gx - sg * s0, gy - sg * s1, gz - sg * s2
            A1[0, k] = l1 / di * px
            A1[1, k] = l1 / di * py
            A1[2, k] = l1 / di * pz
            A2[0, k] = sg * s0 + l2 / di * px
            A2[1, k] = sg * s1 + l2 / di * py
            A2[2, k] = sg * s2 + l2 / di * pz
            Aw[0, k] = (s1 * gz - s2 * gy) / di
            Aw[1, k] = (s2 * gx - s0 * gz) / di
            Aw[2, k] = (s0 * gy - s1 * gx) / di
        for r in range(3):
            h[r] += (A1[0, r] * F10 + A1[1, r] * F11 + A1[2, r] * F12
                     + A2[0, r] * F20 + A2[1, r] * F21 + A2[2, r] * F22
                     + It * (Aw[0, r] * al0 + Aw[1, r] * al1 + Aw[2, r] * al2))
            for c in range(3):
                M[r, c] += (m1 * (A1[0, r] * A1[0, c] + A1[1, r] * A1[1, c] + A1[2, r] * A1[2, c])
                            + m2 * (A2[0, r] * A2[0, c] + A2[1, r] * A2[1, c] + A2[2, r] * A2[2, c])
                            + It * (Aw[0, r] * Aw[0, c] + Aw[1, r] * Aw[1, c] + Aw[2, r] * Aw[2, c]))


@nb.njit(**_JIT)
def limit_force(tau, dd, fmax, vmax, out):
    """Actuator envelope: |tau| <= fmax, and in the direction of motion
    ``|tau| <= fmax (1 - |d_dot| / vmax)`` (a DC-motor-like force-speed line; braking is not limited)."""
    for i in range(3):
        t = min(max(tau[i], -fmax), fmax)
        if t * dd[i] > 0.0:
            cap = fmax * max(0.0, 1.0 - abs(dd[i]) / vmax)
            if abs(t) > cap:
                t = cap if t > 0.0 else -cap
        out[i] = t


@nb.njit(**_JIT)
def qdd_full(q, qd, tau, a, b, p, mp, fmax, vmax, limit, qdd, tau_applied, W):
    """Euler-angle accelerations of the full model; writes ``qdd`` and the applied forces.

    ``W`` is a (34, 3) scratch array (allocations would dominate this small kernel).
    """
    R, E, M, J = W[0:3], W[3:6], W[6:9], W[9:12]
    h, w, d, dd, rhs, wd, ed = W[12], W[13], W[14], W[15], W[16], W[17], W[18]
    euler_to_matrix(q[0], q[1], q[2], R)
    euler_rate(q, E)
    for i in range(3):
        w[i] = E[i, 0] * qd[0] + E[i, 1] * qd[1] + E[i, 2] * qd[2]
    omega_dynamics(R, w, a, b, p, mp, M, h, J, d, dd, W[19:34])
    if limit:
        limit_force(tau, dd, fmax, vmax, tau_applied)
    else:
        for i in range(3):
            tau_applied[i] = tau[i]
    for i in range(3):
        rhs[i] = J[0, i] * tau_applied[0] + J[1, i] * tau_applied[1] + J[2, i] * tau_applied[2] - h[i]
    solve3(M, rhs, wd)
    euler_rate_dot_times(q, qd, ed)
    for i in range(3):
        wd[i] -= ed[i]
    solve_euler_rate(q, wd, qdd)


@nb.njit(**_JIT)
def qdd_batch(q, qd, tau, a, b, p, mp, out):
    """:func:`qdd_full` (no actuator limits) for each row of (N, 3) arrays."""
    ta = np.empty(3)
    W = np.empty((34, 3))
    for k in range(q.shape[0]):
        qdd_full(q[k], qd[k], tau[k], a, b, p, mp, 0.0, 1.0, False, out[k], ta, W)


@nb.njit(**_JIT)
def omega_terms_batch(q, qd, a, b, p, mp, M_out, h_out, J_out):
    """M_w, h_w and J for each state (N, 3) (for the NumPy-side Euler-Lagrange assembly)."""
    R = np.empty((3, 3))
    E = np.empty((3, 3))
    w = np.empty(3)
    d = np.empty(3)
    dd = np.empty(3)
    S = np.empty((15, 3))
    for k in range(q.shape[0]):
        euler_to_matrix(q[k, 0], q[k, 1], q[k, 2], R)
        euler_rate(q[k], E)
        for i in range(3):
            w[i] = E[i, 0] * qd[k, 0] + E[i, 1] * qd[k, 1] + E[i, 2] * qd[k, 2]
        omega_dynamics(R, w, a, b, p, mp, M_out[k], h_out[k], J_out[k], d, dd, S)


@nb.njit(**_JIT)
def rk4_zoh(q, qd, tau, dt, n_sub, a, b, p, mp, fmax, vmax, limit, tau_mean):
    """Advance (q, qd) in place by ``n_sub`` RK4 steps of ``dt`` with the command ``tau`` held.

    ``tau_mean`` receives the mean applied (limited) force over the interval.
    """
    K = np.empty((11, 3))
    k1q, k1v, k2q, k2v, k3q, k3v, k4q, k4v, qt, vt, ta = K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8], K[9], K[10]
    W = np.empty((34, 3))
    for i in range(3):
        tau_mean[i] = 0.0
    for _ in range(n_sub):
        for i in range(3):
            k1q[i] = qd[i]
        qdd_full(q, qd, tau, a, b, p, mp, fmax, vmax, limit, k1v, ta, W)
        for i in range(3):
            tau_mean[i] += ta[i] / n_sub
            qt[i] = q[i] + 0.5 * dt * k1q[i]
            vt[i] = qd[i] + 0.5 * dt * k1v[i]
            k2q[i] = vt[i]
        qdd_full(qt, vt, tau, a, b, p, mp, fmax, vmax, limit, k2v, ta, W)
        for i in range(3):
            qt[i] = q[i] + 0.5 * dt * k2q[i]
            vt[i] = qd[i] + 0.5 * dt * k2v[i]
            k3q[i] = vt[i]
        qdd_full(qt, vt, tau, a, b, p, mp, fmax, vmax, limit, k3v, ta, W)
        for i in range(3):
            qt[i] = q[i] + dt * k3q[i]
            vt[i] = qd[i] + dt * k3v[i]
            k4q[i] = vt[i]
        qdd_full(qt, vt, tau, a, b, p, mp, fmax, vmax, limit, k4v, ta, W)
        for i in range(3):
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
