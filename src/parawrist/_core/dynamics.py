"""Full-model dynamics, the actuator envelope and the RK4 step, one state at a time (internal).

Hand-written for the same reason as the kinematic kernels: a forward-dynamics evaluation is a
few hundred flops on 3x3 blocks, called four times per RK4 step, tens of thousands of times per
simulated minute.  The math is documented in :mod:`parawrist.dynamics.model`; the NumPy
functions there are the reference these kernels are tested against.

The kernels take small typed records instead of packed arrays (numba compiles named tuples
of arrays and floats), in the manner of Pinocchio's constant ``Model`` and its ``Data``
workspace:

- :class:`Geometry`  the design's joints ``a``, ``b`` and rotation centre ``p`` (m);
- :class:`Bodies`    the mass parameters of :class:`parawrist.dynamics.MassModel` and gravity;
- :class:`Plant`     geometry + bodies + the actuator envelope + the stroke (constant);
- :class:`DynWork`   preallocated scratch of one evaluation, two blocks with named rows
  (:func:`new_dyn_work`), so the inner loops allocate nothing.

The records are built from a design in one place, :func:`parawrist.dynamics.model.plant_record`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import njit
from .legs import leg_jacobian
from .so3 import euler_rate, euler_rate_dot_times, euler_to_matrix, solve3, solve_euler_rate


class Geometry(NamedTuple):
    """Joint positions: ``a`` (3, 3) base joints A_i, ``b`` (3, 3) platform joints B_i in the
    platform frame, ``p`` (3,) the rotation centre P (m, base frame)."""

    a: np.ndarray
    b: np.ndarray
    p: np.ndarray


class Bodies(NamedTuple):
    """Mass parameters (SI): per leg the cylinder (mass ``m1``, transverse inertia ``It1``, centre
    of mass ``l1`` from A_i) and the piston (``m2``, ``It2``, centre of mass ``lp2`` back from B_i);
    the platform (mass ``mP``, centre of mass ``cP`` (3,) and inertia about P ``IP`` (3, 3), both in
    the platform frame); gravity ``g`` (3,) m/s^2 in the base frame."""

    m1: float
    It1: float
    l1: float
    m2: float
    It2: float
    lp2: float
    mP: float
    cP: np.ndarray
    IP: np.ndarray
    g: np.ndarray


class Plant(NamedTuple):
    """The simulated wrist: geometry, bodies, the actuator envelope (``fmax`` N, ``vmax`` m/s,
    applied when ``limit``) and the stroke ``[dmin, dmax]`` (m)."""

    geo: Geometry
    bodies: Bodies
    fmax: float
    vmax: float
    limit: bool
    dmin: float
    dmax: float


#: Rows of :attr:`DynWork.mat`, (3, 3) each: rotation R, Euler-rate map E, inertia M_w, leg Jacobian J,
#: and the scratch of :func:`omega_dynamics` (T, G = -[b]x, the velocity maps A1, A2, Aw).
R_, E_, M_, J_, T_, G_, A1_, A2_, AW_ = range(9)
#: Rows of :attr:`DynWork.vec`, (3,) each: bias h_w, angular velocity w, leg lengths d and speeds dd,
#: the solve's rhs, w_dot, E_dot q_dot, the applied forces ta, the RK4 stages, the mean force and the leg
#: accelerations at zero angular acceleration J_dot w.
(H_, W_, D_, DD_, RHS_, WD_, ED_, TA_, K1Q_, K1V_, K2Q_, K2V_, K3Q_, K3V_, K4Q_, K4V_, QT_, VT_,
 TAU_MEAN_, JDW_) = range(20)


class DynWork(NamedTuple):
    """Scratch of the dynamics and the RK4 step, two blocks indexed by the row names above (two
    arrays, so a kernel call passes two pointers): ``mat`` (9, 3, 3) and ``vec`` (20, 3).  Outputs:
    :func:`omega_dynamics` ``M_``, ``h``, ``J_``, ``D_``, ``DD_``, ``JDW_``; :func:`accelerations` also ``TA_``
    (the applied forces); :func:`rk4_step` ``TAU_MEAN_``."""

    mat: np.ndarray
    vec: np.ndarray


@njit
def new_dyn_work():
    """A fresh :class:`DynWork` (allocate once per loop, reuse)."""
    return DynWork(np.empty((9, 3, 3)), np.empty((20, 3)))


@njit
def omega_dynamics(geo, bodies, R, w, ws):
    """Full-model dynamics in angular-velocity form, ``M_w w_dot + h_w = J^T tau`` (Eq. 6-12).

    At rotation ``R`` and angular velocity ``w`` (3,) rad/s writes into the rows of ``ws``: the 3x3
    inertia ``M_`` (kg m^2), the bias ``H_`` (velocity and gravity terms, N m), the leg Jacobian ``J_``
    (rows ``b_i x s_i``, :func:`parawrist._core.legs.leg_jacobian`), the leg lengths ``D_`` and speeds ``DD_``,
    and the leg accelerations at zero angular acceleration ``JDW_`` (``J_dot w``, m/s^2; the controllers'
    leg-space laws read them).
    """
    a, b, p = geo.a, geo.b, geo.p
    M, h, J, d, dd, jdw = ws.mat[M_], ws.vec[H_], ws.mat[J_], ws.vec[D_], ws.vec[DD_], ws.vec[JDW_]
    T, G, A1, A2, Aw = ws.mat[T_], ws.mat[G_], ws.mat[A1_], ws.mat[A2_], ws.mat[AW_]
    m1, It1, l1 = bodies.m1, bodies.It1, bodies.l1
    m2, It2, lp2 = bodies.m2, bodies.It2, bodies.lp2
    mP = bodies.mP
    cP, IB = bodies.cP, bodies.IP
    g0, g1, g2 = bodies.g[0], bodies.g[1], bodies.g[2]
    It = It1 + It2
    # ---- platform: I_A = R I_B R^T, N_p = I_A w_dot + w x I_A w - (R c) x mP g
    for i in range(3):
        for j in range(3):
            T[i, j] = R[i, 0] * IB[0, j] + R[i, 1] * IB[1, j] + R[i, 2] * IB[2, j]
    for i in range(3):
        for j in range(3):
            M[i, j] = T[i, 0] * R[j, 0] + T[i, 1] * R[j, 1] + T[i, 2] * R[j, 2]
    Iw0 = M[0, 0] * w[0] + M[0, 1] * w[1] + M[0, 2] * w[2]
    Iw1 = M[1, 0] * w[0] + M[1, 1] * w[1] + M[1, 2] * w[2]
    Iw2 = M[2, 0] * w[0] + M[2, 1] * w[1] + M[2, 2] * w[2]
    rc0 = R[0, 0] * cP[0] + R[0, 1] * cP[1] + R[0, 2] * cP[2]
    rc1 = R[1, 0] * cP[0] + R[1, 1] * cP[1] + R[1, 2] * cP[2]
    rc2 = R[2, 0] * cP[0] + R[2, 1] * cP[1] + R[2, 2] * cP[2]
    h[0] = w[1] * Iw2 - w[2] * Iw1 - mP * (rc1 * g2 - rc2 * g1)
    h[1] = w[2] * Iw0 - w[0] * Iw2 - mP * (rc2 * g0 - rc0 * g2)
    h[2] = w[0] * Iw1 - w[1] * Iw0 - mP * (rc0 * g1 - rc1 * g0)
    # ---- legs: lengths and Jacobian rows once, then each leg's bodies
    leg_jacobian(R, a, b, p, J, d)
    for i in range(3):
        bx = R[0, 0] * b[i, 0] + R[0, 1] * b[i, 1] + R[0, 2] * b[i, 2]
        by = R[1, 0] * b[i, 0] + R[1, 1] * b[i, 1] + R[1, 2] * b[i, 2]
        bz = R[2, 0] * b[i, 0] + R[2, 1] * b[i, 1] + R[2, 2] * b[i, 2]
        di = d[i]
        s0 = (p[0] + bx - a[i, 0]) / di
        s1 = (p[1] + by - a[i, 1]) / di
        s2 = (p[2] + bz - a[i, 2]) / di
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
        jdw[i] = ddd0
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


@njit
def euler_mass(Mw, E, T, out):
    """The Euler-angle mass matrix ``out = E^T M_w E`` (3, 3) kg m^2 of Eq. 18 from the angular-velocity
    form's ``M_w`` and ``E`` (3, 3); ``T`` (3, 3) scratch."""
    for i in range(3):
        for j in range(3):
            T[i, j] = Mw[i, 0] * E[0, j] + Mw[i, 1] * E[1, j] + Mw[i, 2] * E[2, j]
    for i in range(3):
        for j in range(3):
            out[i, j] = E[0, i] * T[0, j] + E[1, i] * T[1, j] + E[2, i] * T[2, j]


