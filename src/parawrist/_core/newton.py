"""Inverse kinematics and the damped Newton solver on SO(3) behind every forward kinematics (internal).

Hand-written because the per-pose work is a few dozen flops on 3x3 matrices: NumPy's per-call
and temporary-array overhead dominates at that size, and no library offers a batched Newton
solver on SO(3).  Kernels take flat ``(N, 3)`` arrays, a geometry pack ``geom`` and a Newton
options pack ``opt`` (:mod:`.layout`); the public functions reshape and validate.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray, types
from numba.core import cgutils
from numba.extending import intrinsic

from ..tolerances import MAX_GUESS, MAX_LEG
from .jit import njit, njit_inline
from .layout import MAX_ITER, MAX_STEP, MU0, SING_TOL, TOL, geometry
from .legs import leg_jacobian, leg_lengths
from .so3 import cayley_left, det3, euler_to_matrix, matrix_to_euler

#: Rows of the Newton work buffer ``(NEWTON_WORK_ROWS, 3)``: :func:`newton_so3` leaves the residual r
#: in row 0, the last step in row 2 and the Jacobian J in rows 4-6; it neither reads nor writes the
#: other rows (once its scratch, now kept so the callers' buffers keep their layout).
NEWTON_WORK_ROWS = 16


_STACK_SIZE = (NEWTON_WORK_ROWS + 3) * 3  # the work buffer and a rotation: the stack buffer of fk_one_checked


@intrinsic
def _stack_doubles(typingctx, n):
    """A pointer to ``n`` (an integer literal) uninitialised float64 in the calling kernel's stack frame.

    Hand-written because numba has no stack arrays: ``np.empty`` goes through the NRT allocator,
    about 0.1 us an array, as long as two Newton iterations.  Wrapped by ``carray`` into
    an array without a memory owner, valid only while the kernel runs: it must not be returned
    or stored.
    """
    if not isinstance(n, types.IntegerLiteral):
        return None
    size = n.literal_value

    def codegen(context, builder, sig, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=size)

    return types.CPointer(types.float64)(n), codegen


@njit
def ik_batch(q, geom, out):
    """Leg lengths (Eq. 2) of ``q`` (N, 3) into ``out`` (N, 3)."""
    a, b, p = geometry(geom)
    for k in range(q.shape[0]):
        leg_lengths(q[k, 0], q[k, 1], q[k, 2], a, b, p, out[k])


# --- the Newton iteration on scalars -----------------------------------------------------------
# Hand-written transcriptions of legs.leg_jacobian, so3.solve3 and so3.cayley_left on scalars,
# operation for operation (fastmath is off, so the same expressions give the same bits; the tests
# check newton_so3 against the array primitives): the iterate, its Jacobian and the trial live
# in registers, where the array version loaded and stored them through work arrays the compiler
# must assume may alias (the iteration takes about 40 % less time).


@njit_inline
def _leg_row(r00, r01, r02, r10, r11, r12, r20, r21, r22, a, b, p, target, i):
    """Leg i at the rotation ``r``: ``(d_i - target_i, J_i0, J_i1, J_i2)``, m; row i of Eq. 5 as
    in :func:`parawrist._core.legs.leg_jacobian`."""
    bx = r00 * b[i, 0] + r01 * b[i, 1] + r02 * b[i, 2]
    by = r10 * b[i, 0] + r11 * b[i, 1] + r12 * b[i, 2]
    bz = r20 * b[i, 0] + r21 * b[i, 1] + r22 * b[i, 2]
    lx = p[0] + bx - a[i, 0]
    ly = p[1] + by - a[i, 1]
    lz = p[2] + bz - a[i, 2]
    di = math.sqrt(lx * lx + ly * ly + lz * lz)
    sx, sy, sz = lx / di, ly / di, lz / di
    return di - target[i], by * sz - bz * sy, bz * sx - bx * sz, bx * sy - by * sx


@njit_inline
def _solve3s(a00, a01, a02, a10, a11, a12, a20, a21, a22, h0, h1, h2, x0, x1, x2):
    """``(det A, x)`` with ``A x = h`` by the adjugate, as :func:`parawrist._core.so3.solve3`; for
    ``det A == 0`` the previous ``x`` is returned unchanged (solve3 writes nothing)."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0:
        return 0.0, x0, x1, x2
    c10 = a02 * a21 - a01 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a01 * a20 - a00 * a21
    c20 = a01 * a12 - a02 * a11
    c21 = a02 * a10 - a00 * a12
    c22 = a00 * a11 - a01 * a10
    return (det, (c00 * h0 + c10 * h1 + c20 * h2) / det, (c01 * h0 + c11 * h1 + c21 * h2) / det,
            (c02 * h0 + c12 * h1 + c22 * h2) / det)


