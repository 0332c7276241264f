"""Compiled sampled-data controllers and the closed loop (internal).

One control step of every controller kind (:func:`controller_step`) and the whole closed-loop
run (controller + plant, physics sub-steps under a zero-order hold) in one call
(:func:`run_loop`), so a 55 s scenario at 1 kHz costs no Python per step.  The control laws are
documented in :mod:`parawrist.control.controllers`, which builds the :class:`Law` records.

Records: :class:`Law` (constant: kind, gains, fuzzy system, the controller's own model),
:class:`CtrlWork` (scratch, :func:`new_ctrl_work`) and the controller state, a float array of
:data:`STATE_SIZE`: the integrator ``[0:3]`` and the saturation flag ``[SATURATED]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..tolerances import BRAKE_FULL, GUARD
from .dynamics import (
    E_,
    H_,
    M_,
    R_,
    TAU_MEAN_,
    W_,
    Bodies,
    DynWork,
    new_dyn_work,
    omega_dynamics,
    omega_state,
    rk4_step,
)
from .fuzzy import FIS_WORK, fis_eval1, fis_eval2
from .jit import njit
from .legs import leg_jacobian
from .sim import DIVERGED, LEFT_STROKE, OK, finite, record_state
from .so3 import euler_rate, euler_rate_dot_times, euler_to_matrix, solve3

#: Controller kinds (:attr:`Law.kind`).
KINEMATIC, PID, FUZZY_PD, FUZZY_SMC, COMPUTED_TORQUE = 0, 1, 2, 3, 4
#: Length of the controller state: integrator (3) and the saturation flag.
STATE_SIZE = 4
#: Index of the saturation flag in the state (1.0 when the last command was limited).
SATURATED = 3


class Law(NamedTuple):
    """One controller's constants, every field (3,) per axis (per leg for ``KINEMATIC``) unless noted.

    kind : int, a controller kind above
    kp, kd, ki, i_limit : PID-type gains and integrator clamp (KINEMATIC, PID, COMPUTED_TORQUE)
    lam : sliding-surface slope (FUZZY_SMC)
    x_scale, dx_scale : the fuzzy inputs' saturation points (FUZZY_PD: e, de; FUZZY_SMC: v, unused)
    out_gain : fuzzy output gain (N m)
    damping : float, of the least-squares force map (m/rad)
    fis : packed fuzzy system (:mod:`.fuzzy`; a dummy (1,) when unused)
    model : :class:`parawrist._core.dynamics.Bodies`, the controller's own model (COMPUTED_TORQUE)
    """

    kind: int
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    i_limit: np.ndarray
    lam: np.ndarray
    x_scale: np.ndarray
    dx_scale: np.ndarray
    out_gain: np.ndarray
    damping: float
    fis: np.ndarray
    model: Bodies


#: Rows of :attr:`CtrlWork.vec`, (3,) each: errors e, e_dot, the generalised force u, leg lengths and
#: speeds (measured d, dd; reference dr, ddr), and the temporaries v, ev, f, y of the laws.
C_E, C_ED, C_U, C_D, C_DD, C_DR, C_DDR, C_V, C_EV, C_F, C_Y = range(11)
#: Rows of :attr:`CtrlWork.mat`, (3, 3) each: J_q at the state and at the reference, the force map's
#: normal matrix, and R, E, J of :func:`jq_and_legs`.
C_JQ, C_JR, C_A, C_R, C_E3, C_J = range(6)


class CtrlWork(NamedTuple):
    """Scratch of one control step (no allocation in the loop): ``vec`` (11, 3) and ``mat`` (6, 3, 3)
    indexed by the row names above, the fuzzy engine's ``fis_work`` (:data:`FIS_WORK`,) and the
    computed-torque model's :class:`parawrist._core.dynamics.DynWork` ``dyn``."""

    vec: np.ndarray
    mat: np.ndarray
    fis_work: np.ndarray
    dyn: DynWork


@njit
def new_ctrl_work():
    """A fresh :class:`CtrlWork`."""
    return CtrlWork(np.empty((11, 3)), np.empty((6, 3, 3)), np.empty(FIS_WORK), new_dyn_work())