@njit
def omega_state(q, qd, ws):
    """Rows ``R_ = R(q)``, ``E_ = E(q)`` and ``W_ = E q_dot`` (rad/s) of ``ws``: the state in angular-velocity form."""
    R, E, w = ws.mat[R_], ws.mat[E_], ws.vec[W_]
    euler_to_matrix(q[0], q[1], q[2], R)
    euler_rate(q, E)
    for i in range(3):
        w[i] = E[i, 0] * qd[0] + E[i, 1] * qd[1] + E[i, 2] * qd[2]


@njit
def limit_force(tau, dd, fmax, vmax, out):
    """Actuator envelope: |tau| <= fmax, and in the direction of motion
    ``|tau| <= fmax (1 - |d_dot| / vmax)`` (a DC-motor-like force-speed line; braking is not limited).

    Writes the applied forces ``out`` (3,) N; returns True if any force was cut.
    """
    cut = False
    for i in range(3):
        t = min(max(tau[i], -fmax), fmax)
        if t * dd[i] > 0.0:
            cap = fmax * max(0.0, 1.0 - abs(dd[i]) / vmax)
            if abs(t) > cap:
                t = cap if t > 0.0 else -cap
        if t != tau[i]:
            cut = True
        out[i] = t
    return cut


@njit
def accelerations(plant, q, qd, tau, ws, qdd):
    """Euler-angle accelerations ``qdd`` (3,) rad/s^2 of the full model under leg forces ``tau`` (N).

    ``M_w w_dot = J^T tau_applied - h_w``, ``q_ddot = E^-1 (w_dot - E_dot q_dot)``; the applied
    forces (the envelope when ``plant.limit``) go to row ``TA_`` of ``ws.vec``.  Returns True if the envelope cut them.
    """
    M, J = ws.mat[M_], ws.mat[J_]
    h, rhs, wd, ed, ta = ws.vec[H_], ws.vec[RHS_], ws.vec[WD_], ws.vec[ED_], ws.vec[TA_]
    omega_state(q, qd, ws)
    omega_dynamics(plant.geo, plant.bodies, ws.mat[R_], ws.vec[W_], ws)
    cut = False
    if plant.limit:
        cut = limit_force(tau, ws.vec[DD_], plant.fmax, plant.vmax, ta)
    else:
        for i in range(3):
            ta[i] = tau[i]
    for i in range(3):
        rhs[i] = J[0, i] * ta[0] + J[1, i] * ta[1] + J[2, i] * ta[2] - h[i]
    solve3(M, rhs, wd)
    euler_rate_dot_times(q, qd, ed)
    for i in range(3):
        wd[i] -= ed[i]
    solve_euler_rate(q, wd, qdd)
    return cut