@njit
def newton_so3(R, target, geom, opt, W):
    """Damped Newton on SO(3) for ``d(R) = target``; updates ``R`` (3, 3) in place.

    Plain Newton steps (``J dphi = -r``) while ``|det J| / rp^3 > opt[SING_TOL]``; near a
    singularity, or when a step does not reduce the residual, Levenberg-Marquardt steps
    ``(J^T J + mu I) dphi = -J^T r`` with ``mu`` growing x10 on rejection and shrinking /10 on
    success.  Steps are capped at ``opt[MAX_STEP]`` rad.  ``target`` (3,) m; ``W`` is a
    ``(NEWTON_WORK_ROWS, 3)`` work buffer (one per thread, reused across solves): on return
    ``W[0]`` holds the residual ``r`` (m) and ``W[4:7]`` the Jacobian ``J`` of Eq. 5 at the
    returned ``R`` (callers read them), ``W[2]`` the last step ``dphi`` (rad, also read: a
    singular first solve keeps it); the other rows are neither read nor written.

    Returns ``(converged, iterations, max-norm residual m)``.
    """
    a, b, p = geometry(geom)
    tol, max_iter, max_step = opt[TOL], int(opt[MAX_ITER]), opt[MAX_STEP]
    sing_tol, mu0 = opt[SING_TOL], opt[MU0]
    rp2 = 0.0
    for i in range(3):
        rp2 = max(rp2, b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2])
    rp3 = rp2 ** 1.5
    mu_base = mu0 * rp2
    mu = 0.0
    it = 0
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    x0, x1, x2 = W[2, 0], W[2, 1], W[2, 2]  # dphi: a singular solve leaves the last step in place
    e0, j00, j01, j02 = _leg_row(r00, r01, r02, r10, r11, r12, r20, r21, r22, a, b, p, target, 0)
    e1, j10, j11, j12 = _leg_row(r00, r01, r02, r10, r11, r12, r20, r21, r22, a, b, p, target, 1)
    e2, j20, j21, j22 = _leg_row(r00, r01, r02, r10, r11, r12, r20, r21, r22, a, b, p, target, 2)
    res = max(abs(e0), abs(e1), abs(e2))
    res2 = e0 * e0 + e1 * e1 + e2 * e2
    while res > tol and it < max_iter:
        it += 1
        if mu == 0.0:
            det, x0, x1, x2 = _solve3s(j00, j01, j02, j10, j11, j12, j20, j21, j22, -e0, -e1, -e2, x0, x1, x2)
            if abs(det) < sing_tol * rp3:
                mu = mu_base
        if mu > 0.0:
            # (J^T J + mu I) dphi = -J^T r
            h0 = -(j00 * e0 + j10 * e1 + j20 * e2)
            h1 = -(j01 * e0 + j11 * e1 + j21 * e2)
            h2 = -(j02 * e0 + j12 * e1 + j22 * e2)
            a00 = j00 * j00 + j10 * j10 + j20 * j20 + mu
            a01 = j00 * j01 + j10 * j11 + j20 * j21
            a02 = j00 * j02 + j10 * j12 + j20 * j22
            a10 = j01 * j00 + j11 * j10 + j21 * j20
            a11 = j01 * j01 + j11 * j11 + j21 * j21 + mu
            a12 = j01 * j02 + j11 * j12 + j21 * j22
            a20 = j02 * j00 + j12 * j10 + j22 * j20
            a21 = j02 * j01 + j12 * j11 + j22 * j21
            a22 = j02 * j02 + j12 * j12 + j22 * j22 + mu
            det, x0, x1, x2 = _solve3s(a00, a01, a02, a10, a11, a12, a20, a21, a22, h0, h1, h2, x0, x1, x2)
            if det == 0.0:
                mu *= 10.0
                continue
        nrm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        if nrm > max_step:
            sc = max_step / nrm
            x0 *= sc
            x1 *= sc
            x2 *= sc
        # the trial rotation cay(dphi) R, as so3.cayley_left
        x, y, z = 0.5 * x0, 0.5 * x1, 0.5 * x2
        f = 2.0 / (1.0 + x * x + y * y + z * z)
        c00 = 1.0 + f * (-(y * y) - z * z)
        c11 = 1.0 + f * (-(x * x) - z * z)
        c22 = 1.0 + f * (-(x * x) - y * y)
        c01 = f * (-z + x * y)
        c10 = f * (z + x * y)
        c02 = f * (y + x * z)
        c20 = f * (-y + x * z)
        c12 = f * (-x + y * z)
        c21 = f * (x + y * z)
        n00 = c00 * r00 + c01 * r10 + c02 * r20
        n10 = c10 * r00 + c11 * r10 + c12 * r20
        n20 = c20 * r00 + c21 * r10 + c22 * r20
        n01 = c00 * r01 + c01 * r11 + c02 * r21
        n11 = c10 * r01 + c11 * r11 + c12 * r21
        n21 = c20 * r01 + c21 * r11 + c22 * r21
        n02 = c00 * r02 + c01 * r12 + c02 * r22
        n12 = c10 * r02 + c11 * r12 + c12 * r22
        n22 = c20 * r02 + c21 * r12 + c22 * r22
        f0, k00, k01, k02 = _leg_row(n00, n01, n02, n10, n11, n12, n20, n21, n22, a, b, p, target, 0)
        f1, k10, k11, k12 = _leg_row(n00, n01, n02, n10, n11, n12, n20, n21, n22, a, b, p, target, 1)
        f2, k20, k21, k22 = _leg_row(n00, n01, n02, n10, n11, n12, n20, n21, n22, a, b, p, target, 2)
        new_res = max(abs(f0), abs(f1), abs(f2))
        new_res2 = f0 * f0 + f1 * f1 + f2 * f2
        if new_res2 < res2 or new_res <= tol:
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
            j00, j01, j02, j10, j11, j12, j20, j21, j22 = k00, k01, k02, k10, k11, k12, k20, k21, k22
            e0, e1, e2 = f0, f1, f2
            res, res2 = new_res, new_res2
            if mu > 0.0:
                mu *= 0.1
                if mu < 1e-3 * mu_base:
                    mu = 0.0
        elif mu == 0.0:
            mu = mu_base
        else:
            mu *= 10.0
    R[0, 0], R[0, 1], R[0, 2] = r00, r01, r02
    R[1, 0], R[1, 1], R[1, 2] = r10, r11, r12
    R[2, 0], R[2, 1], R[2, 2] = r20, r21, r22
    W[0, 0], W[0, 1], W[0, 2] = e0, e1, e2
    W[2, 0], W[2, 1], W[2, 2] = x0, x1, x2
    W[4, 0], W[4, 1], W[4, 2] = j00, j01, j02
    W[5, 0], W[5, 1], W[5, 2] = j10, j11, j12
    W[6, 0], W[6, 1], W[6, 2] = j20, j21, j22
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


