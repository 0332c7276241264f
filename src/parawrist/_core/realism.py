"""The closed loop of a real device: encoders, an estimator, latency, force lag and friction (internal).

:func:`run_real_loop` is :func:`parawrist._core.loop.run_loop` with the conventions' "Sensing and
actuation realism" between the stages (the ideal loop stays :func:`~parawrist._core.loop.run_loop`,
untouched, so the ideal runs are bit-identical):

1. **sensing** (``Act.estimate``): the true leg lengths of the control instant, quantised to
   ``resolution`` and plus the white noise row of that period (drawn in Python, seeded), enter a
   ring buffer; the reading of ``latency`` periods before reaches the estimator;
2. **estimation** (:func:`predict_filter`, :func:`estimator_update`, :func:`predict`): the
   model's prediction of the reading's instant (the nominal plant under the known commands: one RK4
   step next to the fold, a midpoint step elsewhere),
   forward kinematics of the reading by the compiled Newton on SO(3) started from it, heeding
   the other assembly mode near singular poses (as :func:`parawrist._core.newton.fk_track`),
   then an alpha-beta correction of the angles and rates, weighted by what the legs observe;
   the controller gets the estimate carried on over the latency (docs/realism.md); the branch
   monitor (:func:`branch_monitor`) weighs the other assembly mode against the estimate and
   switches to it when the estimate's mode does not explain the readings;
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
    monitor : bool, run the branch monitor (:func:`branch_monitor`; default on)
    gyro : bool, a rate gyro on the platform feeds the branch monitor (its noise in columns 3-5 of the
    loop's ``noise``) ; gyro_noise : rad/s, its RMS white noise per reading (the monitor's cost scale)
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
    monitor: bool = True
    gyro: bool = False
    gyro_noise: float = 0.0


class RealTrace(NamedTuple):
    """What a real run records beyond :class:`parawrist._core.sim.Trace`, per period (n rows):
    ``q_est``, ``qd_est`` (n, 3) rad, rad/s the state the controller saw; ``friction`` (n, 3) N the
    mean friction force of each leg; ``readings`` (n, 3) m the encoder reading the estimator got;
    ``flags`` (n,) int8: bit 0 (``AMBIGUOUS``) the FK step was ambiguous, bit 1 (``REJECTED``) its
    solution was rejected (not converged, or a jump beyond ``max_jump``), bit 2 (``BRANCH_SWITCH``)
    the estimate switched to the other assembly mode, bit 3 (``BRANCH_ERROR``) the branch monitor
    found the estimate's mode wrong (:func:`branch_monitor`), bit 4 (``OTHER_MODE``) the step solved
    the other mode too, bit 5 (``FOLD_ZONE``) the prediction was next to the fold (the next one is
    an RK4 step, :func:`predict_filter`); ``branch_evidence`` (n,) the monitor's evidence against the
    estimate's mode in the period, ``S_est / (BRANCH_RATIO S_other + BRANCH_MARGIN)`` (its cost sums,
    before a switch; above 1 the other mode wins, if it is consistent; 0 while it holds no other
    hypothesis)."""

    q_est: np.ndarray
    qd_est: np.ndarray
    friction: np.ndarray
    readings: np.ndarray
    flags: np.ndarray
    branch_evidence: np.ndarray


#: Bits of :attr:`RealTrace.flags`.
AMBIGUOUS, REJECTED, BRANCH_SWITCH, BRANCH_ERROR, OTHER_MODE, FOLD_ZONE = 1, 2, 4, 8, 16, 32

#: The fold's neighbourhood where the filter predicts by RK4 (:func:`predict_filter`): the lower bound
#: ``2 |det J_q| / |J_q|_F^2`` on the prediction's smallest singular value below this many times
#: ``trust_sv`` (0.03 m/rad at the default; the sentry's poses away from the singular set have
#: 0.05-0.17 m/rad, the lingering next to the fold off its start 1e-4-2e-2).
FOLD_ZONE_K = 3.0


def new_real_trace(n: int) -> RealTrace:
    """A zeroed :class:`RealTrace` for ``n`` control periods."""
    return RealTrace(np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, dtype=np.int8),
                     np.zeros(n))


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
def predict_rk4(model, act, x, v, cmd, f0, at_rest, dt, ws, rwm, xo, vo):
    """The filter's prediction over one control period: ``(x, v)`` (rad, rad/s) -> ``(xo, vo)`` by one
    RK4 step of the model (:func:`rk4_real`: the force lag from ``f0`` (3,) N towards the command
    ``cmd`` (3,) N, solved exactly at the stage times, and the nominal friction), the plant's own
    discretisation of the same dynamics.  ``at_rest``: before the start, the device waits at rest.

    Four model evaluations: the midpoint rule (two) lost the assembly mode on the sentry's first
    slew off its singular start.  There the legs do not observe the fold's null direction, and with
    friction a step of ``h coulomb / (v_eps m) = 0.86`` of the regularised Coulomb slope (stiff) the
    midpoint's error carried the estimate across the fold while the plant lingered next to it
    (computed torque, static target at 20 m, -90..-40 deg: 6 of 10 runs ended on the mirror mode).
    ``ws``, ``rwm`` scratch (``rwm[F_ST]`` the lag state, overwritten)."""
    for j in range(3):
        xo[j] = x[j]
        vo[j] = v[j]
    if at_rest:
        return
    for j in range(3):
        rwm[F_ST, j] = f0[j]
    rk4_real(model, act, xo, vo, cmd, dt, 1, ws, rwm)


@njit
def predict_mid(model, act, x, v, cmd, f0, e_half, at_rest, dt, ws, rwm, xo, vo):
    """:func:`predict` by the midpoint rule (two model evaluations): ``a0`` at ``(x, v)`` under the
    actuator force ``f0``, then ``a_m`` at the midpoint ``(x + v dt / 2, v + a0 dt / 2)`` under the
    lagged force at ``dt / 2``, ``cmd + (f0 - cmd) e_half``; ``xo = x + (v + a0 dt / 2) dt``,
    ``vo = v + a_m dt``.  Second order: the filter's prediction away from the fold, where the legs
    observe every direction and correct its error (:func:`predict_filter`)."""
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
def predict_filter(model, act, x, v, cmd, f0, e_half, at_rest, dt, ws, rwm, xo, vo, near):
    """The filter's prediction over one period: :func:`predict_rk4` next to the fold (``near``: the
    last update's ``FOLD_ZONE``), where the legs do not observe the null direction and the
    prediction alone carries the estimate across or along it; :func:`predict_mid` elsewhere, half
    the model evaluations, its error observed and corrected by the legs."""
    if near:
        predict_rk4(model, act, x, v, cmd, f0, at_rest, dt, ws, rwm, xo, vo)
    else:
        predict_mid(model, act, x, v, cmd, f0, e_half, at_rest, dt, ws, rwm, xo, vo)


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
    zone = 2.0 * abs(det) / fro < FOLD_ZONE_K * act.trust_sv
    mu2 = act.trust_sv * act.trust_sv
    for i in range(3):
        for k in range(3):
            A[i, k] = Jq[0, i] * Jq[0, k] + Jq[1, i] * Jq[1, k] + Jq[2, i] * Jq[2, k]
            B[i, k] = A[i, k]
        B[i, i] += mu2
    # forward kinematics of the reading from the prediction
    ok, it, res = newton_so3(R, reading, geom, opt, W)
    flags = FOLD_ZONE if zone else 0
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
                    flags |= OTHER_MODE
                    if e2 < e1:
                        for j in range(3):  # keep the nearer one in qm, the other in q2
                            qm[j], q2[j] = q2[j], qm[j]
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
    alpha_beta_correct(act, ok and not near_fold and not flags & AMBIGUOUS, qm, g, vg, reading, dg, Jq, A, B, r, y,
                       rwt, dt, xh, vh)
    return flags


@njit
def alpha_beta_correct(act, use_fk, qm, g, vg, reading, dg, Jq, A, B, r, y, rwt, dt, xo, vo):
    """The alpha-beta correction of a filter from its prediction ``(g, vg)`` (rad, rad/s) into
    ``(xo, vo)``: ``xo = g + alpha r_w``, ``vo = vg + beta r_w / dt`` (``act.alpha``, ``act.beta``,
    the control period ``dt`` s), the innovation weighted by what the legs observe,
    ``r_w = B^-1 y`` with ``B = J_q^T J_q + trust_sv^2 I`` (3, 3).

    ``use_fk`` (a good FK solution ``qm`` (3,) rad away from the fold): ``y = A (qm - g)``, ``A =
    J_q^T J_q`` (3, 3); else (near the fold, or a doubtful solve) the damped Newton step of the legs
    from the prediction, ``y = J_q^T (reading - dg)`` (``reading``, ``dg`` the predicted legs (3,) m,
    ``Jq`` (3, 3) m/rad), which keeps the prediction's branch.  The one correction of the estimate
    (:func:`estimator_update`) and of the branch monitor's other hypothesis (:func:`_shadow_update`);
    ``r``, ``y``, ``rwt`` (3,) scratch (``rwt`` ends as ``r_w``).
    """
    if use_fk:
        for i in range(3):
            r[i] = qm[i] - g[i]
        for i in range(3):
            y[i] = A[i, 0] * r[0] + A[i, 1] * r[1] + A[i, 2] * r[2]
    else:
        for i in range(3):
            r[i] = reading[i] - dg[i]
        for i in range(3):
            y[i] = Jq[0, i] * r[0] + Jq[1, i] * r[1] + Jq[2, i] * r[2]
    solve3(B, y, rwt)
    for j in range(3):
        xo[j] = g[j] + act.alpha * rwt[j]
        vo[j] = vg[j] + act.beta * rwt[j] / dt


#: Rows of the branch monitor's scratch ``(SH_ROWS, 3)``: the other hypothesis' filter state xs, vs,
#: its prediction gs, vgs, its FK solution qs, the fold's null direction, a spare row.
XS, VS, GS, VGS, QS, NUL, SPARE = range(7)
SH_ROWS = 7
#: Entries of the monitor's scalars ``(BS_SIZE,)``: another hypothesis is held (1.0); the discounted
#: sums of the estimate's and the other hypothesis' leg-innovation costs; periods since the last
#: ambiguous step; the running mean of the estimate's cost; periods since the last reflection seed;
#: the costs of the period; the recent mean of the other's cost; the period's evidence (RealTrace);
#: periods the other hypothesis has been held since its seed (or the last switch).
(B_ACTIVE, B_SUM_EST, B_SUM_OTHER, B_QUIET, B_NIS, B_SEEDED, B_COST_EST, B_COST_OTHER, B_MEAN_OTHER, B_EVIDENCE,
 B_HELD) = range(11)
BS_SIZE = 11

#: m, the scale of a leg innovation (reading - predicted legs) in the monitor's costs
#: ``c = |e|^2 / BRANCH_SCALE^2``: about five times the encoders' 0.42 um RMS error, so a period on
#: the right mode costs ~0.2 at rest, and the other mode 5-15 in the periods where the two separate
#: (0.5-1 deg off the fold, measured on the issue's case).
BRANCH_SCALE = 2e-6
#: Largest cost of one period (20 um of innovation): a friction reversal spikes the innovation of
#: both hypotheses alike; one period never decides.
BRANCH_COST_CLIP = 100.0
#: Discount of the cost sums per period (memory ~0.1 s): the evidence of the last slew decides.
BRANCH_FORGET = 0.99
#: The other hypothesis wins -- the estimate is on the wrong mode (``BRANCH_ERROR``) and switches
#: (``BRANCH_SWITCH``) -- when the estimate's cost sum exceeds ``BRANCH_RATIO`` times the other's
#: plus ``BRANCH_MARGIN``: the generalised likelihood ratio of two Gaussian innovation sequences of
#: an unknown common variance is ``(3 N / 2) log(S_est / S_other)``, so a ratio, not a difference,
#: is what a model error common to both hypotheses (a mass error of +-20 % makes both innovations
#: 100 um alike far from the fold) leaves alone; the margin (the noise sum of ~250 periods at rest)
#: keeps two noise-level sums from deciding.
BRANCH_RATIO = 4.0
BRANCH_MARGIN = 50.0
#: Without a gyro the legs' evidence is the model's: the other hypothesis wins only while it
#: explains the readings to the encoders' noise, its recent mean cost (memory ``1 / (1 -
#: BRANCH_RECENT)`` periods) below ``BRANCH_CONSISTENT`` (the noise alone costs 0.13, three
#: quantised and noisy legs of 0.42 um RMS over 2 um): a model error (a mass error of 20 %) leaves
#: neither hypothesis there, and the right one no better than the mirror.
BRANCH_RECENT = 0.9
BRANCH_CONSISTENT = 0.5
#: Fewest periods the other hypothesis is held (since its seed, or since a switch) before it may win:
#: seeded from the readings, it fits them by construction for its first periods, so its evidence is
#: not yet the dynamics'.  The wrong branch is found after 233-263 periods of evidence (test_branch's
#: plants started on the mirror near the fold, pid and computed torque); the false switch of issue 18
#: (computed torque on Tab. 2 with a 20 % heavier plant, seed 2: the estimate 0.9 deg behind the plant
#: next to the fold, its cost clipped) came 1 period after a seed by reflection, and sent the run 110
#: deg off, never acquiring.
BRANCH_MIN_HOLD = 20
#: The same without a gyro, where the legs alone judge: next to the fold both hypotheses fit the legs
#: to noise, and a model error (a 20 % heavier plant) drifts the estimate along the fold's null
#: direction; Tab. 2 walking, kinematic, +20 % mass, seed 6 (issue 18): the estimate 0.35 deg off in
#: yaw, its evidence rose 0.22 -> 0.62 in 20 periods after a reseed and it switched at 0.357 s onto
#: the mirror (never acquired).  100 periods: the true detections without a gyro come after 233-263.
BRANCH_MIN_HOLD_LEGS = 100
#: The other hypothesis is dropped once it explains the legs no better than the estimate and no
#: step has been ambiguous for this many periods (it is seeded again at the next ambiguous step).
BRANCH_QUIET = 200
#: rad, two FK solutions nearer than this are one mode (the hypotheses merged).
BRANCH_MERGE = 1e-7
#: rad (10 deg): without a gyro, a seed by reflection is kept only this near the estimate (next to
#: the fold).  The legs' dynamics tell the modes apart while they separate off the fold (a plant
#: started on the mirror 0.06 deg off the fold is found 12-70 deg apart, 0.24-0.27 s into the
#: slew, the evidence gathered while they separated); far from it the modes' leg-space dynamics are
#: alike (a plant started on the mirror at yaw -60 deg against +60: the mirror's leg innovations
#: during a slew are the encoders' noise, 0.9 um RMS) and a model error would decide instead (a
#: 20 % heavier plant running Tab. 2: a mirror seeded 68 deg away explained the legs better).
BRANCH_SEED_NEAR = 0.17
#: The running mean (memory ``1 / (1 - BRANCH_NIS_KEEP)`` periods) of the estimate's cost above
#: which, with no other hypothesis held, the monitor looks for another mode (a seed by reflection,
#: at most every ``BRANCH_QUIET`` periods): the readings are not what the estimate's dynamics
#: predict (an 11 um leg innovation, 5 times the right mode's during the battery's slews), or with
#: a gyro the platform does not turn as the estimate says (a rate error of 0.11 rad/s).
BRANCH_NIS_KEEP = 0.98
BRANCH_NIS_ALARM = 30.0
#: The gyro's cost scale in units of its noise (as ``BRANCH_SCALE`` is about five times the encoders'):
#: a hypothesis' rate error of 5 gyro-noise RMS costs 1, as a 2 um leg innovation does.
BRANCH_GYRO_K = 5.0
#: The gyro's largest cost of one period (a rate error of 2 rad/s at the default noise): the gyro has
#: no model error to clip, only the wrong mode's rates to keep finite.
BRANCH_GYRO_CLIP = 1e4


@njit
def _euler_jacobian(q, R, a, b, p, J, E, Jq, dq):
    """Legs ``dq`` (3,) m and the Euler-rate Jacobian ``Jq = J E`` (3, 3) m/rad at ``q``; returns
    the lower bound ``2 |det Jq| / |Jq|_F^2`` on its smallest singular value (m/rad)."""
    euler_to_matrix(q[0], q[1], q[2], R)
    leg_jacobian(R, a, b, p, J, dq)
    euler_rate(q, E)
    fro = 0.0
    for i in range(3):
        for k in range(3):
            Jq[i, k] = J[i, 0] * E[0, k] + J[i, 1] * E[1, k] + J[i, 2] * E[2, k]
            fro += Jq[i, k] * Jq[i, k]
    return 2.0 * abs(det3(Jq)) / fro if fro > 0.0 else 0.0


@njit
def _null_direction(Jq, n):
    """The (near-)null direction of ``Jq`` (3, 3) into ``n`` (3,), unit: the largest column of its
    adjugate (``Jq adj(Jq) = det(Jq) I``); returns False if ``Jq`` has rank below 2."""
    best = -1.0
    for j in range(3):
        j1, j2 = (j + 1) % 3, (j + 2) % 3
        # column j of adj(Jq): the cross product of rows j1 and j2 of Jq... of Jq^T's columns
        c0 = Jq[j1, 1] * Jq[j2, 2] - Jq[j1, 2] * Jq[j2, 1]
        c1 = Jq[j1, 2] * Jq[j2, 0] - Jq[j1, 0] * Jq[j2, 2]
        c2 = Jq[j1, 0] * Jq[j2, 1] - Jq[j1, 1] * Jq[j2, 0]
        nn = c0 * c0 + c1 * c1 + c2 * c2
        if nn > best:
            best = nn
            n[0], n[1], n[2] = c0, c1, c2
    if not best > 0.0:
        return False
    s = 1.0 / math.sqrt(best)
    for i in range(3):
        n[i] *= s
    return True


@njit
def _seed_mirror(rw, W2, sh, Rs):
    """The other hypothesis from an ambiguous step's two solutions (``rw[QM]`` the estimate's,
    ``rw[Q2]`` the other mode): the filter state moved by their difference, its rate reflected
    across the fold (about the null direction ``n`` of the prediction's ``Jq``, ``W2[3:6]``:
    ``vs = vh - 2 (n . vh) n``, the same leg speeds to first order)."""
    xh, vh, qm, q2 = rw[XH], rw[VH], rw[QM], rw[Q2]
    xs, vs, n = sh[XS], sh[VS], sh[NUL]
    if not _null_direction(W2[3:6], n):
        return False
    dot = n[0] * vh[0] + n[1] * vh[1] + n[2] * vh[2]
    for i in range(3):
        xs[i] = xh[i] + (q2[i] - qm[i])
        vs[i] = vh[i] - 2.0 * dot * n[i]
    euler_to_matrix(q2[0], q2[1], q2[2], Rs)
    return True


@njit
def _seed_reflection(act, geom, opt, reading, rw, W2, Rp, sh, Rs, R3, W3, V):
    """The other hypothesis far from the fold: Newton for the reading from the reflected pose
    ``(-roll, pitch, -yaw)`` of the estimate (the mirror mode of a ``delta = 0`` wrist; another
    design may find none), kept if it converges to a pose distinct from the estimate's, with the
    rates of the estimate's leg speeds, ``vs = Jq(xs)^-1 Jq(xh) vh``."""
    a, b, p = geometry(geom)
    xh, vh = rw[XH], rw[VH]
    xs, vs, tmp = sh[XS], sh[VS], sh[SPARE]
    E, Jq, y = V[0:3], V[3:6], V[13]
    euler_to_matrix(-xh[0], xh[1], -xh[2], R3)
    ok, it, res = newton_so3(R3, reading, geom, opt, W3)
    if not ok or _angle_bound(R3, Rp) < 1e-3:
        return False
    matrix_to_euler(R3, -xh[0], -xh[2], xs)
    _euler_jacobian(xh, Rs, a, b, p, W3[4:7], E, Jq, tmp)
    for i in range(3):
        y[i] = Jq[i, 0] * vh[0] + Jq[i, 1] * vh[1] + Jq[i, 2] * vh[2]
    _euler_jacobian(xs, Rs, a, b, p, W3[4:7], E, Jq, tmp)
    if solve3(Jq, y, vs) == 0.0:
        return False
    for i in range(3):
        for j in range(3):
            Rs[i, j] = R3[i, j]
    return True