@njit
def rk4_step(plant, q, qd, tau, dt, n_sub, ws):
    """Advance ``(q, qd)`` in place by ``n_sub`` classical RK4 steps of ``dt`` (s) with ``tau`` held.

    Row ``TAU_MEAN_`` of ``ws.vec`` receives the mean applied (limited) force over the interval (N, the mean of
    the first stage of each step).  Returns True if the envelope cut the force at any stage.
    """
    k1q, k1v, k2q, k2v = ws.vec[K1Q_], ws.vec[K1V_], ws.vec[K2Q_], ws.vec[K2V_]
    k3q, k3v, k4q, k4v = ws.vec[K3Q_], ws.vec[K3V_], ws.vec[K4Q_], ws.vec[K4V_]
    qt, vt, ta, tau_mean = ws.vec[QT_], ws.vec[VT_], ws.vec[TA_], ws.vec[TAU_MEAN_]
    cut = False
    for i in range(3):
        tau_mean[i] = 0.0
    for _ in range(n_sub):
        for i in range(3):
            k1q[i] = qd[i]
        cut |= accelerations(plant, q, qd, tau, ws, k1v)
        for i in range(3):
            tau_mean[i] += ta[i] / n_sub
            qt[i] = q[i] + 0.5 * dt * k1q[i]
            vt[i] = qd[i] + 0.5 * dt * k1v[i]
            k2q[i] = vt[i]
        cut |= accelerations(plant, qt, vt, tau, ws, k2v)
        for i in range(3):
            qt[i] = q[i] + 0.5 * dt * k2q[i]
            vt[i] = qd[i] + 0.5 * dt * k2v[i]
            k3q[i] = vt[i]
        cut |= accelerations(plant, qt, vt, tau, ws, k3v)
        for i in range(3):
            qt[i] = q[i] + dt * k3q[i]
            vt[i] = qd[i] + dt * k3v[i]
            k4q[i] = vt[i]
        cut |= accelerations(plant, qt, vt, tau, ws, k4v)
        for i in range(3):
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
    return cut


@njit
def accelerations_batch(plant, q, qd, tau, out):
    """:func:`accelerations` for each row of (N, 3) arrays into ``out`` (N, 3)."""
    ws = new_dyn_work()
    for k in range(q.shape[0]):
        accelerations(plant, q[k], qd[k], tau[k], ws, out[k])


@njit
def omega_terms_batch(geo, bodies, q, qd, M_out, h_out, J_out):
    """M_w (N, 3, 3), h_w (N, 3) and J (N, 3, 3) for each state (N, 3) (:func:`omega_dynamics`)."""
    ws = new_dyn_work()
    M, h, J = ws.mat[M_], ws.vec[H_], ws.mat[J_]
    for k in range(q.shape[0]):
        omega_state(q[k], qd[k], ws)
        omega_dynamics(geo, bodies, ws.mat[R_], ws.vec[W_], ws)
        for i in range(3):
            h_out[k, i] = h[i]
            for j in range(3):
                M_out[k, i, j] = M[i, j]
                J_out[k, i, j] = J[i, j]