@njit_inline
def mode_separation_bound(J, d, rp):
    """A lower bound (rad) on the rotation angle from a pose to any other pose with the same legs.

    ``J`` (3, 3) is the Jacobian of Eq. 5 at the pose, ``d`` (3,) its leg lengths, ``rp`` the
    largest platform-joint radius.  Two solutions ``R`` and ``exp([w]) R`` of the same legs
    satisfy ``|J w| <= sqrt(3) / 2 H_max |w|^2``, every leg's second derivative along a unit
    rotation being at most ``H_max = rp (1 + rp / d_min)``, so ``|w| >= 2 sigma_min /
    (sqrt(3) H_max)``; and ``sigma_min >= 2 |det J| / |J|_F^2`` (``sigma_2 sigma_3 <=
    |J|_F^2 / 2``).  About 40 flops, no decomposition: cheap enough for every tracking step.
    (A local bound: ``d_min`` is taken at the pose, which holds for the nearby modes it is
    used to rule out.)
    """
    fro = 0.0
    for i in range(3):
        fro += J[i, 0] * J[i, 0] + J[i, 1] * J[i, 1] + J[i, 2] * J[i, 2]
    den = fro * rp * (1.0 + rp / min(d[0], d[1], d[2])) * 1.7320508075688772
    if not den > 0.0:
        return 0.0
    return 4.0 * abs(det3(J)) / den