@njit
def jq_and_legs(geo, q, qd, cw, Jq, d, dd):
    """Euler-rate Jacobian ``J_q = J E`` (3, 3) m/rad at ``q``, leg lengths ``d`` (m) and speeds
    ``dd = J_q qd`` (m/s); ``cw`` gives the scratch rows ``C_R``, ``C_E3``, ``C_J``."""
    R, E, J = cw.mat[C_R], cw.mat[C_E3], cw.mat[C_J]
    euler_to_matrix(q[0], q[1], q[2], R)
    euler_rate(q, E)
    leg_jacobian(R, geo.a, geo.b, geo.p, J, d)
    for i in range(3):
        for k in range(3):
            Jq[i, k] = J[i, 0] * E[0, k] + J[i, 1] * E[1, k] + J[i, 2] * E[2, k]
    for i in range(3):
        dd[i] = Jq[i, 0] * qd[0] + Jq[i, 1] * qd[1] + Jq[i, 2] * qd[2]


@njit
def map_to_legs(Jq, u, damping, tau, A, y):
    """Leg forces for the generalised force ``u`` (N m): ``J_q^T tau = u`` by damped least squares.

    ``tau = J_q (J_q^T J_q + damping^2 I)^-1 u``: the exact ``J_q^-T u`` away from
    singularities, bounded near them (``damping`` in m/rad).  ``A`` (3, 3), ``y`` (3,) scratch.
    """
    for i in range(3):
        for j in range(3):
            A[i, j] = Jq[0, i] * Jq[0, j] + Jq[1, i] * Jq[1, j] + Jq[2, i] * Jq[2, j]
        A[i, i] += damping * damping
    solve3(A, u, y)  # A = J_q^T J_q + damping^2 I is positive definite
    for i in range(3):
        tau[i] = Jq[i, 0] * y[0] + Jq[i, 1] * y[1] + Jq[i, 2] * y[2]


@njit
def saturate(tau, fmax):
    """Scale ``tau`` down uniformly (keeping its direction) to |tau_i| <= fmax; return True if it was."""
    m = max(abs(tau[0]), abs(tau[1]), abs(tau[2]))
    if m > fmax:
        s = fmax / m
        for i in range(3):
            tau[i] = min(max(tau[i] * s, -fmax), fmax)  # the clip removes the last-ulp overshoot
        return True
    return False


@njit
def speed_guard(tau, dd, fmax, vmax):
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


@njit
def _integrate(st, x, dt, limit, hold):
    """Conditional integration with a clamp: ``st[i] = clip(st[i] + x[i] dt, -limit[i], limit[i])``
    unless ``hold`` (anti-windup: the previous command was saturated)."""
    if not hold:
        for i in range(3):
            st[i] = min(max(st[i] + x[i] * dt, -limit[i]), limit[i])


