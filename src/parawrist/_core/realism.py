"""The closed loop of a real device: encoders, an estimator, latency, force lag and friction (internal).

:func:`run_real_loop` is :func:`parawrist._core.loop.run_loop` with the conventions' "Sensing and
actuation realism" between the stages (the ideal loop stays :func:`~parawrist._core.loop.run_loop`,
untouched, so the ideal runs are bit-identical):

1. **sensing** (``Act.estimate``): the true leg lengths of the control instant, quantised to
   ``resolution`` and plus the white noise row of that period (drawn in Python, seeded), enter a
   ring buffer; the reading of ``latency`` periods before reaches the estimator;
2. **estimation** (:func:`predict_mid`, :func:`estimator_update`, :func:`predict`): the
   model's prediction of the reading's instant (the nominal plant under the known commands),
   forward kinematics of the reading by the compiled Newton on SO(3) started from it, heeding
   the other assembly mode near singular poses (as :func:`parawrist._core.newton.fk_track`),
   then an alpha-beta correction of the angles and rates, weighted by what the legs observe;
   the controller gets the estimate carried on over the latency (docs/realism.md);
3. **control**: :func:`parawrist._core.loop.controller_step` on the estimate, plus (``Act.ff``) a
   friction feedforward on the reference leg speeds, re-saturated;
4. **actuation** (:func:`rk4_real`): the applied force follows the held command through the
   first-order lag, discretised exactly at the RK4 stage times, and each leg's friction
   (:func:`leg_friction`) adds to it inside the dynamics.

Records: :class:`Act` (the constants) and :class:`RealTrace` (the samples the ideal trace lacks).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .dynamics import (
    DD_,
    ED_,
    H_,
    J_,
    K1Q_,
    K1V_,
    K2Q_,
    K2V_,
    K3Q_,
    K3V_,
    K4Q_,
    K4V_,
    M_,
    QT_,
    R_,
    RHS_,
    TA_,
    TAU_MEAN_,
    VT_,
    W_,
    WD_,
    limit_force,
    new_dyn_work,
    omega_dynamics,
    omega_state,
    rk4_step,
)
from .jit import njit
from .layout import MAX_ITER, TOL, geometry
from .legs import leg_jacobian
from .loop import (
    C_DDR,
    SATURATED,
    STATE_SIZE,
    borrow,
    controller_step,
    keep_alive,
    new_ctrl_work,
    reference_legs,
    saturate,
    with_lag,
)
from .newton import NEWTON_WORK_ROWS, _angle_bound, _mirror_guess, mode_separation_bound, newton_so3
from .sim import DIVERGED, LEFT_STROKE, OK, finite, record_state
from .so3 import det3, euler_rate, euler_rate_dot_times, euler_to_matrix, matrix_to_euler, solve3, solve_euler_rate


class Act(NamedTuple):
    """Constants of the realism (SI).

    estimate : bool, the controller reads the estimator (else the true state)
    resolution : m, encoder quantum (0: none) ; latency : int, control periods of reading delay
    alpha, beta : the alpha-beta tracker's gains (:func:`estimator_update`)
    reach_k, reach_floor : the FK ambiguity test (``TRACK_REACH``, ``TRACK_REACH_FLOOR``)
    max_jump : rad, an FK solution farther than this from the prediction is rejected
    trust_sv : m/rad, the singular value of ``J_q`` below which a reading is trusted less
    lag : s, the actuators' force time constant (0: none) ; coulomb : N ; viscous : N s/m ;
    v_eps : m/s, the speed scale of the regularised Coulomb friction (:func:`leg_friction`)
    ff : bool, add the friction feedforward (of the plant's own ``coulomb`` and ``viscous``)
    """

    estimate: bool
    resolution: float
    latency: int
    alpha: float
    beta: float
    reach_k: float
    reach_floor: float
    max_jump: float
    trust_sv: float
    lag: float
    coulomb: float
    viscous: float
    v_eps: float
    ff: bool


class RealTrace(NamedTuple):
    """What a real run records beyond :class:`parawrist._core.sim.Trace`, per period (n rows):
    ``q_est``, ``qd_est`` (n, 3) rad, rad/s the state the controller saw; ``friction`` (n, 3) N the
    mean friction force of each leg; ``readings`` (n, 3) m the encoder reading the estimator got;
    ``flags`` (n,) int8: bit 0 the FK step was ambiguous, bit 1 its solution was rejected (not
    converged, or a jump beyond ``max_jump``)."""

    q_est: np.ndarray
    qd_est: np.ndarray
    friction: np.ndarray
    readings: np.ndarray
    flags: np.ndarray


#: Bits of :attr:`RealTrace.flags`.
AMBIGUOUS, REJECTED = 1, 2


def new_real_trace(n: int) -> RealTrace:
    """A zeroed :class:`RealTrace` for ``n`` control periods."""
    return RealTrace(np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, dtype=np.int8))


#: Rows of the realism scratch ``(RW_ROWS, 3)``: the actuator force state, the stage forces at
#: h/2 and h, the friction of the current stage and its mean over a period; the estimator's
#: prediction g, vg, the measured pose qm, the filter state xh, vh, the state given to the controller
#: q_c, qd_c, the ambiguity solve's pose q2, and the estimator's model of the actuator force.
F_ST, F_HALF, F_END, FR, FR_MEAN, G, VG, QM, XH, VH, QC, VC, Q2, FE_ST = range(14)
RW_ROWS = 14


@njit
def leg_friction(dd, coulomb, viscous, v_eps, out):
    """Friction force of each leg (N, positive extending) at leg speeds ``dd`` (3,) m/s.

    ``f_i = -(coulomb tanh(dd_i / v_eps) + viscous dd_i)``: Coulomb plus viscous friction opposing
    the speed.  The Coulomb part is regularised (a smooth sign, slope ``coulomb / v_eps`` at rest),
    not a sign() nor a Karnopp stick band: a discontinuous force inside the RK4 stages chatters at
    the step rate, and a stick band needs the coupled legs' constraint forces (a small LCP) every
    stage.  The slope acts as a viscous damper of ``coulomb / v_eps`` on a leg of reflected inertia
    ``m``; explicit RK4 is stable for ``h coulomb / (v_eps m) < 2.78`` and accurate below 1.  With
    the sentry design's smallest reflected leg inertia (0.58 kg on the Tab. 2 path), 5 N and
    ``h`` = 1 ms, ``v_eps`` = 10 mm/s gives 0.86 (``FRICTION_V_EPS`` in ``tolerances.py``).
    """
    for i in range(3):
        out[i] = -(coulomb * math.tanh(dd[i] / v_eps) + viscous * dd[i])


@njit
def accelerations_real(plant, act, q, qd, tau, ws, fr, qdd):
    """:func:`parawrist._core.dynamics.accelerations` with the legs' friction added to the applied
    forces: ``M_w w_dot = J^T (tau_applied + f) - h_w``; the friction ``f`` goes to ``fr`` (3,) N,
    the applied (envelope-limited) actuator force to row ``TA_``.  Returns True if the envelope cut it."""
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
    leg_friction(ws.vec[DD_], act.coulomb, act.viscous, act.v_eps, fr)
    for i in range(3):
        rhs[i] = (J[0, i] * (ta[0] + fr[0]) + J[1, i] * (ta[1] + fr[1]) + J[2, i] * (ta[2] + fr[2])) - h[i]
    solve3(M, rhs, wd)
    euler_rate_dot_times(q, qd, ed)
    for i in range(3):
        wd[i] -= ed[i]
    solve_euler_rate(q, wd, qdd)
    return cut


@njit
def rk4_real(plant, act, q, qd, cmd, dt, n_sub, ws, rw):
    """``n_sub`` RK4 steps of ``dt`` (s) under the held command ``cmd`` (3,) N through the force lag,
    with friction (:func:`accelerations_real`); ``(q, qd)`` and the actuator force ``rw[F_ST]`` in place.

    The force lag ``T f' = cmd - f`` is solved exactly: over a step from ``f0``,
    ``f(t) = cmd + (f0 - cmd) exp(-t / T)``, evaluated at the RK4 stage times 0, h/2, h/2, h.
    ``ws.vec[TAU_MEAN_]`` and ``rw[FR_MEAN]`` receive the mean applied actuator force and friction
    over the interval (Simpson weights of the stages: the RK4 quadrature of the period's impulse).
    Returns True if the envelope cut the force at any stage.
    """
    k1q, k1v, k2q, k2v = ws.vec[K1Q_], ws.vec[K1V_], ws.vec[K2Q_], ws.vec[K2V_]
    k3q, k3v, k4q, k4v = ws.vec[K3Q_], ws.vec[K3V_], ws.vec[K4Q_], ws.vec[K4V_]
    qt, vt, ta, tau_mean = ws.vec[QT_], ws.vec[VT_], ws.vec[TA_], ws.vec[TAU_MEAN_]
    f0, fh, fe, fr, fr_mean = rw[F_ST], rw[F_HALF], rw[F_END], rw[FR], rw[FR_MEAN]
    e_half = math.exp(-0.5 * dt / act.lag) if act.lag > 0.0 else 0.0
    e_full = e_half * e_half
    cut = False
    w = 1.0 / (6.0 * n_sub)
    for i in range(3):
        tau_mean[i] = 0.0
        fr_mean[i] = 0.0
    if not act.lag > 0.0:  # no lag: the command itself, from the start
        for i in range(3):
            f0[i] = cmd[i]
    for _ in range(n_sub):
        for i in range(3):
            fh[i] = cmd[i] + (f0[i] - cmd[i]) * e_half
            fe[i] = cmd[i] + (f0[i] - cmd[i]) * e_full
            k1q[i] = qd[i]
        cut |= accelerations_real(plant, act, q, qd, f0, ws, fr, k1v)
        for i in range(3):
            tau_mean[i] += w * ta[i]
            fr_mean[i] += w * fr[i]
            qt[i] = q[i] + 0.5 * dt * k1q[i]
            vt[i] = qd[i] + 0.5 * dt * k1v[i]
            k2q[i] = vt[i]
        cut |= accelerations_real(plant, act, qt, vt, fh, ws, fr, k2v)
        for i in range(3):
            tau_mean[i] += 2.0 * w * ta[i]
            fr_mean[i] += 2.0 * w * fr[i]
            qt[i] = q[i] + 0.5 * dt * k2q[i]
            vt[i] = qd[i] + 0.5 * dt * k2v[i]
            k3q[i] = vt[i]
        cut |= accelerations_real(plant, act, qt, vt, fh, ws, fr, k3v)
        for i in range(3):
            tau_mean[i] += 2.0 * w * ta[i]
            fr_mean[i] += 2.0 * w * fr[i]
            qt[i] = q[i] + dt * k3q[i]
            vt[i] = qd[i] + dt * k3v[i]
            k4q[i] = vt[i]
        cut |= accelerations_real(plant, act, qt, vt, fe, ws, fr, k4v)
        for i in range(3):
            tau_mean[i] += w * ta[i]
            fr_mean[i] += w * fr[i]
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
            f0[i] = fe[i]
    return cut


@njit
def predict(model, act, x, v, cmd, f0, m_lag, at_rest, dt, ws, rwm, xo, vo):
    """The estimator's model over one control period: ``(x, v)`` (rad, rad/s) -> ``(xo, vo)``.

    ``xo = x + v dt + a dt^2 / 2``, ``vo = v + a dt``, with the model's acceleration ``a`` at
    ``(x, v)`` (:func:`accelerations_real`: the nominal friction, none without friction) under the
    period's mean actuator force: the command ``cmd`` (3,) N through the lag from ``f0``,
    ``cmd + (f0 - cmd) m_lag`` (``m_lag`` the mean of ``exp(-t / T)`` over the period, 0 without
    a lag).  One model evaluation per period: a Taylor step, whose error (~ jerk dt^3 / 6) the
    correction absorbs.  ``at_rest``: before the start, the device waits at rest (``xo = x``,
    ``vo = v``).  ``ws``, ``rwm`` scratch.
    """
    a, f, fr = ws.vec[K1V_], rwm[F_HALF], rwm[FR]
    if at_rest:
        for j in range(3):
            a[j] = 0.0
    else:
        for j in range(3):
            f[j] = cmd[j] + (f0[j] - cmd[j]) * m_lag
        accelerations_real(model, act, x, v, f, ws, fr, a)
    for j in range(3):
        xo[j] = x[j] + v[j] * dt + 0.5 * a[j] * dt * dt
        vo[j] = v[j] + a[j] * dt


@njit
def predict_mid(model, act, x, v, cmd, f0, e_half, at_rest, dt, ws, rwm, xo, vo):
    """:func:`predict` by the midpoint rule (two model evaluations): ``a0`` at ``(x, v)`` under the
    actuator force ``f0``, then ``a_m`` at the midpoint ``(x + v dt / 2, v + a0 dt / 2)`` under the
    lagged force at ``dt / 2``, ``cmd + (f0 - cmd) e_half``; ``xo = x + (v + a0 dt / 2) dt``,
    ``vo = v + a_m dt``.  Second order: the filter's prediction, whose error would accumulate
    along a direction the legs do not observe (near a singular pose) and carry the estimate onto
    the other assembly mode, where the one-evaluation step of :func:`predict` lost the branch of
    the sentry's first slew."""
    a, f, fr, xm, vm = ws.vec[K1V_], rwm[F_HALF], rwm[FR], rwm[F_END], rwm[FR_MEAN]
    if at_rest:
        for j in range(3):
            xo[j] = x[j]
            vo[j] = v[j]
        return
    accelerations_real(model, act, x, v, f0, ws, fr, a)
    for j in range(3):
        xm[j] = x[j] + 0.5 * dt * v[j]
        vm[j] = v[j] + 0.5 * dt * a[j]
        f[j] = cmd[j] + (f0[j] - cmd[j]) * e_half
    accelerations_real(model, act, xm, vm, f, ws, fr, a)
    for j in range(3):
        xo[j] = x[j] + dt * vm[j]
        vo[j] = v[j] + dt * a[j]


@njit
def estimator_update(act, geom, opt, opt_fine, reading, rw, W, W2, R, R2, Rp, dt, rp_max):
    """The measurement update of the state estimator from the encoder ``reading`` (3,) m; returns its flags.

    ``rw[G]``, ``rw[VG]`` hold the model's prediction of the reading's instant (:func:`predict`);
    forward kinematics of the reading starts from ``g`` (Newton on SO(3),
    :func:`parawrist._core.newton.newton_so3`, unwrapped towards ``g``).  As in
    :func:`parawrist._core.newton.fk_track`, when the distance to another assembly mode
    (:func:`~parawrist._core.newton.mode_separation_bound`) is within ``reach_k`` times the step's
    rotation plus ``reach_floor`` the step is ambiguous: the solution is polished, the mirror mode
    solved for, and the one nearer the prediction kept, so the estimate stays on the branch the
    motion predicts.  A solve that fails, or lands farther than ``max_jump`` from the prediction,
    is rejected: the filter coasts on its prediction.  Then the alpha-beta correction
    ``xh = g + alpha r_w``, ``vh = vg + beta r_w / dt`` with the innovation ``r = q_meas - g``
    weighted by what the legs observe, ``r_w = (J_q^T J_q + mu^2 I)^-1 J_q^T J_q r``
    (``mu = trust_sv``, m/rad): along a direction where the Euler-rate Jacobian's singular value
    ``sigma`` is well above ``mu`` the reading is taken whole, along a near-null one (a singular
    pose, where a leg-noise of ``e`` m moves the FK solution by ``e / sigma`` rad) only in the
    proportion ``sigma^2 / (sigma^2 + mu^2)`` -- the steady-state Kalman gain of a measurement of
    variance ``(e / sigma)^2`` against a prediction of variance ``(e / mu)^2`` -- and the model's
    prediction carries the estimate across the fold on its own branch.
    ``Rp`` (3, 3) holds the previous solution's rotation; the other arrays are scratch.
    """
    a, b, p = geometry(geom)
    g, vg, qm, xh, vh, q2 = rw[G], rw[VG], rw[QM], rw[XH], rw[VH], rw[Q2]
    E, Jq, A, B = W2[0:3], W2[3:6], W2[6:9], W2[9:12]
    r, y, rwt, dg = W2[12], W2[13], W2[14], W2[15]
    # the Euler-rate Jacobian at the prediction, and a lower bound on its smallest singular value
    euler_to_matrix(g[0], g[1], g[2], R)
    leg_jacobian(R, a, b, p, W[4:7], dg)
    euler_rate(g, E)
    J = W[4:7]
    fro = 0.0
    for i in range(3):
        for k in range(3):
            Jq[i, k] = J[i, 0] * E[0, k] + J[i, 1] * E[1, k] + J[i, 2] * E[2, k]
            fro += Jq[i, k] * Jq[i, k]
    det = det3(Jq)
    near_fold = 2.0 * abs(det) / fro < act.trust_sv
    mu2 = act.trust_sv * act.trust_sv
    for i in range(3):
        for k in range(3):
            A[i, k] = Jq[0, i] * Jq[0, k] + Jq[1, i] * Jq[1, k] + Jq[2, i] * Jq[2, k]
            B[i, k] = A[i, k]
        B[i, i] += mu2
    # forward kinematics of the reading from the prediction
    ok, it, res = newton_so3(R, reading, geom, opt, W)
    flags = 0
    if ok:
        matrix_to_euler(R, g[0], g[2], qm)
        step = _angle_bound(R, Rp)
        sep = mode_separation_bound(W[4:7], reading, rp_max)
        if sep < act.reach_k * step + act.reach_floor:
            flags |= AMBIGUOUS
            newton_so3(R, reading, geom, opt_fine, W)
            matrix_to_euler(R, g[0], g[2], qm)
            t = _mirror_guess(R, W[4:7], reading, a, b, p, R2, W2[0:9])
            if t != 0.0:
                ok2, it2, res2 = newton_so3(R2, reading, geom, opt_fine, W2)
                if ok2:
                    matrix_to_euler(R2, g[0], g[2], q2)
                    e1 = 0.0
                    e2 = 0.0
                    for j in range(3):
                        e1 += (qm[j] - g[j]) ** 2
                        e2 += (q2[j] - g[j]) ** 2
                    if e2 < e1:
                        for j in range(3):
                            qm[j] = q2[j]
                        for i in range(3):
                            for j in range(3):
                                R[i, j] = R2[i, j]
            # the second solves used W2: the prediction's Jacobian again
            euler_to_matrix(g[0], g[1], g[2], R2)
            leg_jacobian(R2, a, b, p, W2[6:9], dg)
            euler_rate(g, E)
            for i in range(3):
                for k in range(3):
                    Jq[i, k] = W2[6 + i, 0] * E[0, k] + W2[6 + i, 1] * E[1, k] + W2[6 + i, 2] * E[2, k]
            for i in range(3):
                for k in range(3):
                    A[i, k] = Jq[0, i] * Jq[0, k] + Jq[1, i] * Jq[1, k] + Jq[2, i] * Jq[2, k]
                    B[i, k] = A[i, k]
                B[i, i] += mu2
        jump = max(abs(qm[0] - g[0]), abs(qm[1] - g[1]), abs(qm[2] - g[2]))
        if not jump <= act.max_jump:
            ok = False
    if not ok:
        flags |= REJECTED
    if ok:
        for i in range(3):
            for j in range(3):
                Rp[i, j] = R[i, j]
    if ok and not near_fold and not flags & AMBIGUOUS:
        # the FK solution's innovation, weighted by what the legs observe
        for i in range(3):
            r[i] = qm[i] - g[i]
        for i in range(3):
            y[i] = A[i, 0] * r[0] + A[i, 1] * r[1] + A[i, 2] * r[2]
    else:
        # near the fold (or a doubtful solve): the damped Newton step of the legs from the prediction,
        # J_q^T (reading - d(g)), which keeps the prediction's branch
        for i in range(3):
            r[i] = reading[i] - dg[i]
        for i in range(3):
            y[i] = Jq[0, i] * r[0] + Jq[1, i] * r[1] + Jq[2, i] * r[2]
    solve3(B, y, rwt)
    for j in range(3):
        xh[j] = g[j] + act.alpha * rwt[j]
        vh[j] = vg[j] + act.beta * rwt[j] / dt
    return flags


@njit
def run_real_loop(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, qd0, dt, n_sub, noise, out, ext):
    """The closed loop of a real device (module docstring) over the reference ``qr, qdr, qddr`` (n, 3).

    From the true state ``(q0, qd0)``, control period ``dt`` (s) with ``n_sub`` RK4 steps per
    period; ``model`` the estimator's :class:`~parawrist._core.dynamics.Plant` (the nominal one);
    ``noise`` (n, 3) m the encoder noise of each period (zeros without it); ``geom`` and ``opt``
    the design's geometry pack and the estimator's Newton options.  Fills ``out`` (the true
    states, the commands, the mean applied actuator forces) and ``ext`` (:class:`RealTrace`) and
    returns ``(status, m)`` as :func:`parawrist._core.loop.run_loop`.

    The estimator at period ``k`` gets the reading of instant ``j = k - latency`` (before the start:
    the first reading, the device waiting at rest at ``q0``).  It predicts its state from instant
    ``j - 1`` to ``j`` with its model under the command of period ``j - 1`` (:func:`predict_mid`;
    the force lag and the friction nominal), corrects it
    with the reading (:func:`estimator_update`), and predicts it on to instant ``k`` over the
    ``latency`` periods whose commands it knows: that is the state the controller gets.  The
    first of those steps (:func:`predict_mid`) is also the filter's prediction for the next
    period (same state, same command), so it is computed once; the others take the Taylor step
    of :func:`predict`, which does not feed back into the filter.

    The scratch is allocated here and every array, the arguments' included, reaches the loop
    (:func:`_run_real_loop`) borrowed (:func:`parawrist._core.loop.borrow`).
    """
    law = with_lag(law, act.lag)  # the guards brake a force lag earlier
    nring = act.latency + 1
    opt_fine = opt.copy()  # the ambiguous steps' solves, as fk_track's
    opt_fine[TOL] = opt[TOL] * 1e-3
    opt_fine[MAX_ITER] = 8.0
    scratch = (np.zeros(STATE_SIZE), q0.copy(), qd0.copy(), np.empty(3), new_ctrl_work(), new_dyn_work(),
               new_dyn_work(), np.zeros((RW_ROWS, 3)), np.empty((NEWTON_WORK_ROWS, 3)), np.empty((NEWTON_WORK_ROWS, 3)),
               np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((nring, 3)), np.zeros((nring, 3)),
               np.zeros((nring, 3)), np.zeros((RW_ROWS, 3)), np.empty((2, 3)), opt_fine)
    status, m = _run_real_loop(borrow(law), borrow(plant), borrow(model), act, borrow(geom), borrow(opt), borrow(qr),
                               borrow(qdr), borrow(qddr), q0, dt, n_sub, borrow(noise), borrow(out), borrow(ext),
                               borrow(scratch))
    keep_alive((law, scratch))
    return status, m


@njit
def _run_real_loop(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, dt, n_sub, noise, out, ext, scratch):
    """The loop of :func:`run_real_loop` (``law`` with the force lag, :func:`parawrist._core.loop.with_lag`).

    ``scratch`` = (controller state, true q, q_dot (from q0, qd0), command, the controller's
    :class:`~parawrist._core.loop.CtrlWork`, the plant's and the estimator model's
    :class:`~parawrist._core.dynamics.DynWork`, the realism rows ``(RW_ROWS, 3)``, two Newton work
    buffers, R, R2 and the previous solution's rotation (3, 3), the ring of readings, the commands of the
    last periods and the model's actuator force at their start ``(latency + 1, 3)``, the model's rows
    ``(RW_ROWS, 3)``, the extrapolation's state (2, 3), the ambiguous steps' Newton options).
    """
    st, qc, vc, tau, cw, ws, wm, rw, W, W2, R, R2, Rp, ring, cmds, fst, rwm, ex, opt_fine = scratch
    n = qr.shape[0]
    lat = act.latency
    nring = lat + 1
    _, b, _ = geometry(geom)
    rp_max = 0.0
    for i in range(3):
        rp_max = max(rp_max, math.sqrt(b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2]))
    xh, vh, g, vg, q_c, v_c, fe = rw[XH], rw[VH], rw[G], rw[VG], rw[QC], rw[VC], rw[FE_ST]
    for j in range(3):
        xh[j] = q0[j]
        vh[j] = 0.0
        g[j] = q0[j]  # the first prediction (at rest; with latency the next ones come from the extrapolation)
        vg[j] = 0.0
    euler_to_matrix(q0[0], q0[1], q0[2], Rp)
    friction = act.lag > 0.0 or act.coulomb > 0.0 or act.viscous > 0.0
    e_lag = math.exp(-dt / act.lag) if act.lag > 0.0 else 0.0
    m_lag = act.lag / dt * (1.0 - e_lag) if act.lag > 0.0 else 0.0  # the mean of exp(-t / T) over a period
    e_half = math.exp(-0.5 * dt / act.lag) if act.lag > 0.0 else 0.0
    h = dt / n_sub
    for k in range(n):
        if not record_state(plant, qc, vc, k, True, out):
            return LEFT_STROKE, k
        if act.estimate:
            slot = ring[k % nring]
            legs = out.legs[k]
            for i in range(3):
                x = legs[i]
                if act.resolution > 0.0:
                    x = act.resolution * math.floor(x / act.resolution + 0.5)
                slot[i] = x + noise[k, i]
            j = k - lat
            for i in range(3):
                ext.readings[k, i] = ring[max(j, 0) % nring, i]
            if lat == 0:  # the prediction of instant k needs the command of period k - 1: now
                predict_mid(model, act, xh, vh, cmds[(j - 1) % nring], fst[(j - 1) % nring], e_half, j < 1, dt, wm,
                            rwm, g, vg)
            # (with latency, g and vg were predicted last period: the first step of its extrapolation)
            ext.flags[k] = estimator_update(act, geom, opt, opt_fine, ring[max(j, 0) % nring], rw, W, W2, R, R2,
                                            Rp, dt, rp_max)
            for i in range(3):
                q_c[i] = xh[i]
                v_c[i] = vh[i]
            for jj in range(j, k):
                if jj == j:  # the filter's next prediction (instant j + 1 under the command of period j)
                    predict_mid(model, act, xh, vh, cmds[jj % nring], fst[jj % nring], e_half, jj < 0, dt, wm, rwm,
                                g, vg)
                    for i in range(3):
                        q_c[i] = g[i]
                        v_c[i] = vg[i]
                else:
                    predict(model, act, q_c, v_c, cmds[jj % nring], fst[jj % nring], m_lag, jj < 0, dt, wm, rwm,
                            ex[0], ex[1])
                    for i in range(3):
                        q_c[i] = ex[0, i]
                        v_c[i] = ex[1, i]
        else:
            for j in range(3):
                q_c[j] = qc[j]
                v_c[j] = vc[j]
        controller_step(law, plant, st, q_c, v_c, qr[k], qdr[k], qddr[k], dt, cw, tau)
        if act.ff:
            reference_legs(law, plant.geo, qr[k], qdr[k], cw)
            ddr = cw.vec[C_DDR]
            for i in range(3):
                tau[i] += act.coulomb * math.tanh(ddr[i] / act.v_eps) + act.viscous * ddr[i]
            if saturate(tau, plant.fmax):
                st[SATURATED] = 1.0
        out.saturated[k] = st[SATURATED] > 0.5
        for i in range(3):  # the model's actuator: the command and the lag's state at the period's start
            cmds[k % nring, i] = tau[i]
            fst[k % nring, i] = fe[i] if act.lag > 0.0 else tau[i]
            fe[i] = tau[i] + (fe[i] - tau[i]) * e_lag
        if friction:
            rk4_real(plant, act, qc, vc, tau, h, n_sub, ws, rw)
        else:
            rk4_step(plant, qc, vc, tau, h, n_sub, ws)
        if not finite(qc, vc):
            return DIVERGED, k
        for i in range(3):
            out.command[k, i] = tau[i]
            out.tau[k, i] = ws.vec[TAU_MEAN_, i]
            ext.q_est[k, i] = q_c[i]
            ext.qd_est[k, i] = v_c[i]
            ext.friction[k, i] = rw[FR_MEAN, i] if friction else 0.0
    if not record_state(plant, qc, vc, n, True, out):
        return LEFT_STROKE, n
    return OK, n