@njit
def _mirror_guess(R, J, target, a, b, p, Rm, W):
    """Into ``Rm``: the fold model's other assembly mode next to the solution ``R``.

    Near ``det J = 0`` the legs along the (near-)null rotation ``v`` of ``J`` are
    ``d(exp(t v) R) - d(R) ~ J v t + 1/2 H[v, v] t^2``; projected on the left null vector ``u``
    the other root is ``t = -2 u.J v / u.H[v, v]`` (``H`` by a central difference).  ``v`` and
    ``u`` are the largest column and row of adj(J) (``J adj J = det J I``).  Returns ``t``.
    """
    A = W[0:3]
    d0, dp, dm = W[3], W[4], W[5]
    Jt = W[6:9]
    # adjugate: A[j, i] = cofactor(i, j)
    A[0, 0] = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
    A[0, 1] = J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]
    A[0, 2] = J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]
    A[1, 0] = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
    A[1, 1] = J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
    A[1, 2] = J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]
    A[2, 0] = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
    A[2, 1] = J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]
    A[2, 2] = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    bc, bcn, br, brn = 0, -1.0, 0, -1.0
    for j in range(3):
        cn = A[0, j] * A[0, j] + A[1, j] * A[1, j] + A[2, j] * A[2, j]
        rn = A[j, 0] * A[j, 0] + A[j, 1] * A[j, 1] + A[j, 2] * A[j, 2]
        if cn > bcn:
            bc, bcn = j, cn
        if rn > brn:
            br, brn = j, rn
    if bcn <= 0.0 or brn <= 0.0:
        for i in range(3):
            for j in range(3):
                Rm[i, j] = R[i, j]
        return 0.0
    cn, rn = math.sqrt(bcn), math.sqrt(brn)
    v0, v1, v2 = A[0, bc] / cn, A[1, bc] / cn, A[2, bc] / cn
    u0, u1, u2 = A[br, 0] / rn, A[br, 1] / rn, A[br, 2] / rn
    s = (u0 * (J[0, 0] * v0 + J[0, 1] * v1 + J[0, 2] * v2)
         + u1 * (J[1, 0] * v0 + J[1, 1] * v1 + J[1, 2] * v2)
         + u2 * (J[2, 0] * v0 + J[2, 1] * v1 + J[2, 2] * v2))
    h = 1e-3
    leg_jacobian(R, a, b, p, Jt, d0)
    cayley_left(h * v0, h * v1, h * v2, R, Rm)
    leg_jacobian(Rm, a, b, p, Jt, dp)
    cayley_left(-h * v0, -h * v1, -h * v2, R, Rm)
    leg_jacobian(Rm, a, b, p, Jt, dm)
    c = (u0 * (dp[0] + dm[0] - 2.0 * d0[0]) + u1 * (dp[1] + dm[1] - 2.0 * d0[1])
         + u2 * (dp[2] + dm[2] - 2.0 * d0[2])) / (h * h)
    t = -2.0 * s / c if c != 0.0 else 0.0
    if not abs(t) <= 0.5:  # beyond the model's reach (or nan): no nearby mirror
        t = 0.0
    cayley_left(t * v0, t * v1, t * v2, R, Rm)
    return t