@njit
def _shadow_update(act, geom, opt, reading, flags, rw, Rp, sh, Rs, R3, W3, V, dt):
    """The measurement update of the other hypothesis from its prediction ``sh[GS]``, ``sh[VGS]``
    (:func:`estimator_update`'s filter on its own mode); returns its normalised leg-innovation
    cost, or -1.0 if it merged with the estimate (the same mode).

    At a step where the estimator solved both modes (``OTHER_MODE``) it takes the one nearer its
    prediction -- the estimate's one is a merge; otherwise Newton from its prediction."""
    a, b, p = geometry(geom)
    gs, vgs, qs, xs, vs = sh[GS], sh[VGS], sh[QS], sh[XS], sh[VS]
    E, Jq, A, B = V[0:3], V[3:6], V[6:9], V[9:12]
    r, y, rwt, dgs = V[12], V[13], V[14], V[15]
    qm, q2 = rw[QM], rw[Q2]
    sv = _euler_jacobian(gs, R3, a, b, p, W3[4:7], E, Jq, dgs)
    near_fold = sv < act.trust_sv
    cost = 0.0
    for i in range(3):
        e = reading[i] - dgs[i]
        cost += e * e
    cost /= BRANCH_SCALE * BRANCH_SCALE
    mu2 = act.trust_sv * act.trust_sv
    for i in range(3):
        for k in range(3):
            A[i, k] = Jq[0, i] * Jq[0, k] + Jq[1, i] * Jq[1, k] + Jq[2, i] * Jq[2, k]
            B[i, k] = A[i, k]
        B[i, i] += mu2
    use_fk = False
    if flags & OTHER_MODE:
        e1 = 0.0
        e2 = 0.0
        for j in range(3):
            e1 += (qm[j] - gs[j]) ** 2
            e2 += (q2[j] - gs[j]) ** 2
        if e1 <= e2:
            return -1.0
        for j in range(3):
            qs[j] = q2[j]
        euler_to_matrix(q2[0], q2[1], q2[2], Rs)
    else:
        ok, it, res = newton_so3(R3, reading, geom, opt, W3)
        if ok:
            matrix_to_euler(R3, gs[0], gs[2], qs)
            if _angle_bound(R3, Rp) < BRANCH_MERGE:
                return -1.0
            jump = max(abs(qs[0] - gs[0]), abs(qs[1] - gs[1]), abs(qs[2] - gs[2]))
            ok = jump <= act.max_jump
        if ok:
            for i in range(3):
                for j in range(3):
                    Rs[i, j] = R3[i, j]
        use_fk = ok and not near_fold
    alpha_beta_correct(act, use_fk, qs, gs, vgs, reading, dgs, Jq, A, B, r, y, rwt, dt, xs, vs)
    return cost


