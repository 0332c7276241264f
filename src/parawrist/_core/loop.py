"""Compiled sampled-data controllers and the closed loop (internal).

One control step of every controller kind (:func:`controller_step`) and the whole closed-loop
run (controller + plant, physics sub-steps under a zero-order hold) in one call
(:func:`run_loop`), so a 55 s scenario at 1 kHz costs no Python per step.  The control laws are
documented in :mod:`parawrist.control.controllers`, which builds the :class:`Law` records.

Records: :class:`Law` (constant: kind, gains, fuzzy system, the controller's own model, the stroke
guard's constants), :class:`CtrlWork` (scratch, :func:`new_ctrl_work`) and the controller state, a
float array of :data:`STATE_SIZE`: the integrator ``[0:3]``, the saturation flag ``[SATURATED]``, the previous leg speeds ``[PREV_DD:PREV_DD + 3]``, the stability scale ``[STAB_SCALE]`` and its countdown ``[STAB_COUNT]``.

Every command passes the same safety tail (:func:`controller_step`): the force saturation, the
leg-speed guard and the stroke guard (:func:`stroke_guard`), which brakes a leg before either end
of its stroke from the leg-space dynamics of the pose, whatever the reference.

The loops run on borrowed arrays (:func:`borrow`: no reference counting of the views the kernels
take of their records and scratch blocks, which cost about half of each step), owned by the
function that allocated them (:func:`run_loop`, :func:`parawrist._core.realism.run_real_loop`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar, cast

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..tolerances import (
    BRAKE_FULL,
    GUARD,
    GUARD_BIAS_WEIGHT,
    GUARD_COUPLING_FLOOR,
    GUARD_RETREAT_PERIODS,
    GUARD_SWEEPS,
    GUARD_WATCH_SPEED,
    LEG_ACCEL_DAMPING,
    LEG_SERVO_SPEED,
    MODE_BLEND_FROM,
    MODE_BLEND_TO,
    MODE_SINGULAR_FROM,
    MODE_SINGULAR_TO,
    SPEED_CAP,
    STABILITY_EVERY,
    STABILITY_FLOOR,
    STABILITY_LIMIT,
)
from .dynamics import (
    E_,
    H_,
    J_,
    JDW_,
    M_,
    R_,
    TAU_MEAN_,
    W_,
    Bodies,
    DynWork,
    euler_mass,
    new_dyn_work,
    omega_dynamics,
    omega_state,
    rk4_step,
)
from .fuzzy import FIS_WORK, fis_eval1, fis_eval2
from .jit import njit
from .legs import leg_jacobian
from .sim import DIVERGED, LEFT_STROKE, OK, finite, record_state
from .so3 import det3, euler_rate, euler_rate_dot_times, euler_to_matrix, solve3


def _unowned(context, builder, ty, val):
    """``val`` of numba type ``ty`` with every array in it (through nested tuples) stripped of its
    meminfo and parent: the LLVM side of :func:`borrow`."""
    if isinstance(ty, types.Array):
        ary = context.make_array(ty)(context, builder, value=val)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()
    if isinstance(ty, types.BaseTuple):
        members: Any = ty  # the member types; numba's stubs do not type iterating a tuple type
        out = val
        for i, t in enumerate(members):
            out = builder.insert_value(out, _unowned(context, builder, t, builder.extract_value(val, i)), i)
        return out
    return val


def _borrow(typingctx, x):
    """``x`` (an array, or a record or tuple holding arrays, nested) with its arrays borrowed: the same
    data, shapes and strides, but no reference count (no NRT meminfo).

    Hand-written for speed: numba counts the references to every array view it makes (a row of a
    scratch block, a field of a record, each array argument of a kernel call) with atomic increments
    the refcount pruning pass cannot always remove, and in the closed loops, whose work is a few
    hundred flops per kernel on 3-vectors, those atomics took about half the time.  The reference
    count of a borrowed array (and of every view of it) is a null pointer, which numba skips.
    Borrowed arrays must not outlive their owner: borrow only arrays that stay referenced for as
    long as the borrowed ones are used (a caller's arguments during the call; local ones kept by
    :func:`keep_alive` after the last use), and never return them to Python.  Values are untouched,
    so results are bit-identical.
    """
    def codegen(context, builder, sig, args):
        return _unowned(context, builder, sig.args[0], args[0])

    return x(x), codegen


_T = TypeVar("_T")
#: :func:`_borrow` as numba code calls it, ``borrow(x)`` (typed here for mypy, which sees the typing context too).
borrow = cast(Callable[[_T], _T], intrinsic(_borrow))


@njit
def keep_alive(owners):
    """Nothing: a use of ``owners`` (the arrays that :func:`borrow`'ed ones point into), placed after
    the borrowed ones' last use, so that numba does not release the owners before."""
    return None


#: Controller kinds (:attr:`Law.kind`): ``KINEMATIC`` the fixed-gain leg servo, ``KINEMATIC_SCHEDULED`` the
#: leg servo with gains scheduled on the pose's reflected inertia (leg-space computed torque).
KINEMATIC, PID, FUZZY_PD, FUZZY_SMC, COMPUTED_TORQUE, KINEMATIC_SCHEDULED = 0, 1, 2, 3, 4, 5
#: Entries of :attr:`Law.guard`, the stroke guard's constants: on (1.0) or off (0.0); the margin kept
#: from each end (m); the leg acceleration (m/s^2) below which a pose's braking is never assumed
#: (the trigger of the exact check); the fraction of a leg's own braking authority it plans with; the
#: actuators' force lag (s, 0 in the ideal loop: the realism loop sets it, :func:`with_lag`).
G_ON, G_MARGIN, G_ATRIG, G_FRACTION, G_LAG = range(5)
#: Length of :attr:`Law.guard`.
GUARD_SIZE = 5
#: Length of the controller state: integrator (3), the saturation flag, (with a force lag) the
#: previous step's leg speeds ``[PREV_DD:PREV_DD + 3]``, the PID and fuzzy laws' stability scale and
#: the steps until it is recomputed (:func:`stability_scale`).
STATE_SIZE = 9
#: Indices of the stability scale and its countdown in the state.
STAB_SCALE, STAB_COUNT = 7, 8
#: Index of the previous leg speeds in the state (used only when ``guard[G_LAG] > 0``).
PREV_DD = 4
#: Index of the saturation flag in the state: 0.0, or 1.0 when the last command was limited (the
#: integrators hold), 2.0 when the stroke guard limited it (the integrators may only shrink).
SATURATED = 3
#: :func:`_integrate`'s ``hold`` after a command the stroke guard limited.
UNWIND = 2


class Law(NamedTuple):
    """One controller's constants, every field (3,) per axis (per leg for ``KINEMATIC``) unless noted.

    kind : int, a controller kind above
    kp, kd, ki, i_limit : PID-type gains and integrator clamp (KINEMATIC, PID, COMPUTED_TORQUE)
    lam : sliding-surface slope (FUZZY_SMC)
    x_scale, dx_scale : the fuzzy inputs' saturation points (FUZZY_PD: e, de; FUZZY_SMC: v, unused)
    out_gain : fuzzy output gain (N m)
    damping : float, of the least-squares force map (m/rad)
    fis : packed fuzzy system (:mod:`.fuzzy`; a dummy (1,) when unused)
    model : :class:`parawrist._core.dynamics.Bodies`, the controller's own model (COMPUTED_TORQUE,
        KINEMATIC_SCHEDULED, and the stroke guard of every kind)
    guard : (:data:`GUARD_SIZE`,) the stroke guard's constants (entries ``G_*``)
    kd_eff : (3,) N m s/rad, the derivative gain per Euler angle the stability schedule assumes (PID:
        kd; the fuzzy laws: their slope at zero error); zeros: no schedule (:func:`stability_scale`)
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
    guard: np.ndarray
    kd_eff: np.ndarray


#: Rows of :attr:`CtrlWork.vec`, (3,) each: errors e, e_dot, the generalised force u, leg lengths and
#: speeds (measured d, dd; reference dr, ddr), the temporaries v, ev, f, y of the laws; the scheduled
#: leg servo's leg-acceleration demand al, the reference's angular velocity wr and acceleration wdr
#: and its leg accelerations ddd; the stroke guard's free leg accelerations gb, the bounds ga <= d_ddot <= gb2
#: it allows, end signs gs, watched flags gt, and the applied forces ta within the envelope's flo <= ta <= fhi.
#: With a force lag, ``C_VP`` the leg speeds one lag ahead, ``d_dot + d_ddot T`` (the guards watch them).
(C_E, C_ED, C_U, C_D, C_DD, C_DR, C_DDR, C_V, C_EV, C_F, C_Y, C_AL, C_WR, C_WDR, C_DDD, C_GB, C_GA, C_GB2, C_GS, C_GT,
 C_TA, C_FLO, C_FHI, C_VP) = range(24)
#: Rows of :attr:`CtrlWork.mat`, (3, 3) each: J_q at the state and at the reference, the force map's
#: normal matrix, R, E, J of :func:`jq_and_legs`, and the stroke guard's M^-1 J^T and leg-space
#: inverse inertia Lambda = J M^-1 J^T.
C_JQ, C_JR, C_A, C_R, C_E3, C_J, C_X, C_LAM = range(8)


class CtrlWork(NamedTuple):
    """Scratch of one control step (no allocation in the loop): ``vec`` (24, 3) and ``mat`` (8, 3, 3)
    indexed by the row names above, the fuzzy engine's ``fis_work`` (:data:`FIS_WORK`,) and the
    computed-torque model's :class:`parawrist._core.dynamics.DynWork` ``dyn``."""

    vec: np.ndarray
    mat: np.ndarray
    fis_work: np.ndarray
    dyn: DynWork


@njit
def new_ctrl_work():
    """A fresh :class:`CtrlWork`."""
    return CtrlWork(np.empty((24, 3)), np.empty((8, 3, 3)), np.empty(FIS_WORK), new_dyn_work())


@njit
def with_lag(law, lag):
    """``law`` with its stroke guard told the actuators' force lag ``lag`` (s): a copy (the guard record copied)."""
    g = law.guard.copy()
    g[G_LAG] = lag
    return Law(law.kind, law.kp, law.kd, law.ki, law.i_limit, law.lam, law.x_scale, law.dx_scale, law.out_gain,
               law.damping, law.fis, law.model, g, law.kd_eff)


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
def orthogonality(J, det):
    """``|det J| / (|j_1| |j_2| |j_3|)`` in [0, 1] of the Jacobian rows ``j_i`` with determinant ``det``:
    0 on the singular set, 1 when the rows are orthogonal (a scale-free distance from singularity)."""
    n = 1.0
    for i in range(3):
        n *= np.sqrt(J[i, 0] * J[i, 0] + J[i, 1] * J[i, 1] + J[i, 2] * J[i, 2])
    return abs(det) / n if n > 0.0 else 0.0


@njit
def leg_accel_bias(geo, R, w, d, dd, out):
    """Leg accelerations at zero angular acceleration, ``out = J_dot w`` (3,) m/s^2.

    At rotation ``R``, angular velocity ``w`` (3,) rad/s, leg lengths ``d`` and speeds ``dd``:
    ``d_ddot_i = s_i . (w x (w x b_i)) + (|w x b_i|^2 - d_dot_i^2) / d_i`` (the second derivative of
    ``|p + R b_i - a_i|`` with ``w_dot = 0``), so that ``d_ddot = J w_dot + J_dot w``.
    """
    a, b, p = geo.a, geo.b, geo.p
    for i in range(3):
        bx = R[0, 0] * b[i, 0] + R[0, 1] * b[i, 1] + R[0, 2] * b[i, 2]
        by = R[1, 0] * b[i, 0] + R[1, 1] * b[i, 1] + R[1, 2] * b[i, 2]
        bz = R[2, 0] * b[i, 0] + R[2, 1] * b[i, 1] + R[2, 2] * b[i, 2]
        di = d[i]
        s0 = (p[0] + bx - a[i, 0]) / di
        s1 = (p[1] + by - a[i, 1]) / di
        s2 = (p[2] + bz - a[i, 2]) / di
        v0 = w[1] * bz - w[2] * by
        v1 = w[2] * bx - w[0] * bz
        v2 = w[0] * by - w[1] * bx
        a0 = w[1] * v2 - w[2] * v1
        a1 = w[2] * v0 - w[0] * v2
        a2 = w[0] * v1 - w[1] * v0
        out[i] = s0 * a0 + s1 * a1 + s2 * a2 + (v0 * v0 + v1 * v1 + v2 * v2 - dd[i] * dd[i]) / di


@njit
def leg_space_dynamics(geo, bodies, q, qd, cw):
    """The leg-space dynamics of the state ``(q, qd)`` under the model ``bodies``: ``d_ddot = Lambda tau + b``.

    ``Lambda = J M_w^-1 J^T`` (3, 3) 1/kg into row ``C_LAM`` of ``cw.mat`` (the inverse of the
    reflected inertia ``J^-T M_w J^-1``, finite at singular poses too) and the legs' free
    acceleration ``b = J_dot w - J M_w^-1 h_w`` (3,) m/s^2 (gravity and velocity terms) into row
    ``C_GB`` of ``cw.vec``; ``cw.dyn`` holds the model's terms (:func:`omega_dynamics`) afterwards.
    """
    ws = cw.dyn
    omega_state(q, qd, ws)
    omega_dynamics(geo, bodies, ws.mat[R_], ws.vec[W_], ws)
    M, h, J, X, L = ws.mat[M_], ws.vec[H_], ws.mat[J_], cw.mat[C_X], cw.mat[C_LAM]
    y, gb = cw.vec[C_Y], cw.vec[C_GB]
    for k in range(3):  # X = M^-1 J^T, column k solves M x = J[k, :]
        solve3(M, J[k], y)
        for r in range(3):
            X[r, k] = y[r]
    for i in range(3):
        for k in range(3):
            L[i, k] = J[i, 0] * X[0, k] + J[i, 1] * X[1, k] + J[i, 2] * X[2, k]
    solve3(M, h, y)
    jdw = ws.vec[JDW_]  # J_dot w, from omega_dynamics
    for i in range(3):
        gb[i] = jdw[i] - (J[i, 0] * y[0] + J[i, 1] * y[1] + J[i, 2] * y[2])


@njit
def _sym3_max_eig(a00, a01, a02, a11, a12, a22):
    """The largest eigenvalue of the symmetric 3x3 matrix with these entries (closed form, the
    trigonometric solution of the characteristic cubic)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    tr = (a00 + a11 + a22) / 3.0
    if p1 == 0.0:
        return max(a00, max(a11, a22))
    b00, b11, b22 = a00 - tr, a11 - tr, a22 - tr
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02))
    r = min(max(det / (2.0 * p * p * p), -1.0), 1.0)
    return tr + 2.0 * p * math.cos(math.acos(r) / 3.0)


@njit
def stability_scale(law, geo, q, qd, dt, st, cw):
    """The factor (0, 1] on the PID and fuzzy laws' output at the pose ``q`` that keeps the sampled loop
    stable: ``min(1, STABILITY_LIMIT / (dt lambda_max(M(q)^-1 K)))``, ``M = E^T M_w E`` the
    Euler-angle mass matrix of the controller's model (Eq. 18), ``K = diag(law.kd_eff)``; at least
    ``STABILITY_FLOOR``.  Scaling the whole output (P, I and D) makes the loop that of the tuned one on
    an inertia ``M / s``.  Recomputed every ``STABILITY_EVERY`` steps (the state's ``STAB_*``); 1.0
    without a schedule (``kd_eff`` zeros).
    """
    k = law.kd_eff
    if not (k[0] > 0.0 or k[1] > 0.0 or k[2] > 0.0):
        return 1.0
    if st[STAB_COUNT] > 0.0:
        st[STAB_COUNT] -= 1.0
        return st[STAB_SCALE]
    st[STAB_COUNT] = STABILITY_EVERY - 1.0
    ws = cw.dyn
    omega_state(q, qd, ws)
    omega_dynamics(geo, law.model, ws.mat[R_], ws.vec[W_], ws)
    T, Mq, col, x = cw.mat[C_A], cw.mat[C_X], cw.vec[C_V], cw.vec[C_EV]
    euler_mass(ws.mat[M_], ws.mat[E_], T, Mq)
    # B = K^1/2 M^-1 K^1/2 (symmetric), its columns by three solves
    for j in range(3):
        for i in range(3):
            col[i] = math.sqrt(k[j]) if i == j else 0.0
        if not solve3(Mq, col, x) > 0.0:
            st[STAB_SCALE] = STABILITY_FLOOR  # (near) gimbal lock: M singular
            return STABILITY_FLOOR
        for i in range(3):
            T[i, j] = math.sqrt(k[i]) * x[i]
    lam = dt * _sym3_max_eig(T[0, 0], 0.5 * (T[0, 1] + T[1, 0]), 0.5 * (T[0, 2] + T[2, 0]), T[1, 1],
                             0.5 * (T[1, 2] + T[2, 1]), T[2, 2])
    s = 1.0 if lam <= STABILITY_LIMIT else max(STABILITY_LIMIT / lam, STABILITY_FLOOR)
    st[STAB_SCALE] = s
    return s


@njit
def _allowed_speed(s, a_brake, dt):
    """The largest speed (m/s) towards an end at distance ``s`` (m) from which one more control period of
    travel and then braking at ``a_brake`` (m/s^2) stops short of it: ``v dt + v^2 / (2 a) = s``;
    beyond the end (``s < 0``) a retreat speed that closes the gap in ``GUARD_RETREAT_PERIODS`` periods."""
    if s <= 0.0:
        return s / (GUARD_RETREAT_PERIODS * dt)
    return a_brake * (np.sqrt(dt * dt + 2.0 * s / a_brake) - dt)


@njit
def braking(L, b, dd, i, sign, fmax, fraction):
    """The deceleration (m/s^2) leg ``i`` can plan with towards the end of ``sign`` (+1 the upper).

    When a leg brakes, the legs moving with it brake too (their own ends, the speed cap), and
    through the coupling they take from its braking or add to it: the leg's authority is that of
    every leg braking its own motion, ``fmax (Lambda_ii + sum_k!=i Lambda_ik sign sgn(d_dot_k))``, at
    most its own ``Lambda_ii fmax`` and at least ``GUARD_COUPLING_FLOOR`` of it; the guard plans
    with ``fraction`` of that, less ``GUARD_BIAS_WEIGHT`` of the leg's free acceleration ``b_i`` towards
    the end (its velocity terms fall with the speed while it brakes), and at least
    ``1e-3 Lambda_ii fmax``.  ``L`` the leg-space inverse inertia (3, 3) 1/kg, ``b``, ``dd`` (3,)
    m/s^2, m/s.
    """
    own = L[i, i]
    cap = own
    for k in range(3):
        if k != i and dd[k] != 0.0:
            cap += L[i, k] * sign * (1.0 if dd[k] > 0.0 else -1.0)
    cap = min(max(cap, GUARD_COUPLING_FLOOR * own), own)
    return max(fraction * fmax * cap - GUARD_BIAS_WEIGHT * max(sign * b[i], 0.0), 1e-3 * own * fmax)


@njit
def guard_watch(g, dmin, dmax, vmax, d, dd, dt, sg, dist, gt):
    """The stroke guard's cheap test (:func:`stroke_guard`): True if some leg needs the exact check.

    Writes per leg the sign of its nearer end ``sg`` (+1 the upper), the distance ``dist`` (m) to that
    end less the margin, and ``gt`` 1.0 for a watched leg: nearer than its stopping distance at the
    design's worst braking ``g[G_ATRIG]`` (plus one control period of travel and the margin), or
    faster than ``GUARD_WATCH_SPEED * vmax``.  ``g`` the guard record, stroke ``[dmin, dmax]`` m, leg
    lengths ``d`` and speeds ``dd`` (3,).
    """
    if g[G_ON] < 0.5:
        return False
    margin, a_trig = g[G_MARGIN], g[G_ATRIG]
    mid = 0.5 * (dmin + dmax)
    vw = GUARD_WATCH_SPEED * vmax
    near = False
    for i in range(3):
        sg[i] = 1.0 if d[i] >= mid else -1.0
        s = (dmax - margin - d[i]) if sg[i] > 0.0 else (d[i] - dmin - margin)
        vp = max(sg[i] * dd[i], 0.0)
        gt[i] = 1.0 if (s < vp * dt + vp * vp / (2.0 * a_trig) + margin or abs(dd[i]) > vw) else 0.0
        dist[i] = s
        if gt[i] > 0.5:
            near = True
    return near


@njit
def stroke_guard(law, plant, q, qd, d, dd, dt, tau, cw):
    """Keep every leg inside its stroke and below the speed limit whatever the command (the last guard).

    Each leg is watched against its nearer end, less the margin ``law.guard[G_MARGIN]``: at distance
    ``s`` with speed ``v`` towards it, the leg must be able to stop before it after one more control
    period, ``v dt + v^2 / (2 a_brake) <= s``; a leg faster than ``GUARD_WATCH_SPEED * vmax`` must not
    pass ``SPEED_CAP * vmax`` at the next sample.  A cheap test (:func:`guard_watch`, the design's
    worst braking ``law.guard[G_ATRIG]``) leaves far and slow legs alone: the caller runs it first and
    calls this function only when it flags a leg (its rows ``C_GS``, ``C_GA``, ``C_GT`` of ``cw`` are
    read here; ``controller_step`` does so).  Then the pose's leg-space dynamics
    ``d_ddot = Lambda tau + b`` (:func:`leg_space_dynamics`, the controller's model) give the leg's
    braking ``a_brake`` (:func:`braking`, with the coupling of the legs moving with it) and the
    range of leg accelerations that keeps it inside both envelopes at the next sample.  Where the
    command leaves that range, its force on the leg is changed (projected Gauss-Seidel over the
    watched legs, forces within ``fmax``): near the end, force that would push further (gravity and
    the other legs included) is refused and the leg held.  The accelerations are those of the forces
    the actuators will apply (the plant's force-speed envelope, :func:`limit_force`, at the current
    speeds).  If the other legs' forces still push a watched leg out, they are dropped.  Returns
    True if the command was changed.
    """
    g = law.guard
    fmax, vmax = plant.fmax, plant.vmax
    sg, lo, hi, gt = cw.vec[C_GS], cw.vec[C_GA], cw.vec[C_GB2], cw.vec[C_GT]
    vw = GUARD_WATCH_SPEED * vmax
    leg_space_dynamics(plant.geo, law.model, q, qd, cw)
    L, b = cw.mat[C_LAM], cw.vec[C_GB]
    vcap = SPEED_CAP * vmax
    lagged = g[G_LAG] > 0.0
    vpr = cw.vec[C_VP]
    for i in range(3):
        if gt[i] < 0.5:
            continue
        v = sg[i] * dd[i]  # towards the nearer end
        a_brake = braking(L, b, dd, i, sg[i], fmax, g[G_FRACTION])
        up = (_allowed_speed(lo[i] - max(v, 0.0) * dt, a_brake, dt) - v) / dt  # sg * d_ddot <= up
        down = -np.inf  # sg * d_ddot >= down
        if abs(dd[i]) > vw:  # the speed limit in the direction of motion
            # with a force lag the speed goes on for about a lag at the present acceleration: cap that one
            vs = sg[i] * vpr[i] if lagged else v
            if v >= 0.0:
                up = min(up, (vcap - vs) / dt)
            else:
                down = (-vcap - vs) / dt
        if sg[i] > 0.0:
            lo[i], hi[i] = down, up
        else:
            lo[i], hi[i] = -up, -down
    # the forces the actuators will apply: the force-speed envelope of the plant (limit_force)
    ta, flo, fhi = cw.vec[C_TA], cw.vec[C_FLO], cw.vec[C_FHI]
    for i in range(3):
        flo[i], fhi[i] = -fmax, fmax
        if plant.limit:
            cap = fmax * max(0.0, 1.0 - abs(dd[i]) / vmax)
            if dd[i] > 0.0:
                fhi[i] = cap
            elif dd[i] < 0.0:
                flo[i] = -cap
        ta[i] = min(max(tau[i], flo[i]), fhi[i])
    changed = False
    for attempt in range(2):
        for _ in range(GUARD_SWEEPS):
            for i in range(3):
                if gt[i] < 0.5 or not L[i, i] > 0.0:
                    continue
                acc = L[i, 0] * ta[0] + L[i, 1] * ta[1] + L[i, 2] * ta[2] + b[i]
                if acc > hi[i] or acc < lo[i]:
                    target = hi[i] if acc > hi[i] else lo[i]
                    ta[i] = min(max(ta[i] + (target - acc) / L[i, i], flo[i]), fhi[i])
                    tau[i] = ta[i]
                    changed = True
        ok = True
        for i in range(3):
            if gt[i] > 0.5:
                acc = L[i, 0] * ta[0] + L[i, 1] * ta[1] + L[i, 2] * ta[2] + b[i]
                tol = 1e-9 * (1.0 + abs(acc))
                if acc > hi[i] + tol or acc < lo[i] - tol:
                    ok = False
        if ok or attempt == 1:
            break
        for i in range(3):  # the free legs' forces push a watched leg out: drop them
            if gt[i] < 0.5 and tau[i] != 0.0:
                tau[i] = ta[i] = 0.0
                changed = True
    return changed


@njit
def _integrate(st, x, dt, limit, hold):
    """Conditional integration with a clamp: ``st[i] = clip(st[i] + x[i] dt, -limit[i], limit[i])``
    unless ``hold`` (anti-windup): ``hold`` 0 integrates, 1 holds (the previous command was
    saturated), :data:`UNWIND` lets the integral shrink only (the stroke guard limited the previous
    command: a wound-up integral that pushes a leg into its end must be able to let go)."""
    if hold == 0:
        for i in range(3):
            st[i] = min(max(st[i] + x[i] * dt, -limit[i]), limit[i])
    elif hold == UNWIND:
        for i in range(3):
            v = st[i] + x[i] * dt
            if abs(v) < abs(st[i]):
                st[i] = v


@njit
def damped_leg_map(Jm, a, d2, A, f, out):
    """``out`` (3,) = ``(J^T J + d2 I)^-1 J^T a``: leg accelerations ``a`` (3,) to platform ones through the
    leg Jacobian ``Jm`` (3, 3), damped by ``d2``; ``A`` (3, 3), ``f`` (3,) scratch (``out`` may be ``a``)."""
    for i in range(3):
        for j in range(3):
            A[i, j] = Jm[0, i] * Jm[0, j] + Jm[1, i] * Jm[1, j] + Jm[2, i] * Jm[2, j]
        A[i, i] += d2
        f[i] = Jm[0, i] * a[0] + Jm[1, i] * a[1] + Jm[2, i] * a[2]
    solve3(A, f, out)


@njit
def task_accel(law, E, Jq, vlim, q, qd, qr, qdr, qddr, out, c, lv):
    """The task-space angular acceleration demand of the scheduled leg servo (rad/s^2, base frame) into
    ``out`` (3,): computed torque on the Euler-angle errors ``e = q_r - q``, ``e_dot = q_dot_r - q_dot``
    with the law's gains, without the integral, its proportional part limited by the leg speeds:
    ``q_ddot = q_ddot_r + kd e_dot + s kp e`` and ``w_dot = E(q) q_ddot + E_dot(q, q_dot) q_dot``.

    As a rate loop, ``q_ddot = q_ddot_r + kd (q_dot_r + s c - q_dot)``: ``c = kp e / kd`` is the rate
    correction (rad/s) the law asks for and ``s`` in [0, 1] the largest share of it at which no leg
    would move faster than ``vlim`` (m/s, at the leg speeds ``J_q (q_dot_r + s c)``; 0 for a leg that
    is that fast already at ``q_dot_r``): a large error is a slew at ``vlim``, as in the leg space
    (1 without a derivative gain).  ``E`` = E(q), ``Jq`` = J_q(q) (3, 3) m/rad; ``c``, ``lv`` (3,) scratch.
    """
    for i in range(3):
        c[i] = law.kp[i] * (qr[i] - q[i])
    s = 1.0
    if law.kd[0] > 0.0 and law.kd[1] > 0.0 and law.kd[2] > 0.0:
        for i in range(3):
            a = Jq[i, 0] * qdr[0] + Jq[i, 1] * qdr[1] + Jq[i, 2] * qdr[2]  # leg i's speed at q_dot_r + s c: a + s b
            b = Jq[i, 0] * c[0] / law.kd[0] + Jq[i, 1] * c[1] / law.kd[1] + Jq[i, 2] * c[2] / law.kd[2]
            if abs(a + s * b) > vlim:  # (then b != 0 unless |a| > vlim)
                s = 0.0 if abs(a) >= vlim else min(s, ((vlim if b > 0.0 else -vlim) - a) / b)
    euler_rate_dot_times(q, qd, out)
    for i in range(3):
        lv[i] = qddr[i] + law.kd[i] * (qdr[i] - qd[i]) + s * c[i]
    for i in range(3):
        out[i] += E[i, 0] * lv[0] + E[i, 1] * lv[1] + E[i, 2] * lv[2]


@njit
def leg_servo_scheduled(law, geo, vlim, st, q, qd, qr, qdr, qddr, dt, hold, cw, tau):
    """The leg servo with gains scheduled on the pose's reflected inertia (``KINEMATIC_SCHEDULED``).

    The errors are leg lengths and speeds (``e = d_r - d``, ``e_dot = d_dot_r - d_dot``, ``d_r`` by IK
    of the reference); the law is a leg-space computed torque with the controller's model:
    ``a = d_ddot_r + kd e_dot + kp e + ki int e`` (m/s^2, the reference's leg accelerations
    ``d_ddot_r = J_r w_dot_r + J_dot_r w_r`` as feed-forward), ``w_dot = J^+ (a - J_dot w)`` (damped
    least squares), ``tau = J^-T (M_w w_dot + h_w)`` (:func:`map_to_legs` on the base-frame Jacobian),
    i.e. ``tau = M_d(q) (a - J_dot w) + J^-T h_w`` with ``M_d = J^-T M_w J^-1``: every leg's error obeys
    ``e_ddot + kd e_dot + kp e + ki int e = 0`` at every pose, so one set of gains is stable at the
    sampling everywhere.  A leg whose PID asks for a speed ``d_dot_r + (kp e + ki int e) / kd`` above
    ``vlim`` (m/s) slews at ``vlim`` instead (``a = kd (+-vlim - d_dot)``, no feed-forward): the
    slews stay below the speed guard.

    Leg lengths do not steer well everywhere: far from the reference they do not identify the
    assembly mode, and near the singular surface (for the sentry's design ``roll = yaw = 0`` and, badly
    conditioned, yaw ~ 0 at any roll) a leg error says next to nothing about the orientation's error
    along the weakly actuated direction, so the leg-space law stalls there (a first slew of 40 deg in
    yaw from the start pose (0.01, 0, 0) rad never began: the roll went to 0 first) or fights itself at
    full force (issue 18).  There the angular acceleration is blended with the task-space one,
    ``w_dot = (1 - beta) w_dot_legs + beta w_dot_task`` (:func:`task_accel`: computed torque on the
    Euler-angle error with the same gains, slewing at ``vlim`` too), ``beta`` from 0 below
    ``MODE_BLEND_FROM`` of Euler-angle error to 1 above ``MODE_BLEND_TO``, 1 across the singular surface
    from the reference, and from 0 to 1 as the Jacobian's orthogonality (:func:`orthogonality`, of the
    pose or of the reference) falls from ``MODE_SINGULAR_TO`` to ``MODE_SINGULAR_FROM``; with ``beta > 0``
    the integrator holds.  With ``beta = 0`` (tracking, away from the singular surface) the law is the
    leg servo alone.  Writes the leg forces ``tau`` (3,) N; ``hold``: the integrator holds.
    """
    d, dd, dr, ddr = cw.vec[C_D], cw.vec[C_DD], cw.vec[C_DR], cw.vec[C_DDR]
    v, al, wr, wdr, ddd, f, y = cw.vec[C_V], cw.vec[C_AL], cw.vec[C_WR], cw.vec[C_WDR], cw.vec[C_DDD], \
        cw.vec[C_F], cw.vec[C_Y]
    jq_and_legs(geo, qr, qdr, cw, cw.mat[C_JR], dr, ddr)
    R, E, J = cw.mat[C_R], cw.mat[C_E3], cw.mat[C_J]  # at the reference
    euler_rate_dot_times(qr, qdr, wdr)
    for i in range(3):
        wr[i] = E[i, 0] * qdr[0] + E[i, 1] * qdr[1] + E[i, 2] * qdr[2]
        wdr[i] += E[i, 0] * qddr[0] + E[i, 1] * qddr[1] + E[i, 2] * qddr[2]
    leg_accel_bias(geo, R, wr, dr, ddr, ddd)
    det_r = det3(J)
    ed = cw.vec[C_ED]
    for i in range(3):
        ddd[i] += J[i, 0] * wdr[0] + J[i, 1] * wdr[1] + J[i, 2] * wdr[2]
        v[i] = dr[i] - d[i]  # leg-length error, m
        ed[i] = ddr[i] - dd[i]
    ws = cw.dyn  # the model at the measured state
    omega_state(q, qd, ws)
    omega_dynamics(geo, law.model, ws.mat[R_], ws.vec[W_], ws)
    M, h, Jm = ws.mat[M_], ws.vec[H_], ws.mat[J_]
    # Far from the reference, near the singular surface or across it from the reference (another
    # assembly mode) the leg lengths do not tell the platform where to go, and near the singular
    # surface a leg error says little about the orientation's along the weakly actuated direction:
    # the task-space demand (:func:`task_accel`) is blended in there at the acceleration level,
    # fully by beta = 1 (MODE_* bounds).
    e = cw.vec[C_E]
    big = max(abs(e[0]), abs(e[1]), abs(e[2]))
    beta = min(max((big - MODE_BLEND_FROM) / (MODE_BLEND_TO - MODE_BLEND_FROM), 0.0), 1.0)
    det_q = det3(Jm)
    if det_r * det_q < 0.0:
        beta = 1.0
    else:  # near the singular surface too: there the modes meet
        near = min(orthogonality(J, det_r), orthogonality(Jm, det_q))
        beta = max(beta, min(max((MODE_SINGULAR_TO - near) / (MODE_SINGULAR_TO - MODE_SINGULAR_FROM), 0.0), 1.0))
    _integrate(st, v, dt, law.i_limit, 1 if beta > 0.0 else hold)
    A = cw.mat[C_A]
    if beta < 1.0:  # the leg-space demand
        y[0], y[1], y[2] = ws.vec[JDW_, 0], ws.vec[JDW_, 1], ws.vec[JDW_, 2]  # J_dot w at the state
        for i in range(3):  # the leg accelerations asked of the plant beyond those of w_dot_r
            jw = Jm[i, 0] * wdr[0] + Jm[i, 1] * wdr[1] + Jm[i, 2] * wdr[2]
            pid = law.kd[i] * ed[i] + law.kp[i] * v[i] + law.ki[i] * st[i]
            if law.kd[i] > 0.0:  # the leg speed the PID asks for, d_dot_r + (kp e + ki int e) / kd, within vlim
                vd = ddr[i] + (law.kp[i] * v[i] + law.ki[i] * st[i]) / law.kd[i]
                if abs(vd) > vlim:  # a slew: at vlim, without the reference's feed-forward
                    al[i] = law.kd[i] * ((vlim if vd > 0.0 else -vlim) - dd[i]) - y[i] - jw
                    continue
            al[i] = ddd[i] + pid - y[i] - jw
        # w_dot = w_dot_r + (J^T J + damping^2 I)^-1 J^T al
        damped_leg_map(Jm, al, (LEG_ACCEL_DAMPING * law.damping) ** 2, A, f, y)
        for i in range(3):
            y[i] += wdr[i]
    else:
        y[0] = y[1] = y[2] = 0.0
    if beta > 0.0:  # the task-space demand, blended in
        wt = cw.vec[C_U]
        task_accel(law, ws.mat[E_], cw.mat[C_JQ], vlim, q, qd, qr, qdr, qddr, wt, cw.vec[C_EV], cw.vec[C_V])
        # ... with the held integral's part, J^+ (ki int e) (damped as the leg-space demand's): the integrator
        # holds while beta > 0, and without its share a model error (the gravity of +20 % mass) pulls the
        # platform off whenever the blend comes in during tracking (the roll flip of Tab. 2 near 19 s).
        # Nothing on a first slew from rest (the integral is 0 there).
        if st[0] != 0.0 or st[1] != 0.0 or st[2] != 0.0:
            for i in range(3):
                al[i] = law.ki[i] * st[i]
            damped_leg_map(Jm, al, (LEG_ACCEL_DAMPING * law.damping) ** 2, A, f, al)
            for i in range(3):
                wt[i] += al[i]
        for i in range(3):
            y[i] += beta * (wt[i] - y[i])
    for i in range(3):  # f = M_w w_dot + h_w
        f[i] = M[i, 0] * y[0] + M[i, 1] * y[1] + M[i, 2] * y[2] + h[i]
    map_to_legs(Jm, f, law.damping, tau, A, y)


@njit
def controller_step(law, plant, st, q, qd, qr, qdr, qddr, dt, cw, tau):
    """One sampled control step: leg forces ``tau`` (3,) N from the measured state ``(q, qd)``
    and the reference ``(qr, qdr, qddr)`` (rad, rad/s, rad/s^2), control period ``dt`` (s).

    ``st`` (:data:`STATE_SIZE`,) is updated in place.  Anti-windup: the integrator holds while
    the previous command was saturated (conditional integration), may only shrink after one the
    stroke guard limited, and is clamped to ``i_limit``.
    Every command passes the force saturation (:func:`saturate`), the leg-speed guard
    (:func:`speed_guard`) and the stroke guard (:func:`stroke_guard`), then ``fmax`` once more; a
    guard that changes the command counts as saturation (flag 2.0 for the stroke guard).  With a force
    lag ``law.guard[G_LAG]`` > 0 (the realism loop's, :func:`with_lag`) the speed guard and the stroke
    guard's speed cap watch the leg speeds one lag ahead, ``d_dot + T (d_dot - d_dot_prev) / dt`` (the
    previous speeds kept in ``st[PREV_DD:]``): the applied force follows a braking command only over
    about a lag.  ``cw`` is a :func:`new_ctrl_work` scratch.
    """
    geo, fmax, vmax = plant.geo, plant.fmax, plant.vmax
    e, ed, u, d, dd = cw.vec[C_E], cw.vec[C_ED], cw.vec[C_U], cw.vec[C_D], cw.vec[C_DD]
    v, ev, f = cw.vec[C_V], cw.vec[C_EV], cw.vec[C_F]
    for i in range(3):
        e[i] = qr[i] - q[i]
        ed[i] = qdr[i] - qd[i]
    hold = UNWIND if st[SATURATED] > 1.5 else (1 if st[SATURATED] > 0.5 else 0)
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
    elif kind == KINEMATIC_SCHEDULED:
        leg_servo_scheduled(law, geo, LEG_SERVO_SPEED * vmax, st, q, qd, qr, qdr, qddr, dt, hold, cw, tau)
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
        if kind != COMPUTED_TORQUE:  # the paper's laws: kept stable at the sampling whatever the pose
            sc = stability_scale(law, geo, q, qd, dt, st, cw)
            if sc < 1.0:
                for i in range(3):
                    u[i] *= sc
        map_to_legs(cw.mat[C_JQ], u, law.damping, tau, cw.mat[C_A], cw.vec[C_Y])
    st[SATURATED] = 1.0 if saturate(tau, fmax) else 0.0
    lag = law.guard[G_LAG]
    if lag > 0.0:  # the force lags the command: watch the speeds a lag ahead, d_dot + d_ddot T
        vp = cw.vec[C_VP]
        for i in range(3):
            vp[i] = dd[i] + (dd[i] - st[PREV_DD + i]) / dt * lag
            st[PREV_DD + i] = dd[i]
        if speed_guard(tau, vp, fmax, vmax):
            st[SATURATED] = 1.0
    elif speed_guard(tau, dd, fmax, vmax):
        st[SATURATED] = 1.0
    if guard_watch(law.guard, plant.dmin, plant.dmax, vmax, d, dd, dt, cw.vec[C_GS], cw.vec[C_GA], cw.vec[C_GT]) \
            and stroke_guard(law, plant, q, qd, d, dd, dt, tau, cw):
        st[SATURATED] = 2.0
        for i in range(3):
            tau[i] = min(max(tau[i], -fmax), fmax)


@njit
def reference_legs(law, geo, qr, qdr, cw):
    """The reference's leg lengths ``d_r`` and speeds ``d_dot_r = J_q(q_r) q_dot_r`` (m, m/s) in rows
    ``C_DR``, ``C_DDR`` of ``cw`` after :func:`controller_step` at the reference ``(qr, qdr)``: the leg
    servos (``KINEMATIC``, ``KINEMATIC_SCHEDULED``) left them there, the other kinds compute them now
    (:func:`jq_and_legs`, the same arithmetic)."""
    if law.kind != KINEMATIC and law.kind != KINEMATIC_SCHEDULED:
        jq_and_legs(geo, qr, qdr, cw, cw.mat[C_JR], cw.vec[C_DR], cw.vec[C_DDR])


@njit
def controller_step_alone(law, plant, st, q, qd, qr, qdr, qddr, dt, tau):
    """:func:`controller_step` with its own scratch (for a Python caller: no records to box)."""
    controller_step(law, plant, st, q, qd, qr, qdr, qddr, dt, new_ctrl_work(), tau)


@njit
def run_loop(law, plant, qr, qdr, qddr, q0, qd0, dt, n_sub, out):
    """Closed loop over the reference ``qr, qdr, qddr`` (n, 3) from ``(q0, qd0)``, control period ``dt``
    (s) with ``n_sub`` RK4 steps per period; fills the :class:`parawrist._core.sim.Trace` ``out``
    (``saturated``: the controller limited its command) and returns ``(status, m)``.

    The scratch is allocated here and every array, the arguments' included, reaches the loop
    (:func:`_run_loop`) borrowed (:func:`borrow`).
    """
    scratch = (np.zeros(STATE_SIZE), q0.copy(), qd0.copy(), np.empty(3), new_ctrl_work(), new_dyn_work())
    status, m = _run_loop(borrow(law), borrow(plant), borrow(qr), borrow(qdr), borrow(qddr), dt, n_sub, borrow(out),
                          borrow(scratch))
    keep_alive(scratch)
    return status, m


@njit
def _run_loop(law, plant, qr, qdr, qddr, dt, n_sub, out, scratch):
    """The loop of :func:`run_loop`: ``scratch`` = (controller state, q, q_dot (from q0, qd0), command,
    :class:`CtrlWork`, :class:`parawrist._core.dynamics.DynWork`)."""
    st, qc, vc, tau, cw, ws = scratch
    n = qr.shape[0]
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