@njit_inline
def _angle_bound(A, B):
    """An upper bound (rad) on the angle of the rotation between ``A`` and ``B``, tight when small.

    ``|A - B|_F = 2 sqrt(2) sin(theta / 2)`` and ``theta / 2 <= tan(theta / 2)``; pi beyond 90 deg.
    """
    x2 = 0.0
    for i in range(3):
        for j in range(3):
            e = A[i, j] - B[i, j]
            x2 += e * e
    x2 *= 0.125
    if x2 >= 0.5:
        return math.pi
    return 2.0 * math.sqrt(x2 / (1.0 - x2))


@njit
def _other_mode(R, J, target, g, geom, opt, R2, W2, qk):
    """At an ambiguous step: solve again from the mirror image of ``R``; keep the mode nearer ``g``.

    ``qk`` (the Euler angles of ``R``) is replaced by the other mode if that converges nearer
    the prediction ``g``.  Returns ``(iterations of the second solve, its residual if taken
    else -1)``.
    """
    a, b, p = geometry(geom)
    t = _mirror_guess(R, J, target, a, b, p, R2, W2)
    if t == 0.0:
        return 0, -1.0
    ok2, it2, res2 = newton_so3(R2, target, geom, opt, W2)
    if not ok2:
        return it2, -1.0
    q2 = np.empty(3)
    matrix_to_euler(R2, g[0], g[2], q2)
    e1 = 0.0
    e2 = 0.0
    for j in range(3):
        e1 += (qk[j] - g[j]) ** 2
        e2 += (q2[j] - g[j]) ** 2
    if e2 < e1:
        for j in range(3):
            qk[j] = q2[j]
        return it2, res2
    return it2, -1.0