@njit
def body_rate(q, qd, R, E, w, out):
    """The platform's angular velocity in its own frame, ``R^T E(q) q_dot`` (rad/s) into ``out`` (3,),
    at ``q``, ``qd`` (rad, rad/s): what a rate gyro on the platform measures.  ``R``, ``E`` (3, 3), ``w``
    (3,) scratch."""
    euler_to_matrix(q[0], q[1], q[2], R)
    euler_rate(q, E)
    for i in range(3):
        w[i] = E[i, 0] * qd[0] + E[i, 1] * qd[1] + E[i, 2] * qd[2]
    for i in range(3):
        out[i] = R[0, i] * w[0] + R[1, i] * w[1] + R[2, i] * w[2]


@njit
def _gyro_cost(act, q, qd, gyro, R, E, w, wb):
    """The normalised gyro innovation of a hypothesis at ``(q, qd)``: ``|gyro - body_rate|^2 /
    (BRANCH_GYRO_K gyro_noise)^2``."""
    body_rate(q, qd, R, E, w, wb)
    c = 0.0
    for i in range(3):
        e = gyro[i] - wb[i]
        c += e * e
    sc = BRANCH_GYRO_K * act.gyro_noise
    return c / (sc * sc)


@njit
def branch_monitor(act, geom, opt, reading, gyro, flags, rw, W2, Rp, sh, bs, Rs, R3, W3, V, GW, dt):
    """The branch monitor after :func:`estimator_update`: returns the ``BRANCH_*`` flags of the period.

    The assembly mode is what the legs cannot tell near the fold: there both modes fit the reading,
    and which side the plant leaves to is decided by its dynamics.  The monitor keeps the other
    hypothesis as a second filter on the other mode (``sh``: seeded at a step that solved both modes,
    from the other solution with its rate reflected across the fold, :func:`_seed_mirror`; predicted
    by the model under the same known commands, :func:`predict_rk4`; updated by FK on its own mode,
    :func:`_shadow_update`) and weighs the two by their innovations: without a gyro the legs',
    ``c = |reading - d(g)|^2 / BRANCH_SCALE^2`` (the mirror mode predicts other leg accelerations
    for the same forces), with one the gyro's, ``|gyro - body_rate(g)|^2 / (BRANCH_GYRO_K
    gyro_noise)^2`` (the modes turn the platform the opposite way), each clipped per period.  When
    the estimate's discounted cost sum exceeds ``BRANCH_RATIO`` times the other's plus
    ``BRANCH_MARGIN`` -- and, without a gyro, the other's recent mean cost is at the encoders' noise
    (below ``BRANCH_CONSISTENT``: a model error leaves neither there), and the other has been held
    for more than ``BRANCH_MIN_HOLD`` periods with a gyro, ``BRANCH_MIN_HOLD_LEGS`` without, since its seed or the last switch (seeded from the
    readings, it fits them at first by construction) -- the estimate is on the
    wrong mode: it swaps with the other hypothesis (``BRANCH_ERROR | BRANCH_SWITCH``).  The other
    hypothesis is dropped when it merges with the estimate, or when it explains the readings no
    better and no step has been ambiguous for ``BRANCH_QUIET`` periods.  With none held, a running
    mean of the estimate's cost above ``BRANCH_NIS_ALARM`` (the readings are not what its dynamics
    predict: a start on the wrong mode) seeds one by reflection (:func:`_seed_reflection`), without
    a gyro only within ``BRANCH_SEED_NEAR`` of the estimate (far from the fold the legs cannot tell
    the modes apart).

    ``reading`` (3,) m and ``gyro`` (3,) rad/s of the reading's instant; ``flags`` the estimator's
    of the period; ``bs`` (BS_SIZE,) the monitor's scalars; ``Rs`` the other hypothesis' last
    solution (3, 3); ``R3``, ``W3``, ``V``, ``GW`` scratch.
    """
    dg = W2[15]
    cm = 0.0
    for i in range(3):
        e = reading[i] - dg[i]
        cm += e * e
    cm /= BRANCH_SCALE * BRANCH_SCALE
    if act.gyro:  # the gyro sees the platform's rotation itself, whatever the model's errors
        cm = min(_gyro_cost(act, rw[G], rw[VG], gyro, GW[0:3], GW[3:6], GW[6], GW[7]), BRANCH_GYRO_CLIP)
    else:
        cm = min(cm, BRANCH_COST_CLIP)
    bs[B_COST_EST] = cm
    bs[B_COST_OTHER] = -1.0
    bs[B_NIS] = BRANCH_NIS_KEEP * bs[B_NIS] + (1.0 - BRANCH_NIS_KEEP) * cm
    bs[B_SEEDED] += 1.0
    if flags & AMBIGUOUS:
        bs[B_QUIET] = 0.0
    else:
        bs[B_QUIET] += 1.0
    out = 0
    bs[B_EVIDENCE] = 0.0
    active = bs[B_ACTIVE] > 0.5
    if active:
        cs = _shadow_update(act, geom, opt, reading, flags, rw, Rp, sh, Rs, R3, W3, V, dt)
        if cs < 0.0:
            active = False
        else:
            if act.gyro:
                cs = min(_gyro_cost(act, sh[GS], sh[VGS], gyro, GW[0:3], GW[3:6], GW[6], GW[7]), BRANCH_GYRO_CLIP)
            else:
                cs = min(cs, BRANCH_COST_CLIP)
            bs[B_COST_OTHER] = cs
            bs[B_SUM_EST] = BRANCH_FORGET * bs[B_SUM_EST] + cm
            bs[B_SUM_OTHER] = BRANCH_FORGET * bs[B_SUM_OTHER] + cs
            bs[B_MEAN_OTHER] = BRANCH_RECENT * bs[B_MEAN_OTHER] + (1.0 - BRANCH_RECENT) * cs
            bs[B_EVIDENCE] = bs[B_SUM_EST] / (BRANCH_RATIO * bs[B_SUM_OTHER] + BRANCH_MARGIN)
            bs[B_HELD] += 1.0
            if (bs[B_SUM_EST] > BRANCH_RATIO * bs[B_SUM_OTHER] + BRANCH_MARGIN
                    and (act.gyro or bs[B_MEAN_OTHER] < BRANCH_CONSISTENT)
                    and bs[B_HELD] > (BRANCH_MIN_HOLD if act.gyro else BRANCH_MIN_HOLD_LEGS)):
                xh, vh = rw[XH], rw[VH]
                xs, vs = sh[XS], sh[VS]
                for i in range(3):
                    xh[i], xs[i] = xs[i], xh[i]
                    vh[i], vs[i] = vs[i], vh[i]
                    for j in range(3):
                        Rp[i, j], Rs[i, j] = Rs[i, j], Rp[i, j]
                bs[B_SUM_EST], bs[B_SUM_OTHER] = bs[B_SUM_OTHER], bs[B_SUM_EST]
                bs[B_NIS] = 0.0
                bs[B_HELD] = 0.0
                out |= BRANCH_ERROR | BRANCH_SWITCH
            elif bs[B_SUM_OTHER] >= bs[B_SUM_EST] and bs[B_QUIET] > BRANCH_QUIET:
                active = False
    if not active and flags & OTHER_MODE:
        active = _seed_mirror(rw, W2, sh, Rs)
        bs[B_SUM_EST] = bs[B_SUM_OTHER] = bs[B_HELD] = 0.0
        bs[B_MEAN_OTHER] = BRANCH_CONSISTENT
    if (not active and bs[B_NIS] > BRANCH_NIS_ALARM and bs[B_SEEDED] > BRANCH_QUIET
            and not flags & (AMBIGUOUS | REJECTED)):
        bs[B_SEEDED] = 0.0
        active = _seed_reflection(act, geom, opt, reading, rw, W2, Rp, sh, Rs, R3, W3, V)
        if active and not act.gyro and _angle_bound(Rs, Rp) > BRANCH_SEED_NEAR:
            active = False  # without a gyro, a mode far from the estimate's cannot be told apart
        bs[B_SUM_EST] = bs[B_SUM_OTHER] = bs[B_HELD] = 0.0
        bs[B_MEAN_OTHER] = BRANCH_CONSISTENT
    bs[B_ACTIVE] = 1.0 if active else 0.0
    return out