@njit
def controller_step(law, plant, st, q, qd, qr, qdr, qddr, dt, cw, tau):
    """One sampled control step: leg forces ``tau`` (3,) N from the measured state ``(q, qd)``
    and the reference ``(qr, qdr, qddr)`` (rad, rad/s, rad/s^2), control period ``dt`` (s).

    ``st`` (:data:`STATE_SIZE`,) is updated in place.  Anti-windup: the integrator holds while
    the previous command was saturated (conditional integration) and is clamped to ``i_limit``.
    Every command passes the force saturation (:func:`saturate`) and then the leg-speed guard
    (:func:`speed_guard`).  ``cw`` is a :func:`new_ctrl_work` scratch.
    """
    geo, fmax, vmax = plant.geo, plant.fmax, plant.vmax
    e, ed, u, d, dd = cw.vec[C_E], cw.vec[C_ED], cw.vec[C_U], cw.vec[C_D], cw.vec[C_DD]
    v, ev, f = cw.vec[C_V], cw.vec[C_EV], cw.vec[C_F]
    for i in range(3):
        e[i] = qr[i] - q[i]
        ed[i] = qdr[i] - qd[i]
    hold = st[SATURATED] > 0.5
    jq_and_legs(geo, q, qd, cw, cw.mat[C_JQ], d, dd)
    kind = law.kind
    if kind == KINEMATIC:
        dr, ddr = cw.vec[C_DR], cw.vec[C_DDR]
        jq_and_legs(geo, qr, qdr, cw, cw.mat[C_JR], dr, ddr)
        for i in range(3):
            v[i] = dr[i] - d[i]  # leg-length error, m
        _integrate(st, v, dt, law.i_limit, hold)
        for i in range(3):
            tau[i] = law.kp[i] * v[i] + law.kd[i] * (ddr[i] - dd[i]) + law.ki[i] * st[i]
    else:
        if kind == PID:
            _integrate(st, e, dt, law.i_limit, hold)
            for i in range(3):
                u[i] = law.kp[i] * e[i] + law.kd[i] * ed[i] + law.ki[i] * st[i]
        elif kind == FUZZY_PD:
            for i in range(3):
                x1 = min(max(e[i] / law.x_scale[i], -1.0), 1.0)
                x2 = min(max(ed[i] / law.dx_scale[i], -1.0), 1.0)
                u[i] = law.out_gain[i] * fis_eval2(law.fis, x1, x2, cw.fis_work)
        elif kind == FUZZY_SMC:
            for i in range(3):
                s = ed[i] + law.lam[i] * e[i]  # sliding variable, rad/s
                u[i] = law.out_gain[i] * fis_eval1(law.fis, min(max(s / law.x_scale[i], -1.0), 1.0), cw.fis_work)
        else:  # COMPUTED_TORQUE with the controller's own model
            ws = cw.dyn
            omega_state(q, qd, ws)
            omega_dynamics(geo, law.model, ws.mat[R_], ws.vec[W_], ws)
            _integrate(st, e, dt, law.i_limit, hold)
            for i in range(3):
                v[i] = qddr[i] + law.kd[i] * ed[i] + law.kp[i] * e[i] + law.ki[i] * st[i]
            # u = E^T (M_w (E v + E_dot qd) + h_w)
            M, h, E = ws.mat[M_], ws.vec[H_], ws.mat[E_]
            euler_rate_dot_times(q, qd, ev)
            for i in range(3):
                ev[i] += E[i, 0] * v[0] + E[i, 1] * v[1] + E[i, 2] * v[2]
            for i in range(3):
                f[i] = M[i, 0] * ev[0] + M[i, 1] * ev[1] + M[i, 2] * ev[2] + h[i]
            for i in range(3):
                u[i] = E[0, i] * f[0] + E[1, i] * f[1] + E[2, i] * f[2]
        map_to_legs(cw.mat[C_JQ], u, law.damping, tau, cw.mat[C_A], cw.vec[C_Y])
    st[SATURATED] = 1.0 if saturate(tau, fmax) else 0.0
    if speed_guard(tau, dd, fmax, vmax):
        st[SATURATED] = 1.0


@njit
def controller_step_alone(law, plant, st, q, qd, qr, qdr, qddr, dt, tau):
    """:func:`controller_step` with its own scratch (for a Python caller: no records to box)."""
    controller_step(law, plant, st, q, qd, qr, qdr, qddr, dt, new_ctrl_work(), tau)


@njit
def run_loop(law, plant, qr, qdr, qddr, q0, qd0, dt, n_sub, out):
    """Closed loop over the reference ``qr, qdr, qddr`` (n, 3) from ``(q0, qd0)``, control period ``dt``
    (s) with ``n_sub`` RK4 steps per period; fills the :class:`parawrist._core.sim.Trace` ``out``
    (``saturated``: the controller limited its command) and returns ``(status, m)``.
    """
    n = qr.shape[0]
    st = np.zeros(STATE_SIZE)
    qc = q0.copy()
    vc = qd0.copy()
    tau = np.empty(3)
    cw = new_ctrl_work()
    ws = new_dyn_work()
    h = dt / n_sub
    for k in range(n):
        if not record_state(plant, qc, vc, k, True, out):
            return LEFT_STROKE, k
        controller_step(law, plant, st, qc, vc, qr[k], qdr[k], qddr[k], dt, cw, tau)
        out.saturated[k] = st[SATURATED] > 0.5
        rk4_step(plant, qc, vc, tau, h, n_sub, ws)
        if not finite(qc, vc):
            return DIVERGED, k
        for i in range(3):
            out.command[k, i] = tau[i]
            out.tau[k, i] = ws.vec[TAU_MEAN_, i]
    if not record_state(plant, qc, vc, n, True, out):
        return LEFT_STROKE, n
    return OK, n