@njit
def fk_track(legs, q_prev, q0, has_prev, reach_k, reach_floor, geom, opt, q_out, conv, iters, resid, amb):
    """Sequential local FK along a leg-length time series ``legs`` (n, 3).

    ``q0`` is the pose at sample 0 (the first solve starts from it) and ``q_prev``, if
    ``has_prev``, the pose one sample before.  The guess of step k is the linear
    extrapolation ``2 q_{k-1} - q_{k-2}`` of the two previous poses (the last pose while only
    one is known); near a singular surface (the last step's separation bound below twice the
    reach), the quadratic one ``3 q_{k-1} - 3 q_{k-2} + q_{k-3}`` of the last three, which
    follows a bending path across or along the surface.  Far from it any guess within a
    step converges to the same pose, and the linear one, exact on a uniform motion to
    rounding, usually needs no Newton iteration at all.

    After each solve, :func:`mode_separation_bound` bounds from below the distance to any
    other assembly mode of the same legs; where it is below ``reach_k`` times the step's
    motion (the larger of this and the previous step's rotation, rad) plus ``reach_floor``, the
    step is *ambiguous* (``amb[k] = True``): the solution is polished to ``tol / 1000`` (near
    the fold a guess within ``tol`` of the legs can be off by ~sqrt(tol) rad along the null
    rotation, noise that would mislead the next choice), a second solve from the fold
    model's mirror image of it looks for the other mode, and of the two the one nearer the
    prediction is kept (the one on the predicted side of ``det J = 0``).  Only those steps
    pay the extra solves.  ``q_prev``, ``q0`` and the poses are angles, rad; legs m.
    """
    a, b, p = geometry(geom)
    rp_max = 0.0
    for i in range(3):
        rp_max = max(rp_max, math.sqrt(b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2]))
    last_step = 0.0
    opt_fine = opt.copy()  # the solves of an ambiguous step: 1000x tighter, a few more iterations
    opt_fine[TOL] = opt[TOL] * 1e-3
    opt_fine[MAX_ITER] = 8.0
    W = np.empty((NEWTON_WORK_ROWS, 3))
    W2 = np.empty((NEWTON_WORK_ROWS, 3))
    R = np.empty((3, 3))
    R2 = np.empty((3, 3))
    qk = np.empty(3)
    g = np.empty(3)
    h1 = q0.copy()  # the last three poses: h1 newest
    h2 = q_prev.copy()
    h3 = q_prev.copy()
    known = 2 if has_prev else 1
    Rp = np.empty((3, 3))  # the rotation of the previous sample
    euler_to_matrix(h2[0], h2[1], h2[2], Rp)
    near = False  # the last solve came within twice the reach of another mode
    for k in range(legs.shape[0]):
        if k == 0:
            for j in range(3):
                g[j] = q0[j]
        elif known >= 3 and near:
            for j in range(3):
                g[j] = 3.0 * h1[j] - 3.0 * h2[j] + h3[j]
        elif known >= 2:
            for j in range(3):
                g[j] = 2.0 * h1[j] - h2[j]
        else:
            for j in range(3):
                g[j] = h1[j]
        euler_to_matrix(g[0], g[1], g[2], R)
        ok, it, res = newton_so3(R, legs[k], geom, opt, W)
        matrix_to_euler(R, g[0], g[2], qk)
        # the step's motion: the larger of this and the previous step's rotation, rad
        step = _angle_bound(R, Rp)
        reach = reach_k * max(step, last_step) + reach_floor
        last_step = step
        flag = False
        near = False
        if ok:
            sep = mode_separation_bound(W[4:7], legs[k], rp_max)
            flag = sep < reach
            near = sep < 2.0 * reach
        if flag:
            # near the fold the legs pin the pose along the null rotation only loosely (a guess
            # within tol is accepted as is): polish, so the history and the choice are not noise
            okp, itp, resp = newton_so3(R, legs[k], geom, opt_fine, W)
            it += itp
            res = resp
            matrix_to_euler(R, g[0], g[2], qk)
            it2, res2 = _other_mode(R, W[4:7], legs[k], g, geom, opt_fine, R2, W2, qk)
            it += it2
            if res2 >= 0.0:  # the other mode, nearer the prediction, was taken
                res = res2
                for i in range(3):
                    for j in range(3):
                        R[i, j] = R2[i, j]
        for i in range(3):
            for j in range(3):
                Rp[i, j] = R[i, j]
        for j in range(3):
            q_out[k, j] = qk[j]
            if k > 0:  # the solve of sample 0 replaces q0, which is its pose
                h3[j] = h2[j]
                h2[j] = h1[j]
            h1[j] = qk[j]
        if k > 0:
            known += 1
        conv[k] = ok
        iters[k] = it
        resid[k] = res
        amb[k] = flag


@njit
def fk_one_checked(legs, guess, geom, opt, q):
    """One local solve on (3,) arrays (the low-overhead path of ``fk``), validating its own input.

    ``legs`` (3,) m, ``guess`` (3,) rad, ``geom`` and ``opt`` the packs of :mod:`.layout`.  Writes
    the angles (rad) into ``q`` (3,) and returns ``(status, iterations, residual m)``: status 0
    converged, 1 not converged, -1 input for the checked path (a guess beyond ``MAX_GUESS`` or
    non-finite, legs not in ``(0, MAX_LEG]`` or non-finite; nothing written).  The same solve as
    :func:`fk_batch` on one row (bit-identical); its work arrays live on the stack (no allocation).
    """
    for i in range(3):
        if not (legs[i] > 0.0 and legs[i] <= MAX_LEG and abs(guess[i]) <= MAX_GUESS):
            return -1, 0, 0.0
    buf = carray(_stack_doubles(_STACK_SIZE), (NEWTON_WORK_ROWS + 3, 3))  # type: ignore[call-arg]  # numba passes typingctx
    W, R = buf[:NEWTON_WORK_ROWS], buf[NEWTON_WORK_ROWS:]
    euler_to_matrix(guess[0], guess[1], guess[2], R)
    ok, it, res = newton_so3(R, legs, geom, opt, W)
    matrix_to_euler(R, guess[0], guess[2], q)
    return 0 if ok else 1, it, res