@njit
def run_real_loop(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, qd0, dt, n_sub, noise, out, ext):
    """The closed loop of a real device (module docstring) over the reference ``qr, qdr, qddr`` (n, 3).

    From the true state ``(q0, qd0)``, control period ``dt`` (s) with ``n_sub`` RK4 steps per
    period; ``model`` the estimator's :class:`~parawrist._core.dynamics.Plant` (the nominal one);
    ``noise`` (n, 3) m the encoder noise of each period (zeros without it; with ``act.gyro`` (n, 6),
    the gyro's noise, rad/s, in columns 3-5); ``geom`` and ``opt``
    the design's geometry pack and the estimator's Newton options.  Fills ``out`` (the true
    states, the commands, the mean applied actuator forces) and ``ext`` (:class:`RealTrace`) and
    returns ``(status, m)`` as :func:`parawrist._core.loop.run_loop`.

    The estimator at period ``k`` gets the reading of instant ``j = k - latency`` (before the start:
    the first reading, the device waiting at rest at ``q0``).  It predicts its state from instant
    ``j - 1`` to ``j`` with its model under the command of period ``j - 1`` (:func:`predict_filter`;
    the force lag and the friction nominal), corrects it
    with the reading (:func:`estimator_update`; then, with ``act.monitor``, the branch monitor,
    :func:`branch_monitor`, may switch it to the other mode), and predicts it on to instant ``k`` over the
    ``latency`` periods whose commands it knows: that is the state the controller gets.  The
    first of those steps (:func:`predict_filter`) is also the filter's prediction for the next
    period (same state, same command), so it is computed once; the others take the Taylor step
    of :func:`predict`, which does not feed back into the filter.

    The estimator starts at the plant's ``q0`` (:func:`run_real_loop_from`: another start).
    """
    return run_real_loop_from(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, qd0, q0, dt, n_sub, noise, out, ext)


@njit
def run_real_loop_from(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, qd0, qe0, dt, n_sub, noise, out, ext):
    """:func:`run_real_loop` with the estimator started at ``qe0`` (3,) rad, at rest, the plant at ``(q0, qd0)``
    (a device whose estimate starts on another assembly mode than the plant: the branch monitor's test).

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
    monitor = (np.zeros((SH_ROWS, 3)), np.zeros(BS_SIZE), np.eye(3), np.empty((3, 3)),
               np.empty((NEWTON_WORK_ROWS, 3)), np.zeros((16, 3)), np.zeros((8, 3)), np.zeros((nring, 3)))
    status, m = _run_real_loop(borrow(law), borrow(plant), borrow(model), act, borrow(geom), borrow(opt), borrow(qr),
                               borrow(qdr), borrow(qddr), qe0, dt, n_sub, borrow(noise), borrow(out), borrow(ext),
                               borrow(scratch), borrow(monitor))
    keep_alive((law, scratch, monitor))
    return status, m


@njit
def _run_real_loop(law, plant, model, act, geom, opt, qr, qdr, qddr, q0, dt, n_sub, noise, out, ext, scratch, mon):
    """The loop of :func:`run_real_loop` (``law`` with the force lag, :func:`parawrist._core.loop.with_lag`),
    the estimator started at ``q0`` at rest (the plant's start is in ``scratch``).

    ``scratch`` = (controller state, true q, q_dot (from q0, qd0), command, the controller's
    :class:`~parawrist._core.loop.CtrlWork`, the plant's and the estimator model's
    :class:`~parawrist._core.dynamics.DynWork`, the realism rows ``(RW_ROWS, 3)``, two Newton work
    buffers, R, R2 and the previous solution's rotation (3, 3), the ring of readings, the commands of the
    last periods and the model's actuator force at their start ``(latency + 1, 3)``, the model's rows
    ``(RW_ROWS, 3)``, the extrapolation's state (2, 3), the ambiguous steps' Newton options);
    ``mon`` = the branch monitor's rows ``(SH_ROWS, 3)``, scalars ``(BS_SIZE,)``, the other
    hypothesis' rotation (3, 3), a rotation, a Newton work buffer and 16 scratch rows
    (:func:`branch_monitor`).
    """
    st, qc, vc, tau, cw, ws, wm, rw, W, W2, R, R2, Rp, ring, cmds, fst, rwm, ex, opt_fine = scratch
    sh, bs, Rs, R3, W3, V, GW, gring = mon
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
    near = True  # the start: next to the sentry's singular pose until the first update says otherwise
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
            if act.gyro:  # the gyro's reading of the same instant, through the same latency
                gslot = gring[k % nring]
                body_rate(qc, vc, GW[0:3], GW[3:6], GW[6], gslot)
                for i in range(3):
                    gslot[i] += noise[k, 3 + i]
            j = k - lat
            for i in range(3):
                ext.readings[k, i] = ring[max(j, 0) % nring, i]
            if lat == 0:  # the prediction of instant k needs the command of period k - 1: now
                predict_filter(model, act, xh, vh, cmds[(j - 1) % nring], fst[(j - 1) % nring], e_half, j < 1, dt,
                               wm, rwm, g, vg, near)
            # (with latency, g and vg were predicted last period: the first step of its extrapolation)
            reading = ring[max(j, 0) % nring]
            flags = estimator_update(act, geom, opt, opt_fine, reading, rw, W, W2, R, R2, Rp, dt, rp_max)
            near = (flags & FOLD_ZONE) != 0
            if act.monitor:
                if bs[B_ACTIVE] > 0.5:  # the other hypothesis' prediction, under the same command
                    predict_rk4(model, act, sh[XS], sh[VS], cmds[(j - 1) % nring], fst[(j - 1) % nring], j < 1, dt,
                                wm, rwm, sh[GS], sh[VGS])
                flags |= branch_monitor(act, geom, opt, reading, gring[max(j, 0) % nring], flags, rw, W2, Rp, sh, bs,
                                        Rs, R3, W3, V, GW, dt)
                ext.branch_evidence[k] = bs[B_EVIDENCE]
            ext.flags[k] = flags
            for i in range(3):
                q_c[i] = xh[i]
                v_c[i] = vh[i]
            for jj in range(j, k):
                if jj == j:  # the filter's next prediction (instant j + 1 under the command of period j)
                    predict_filter(model, act, xh, vh, cmds[jj % nring], fst[jj % nring], e_half, jj < 0, dt, wm,
                                   rwm, g, vg, near)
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
