"""Feasibility of one pose (paper §5): stroke, joint angles and tube collisions; D-range walks (internal).

Hand-written because every pose needs 18 exact segment-segment distances on a few dozen
numbers; vectorised NumPy would build dozens of (N, 3) temporaries per distance and run an
order of magnitude slower.  Kernels take a geometry pack ``geom`` and a limits pack ``lims``
(:mod:`.layout`) and a pose work buffer of ``POSE_WORK_ROWS`` rows of 3 laid out as:

* rows ``4 i + j`` (i = leg 0-2, j = 0-3): the points A_i, the end of the cylinder tube
  (``A_i + Lc s_i``), the start of the piston tube (``A_i + (d_i - Lp) s_i``) and B_i; tube
  ``u`` of leg i (0 cylinder, 1 piston) is the segment between points ``2u`` and ``2u + 1``;
* rows ``ROT_ROW`` to ``ROT_ROW + 2``: the rotation R;
* rows ``MAST_ROW``, ``MAST_ROW + 1``: the mast axis, O and P.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit, njit_inline
from .layout import (
    COS_BETA_BASE,
    COS_BETA_PLATFORM,
    CYL_LENGTH,
    CYL_RADIUS,
    D_MAX,
    D_MIN,
    MAST_RADIUS,
    PIS_LENGTH,
    PIS_RADIUS,
    geometry,
)
from .so3 import euler_to_matrix

#: Points per leg in the pose work buffer (A_i, cylinder end, piston start, B_i).
LEG_POINTS = 4
ROT_ROW = 3 * LEG_POINTS
MAST_ROW = ROT_ROW + 3
POSE_WORK_ROWS = MAST_ROW + 2


@njit
def new_pose_work():
    """A pose work buffer ``(POSE_WORK_ROWS, 3)``; the mast rows are filled by :func:`pose_check`."""
    return np.zeros((POSE_WORK_ROWS, 3))


@njit_inline
def segment_distance(P, Q, R, S):
    """Exact closest distance between segments [P, Q] and [R, S] ((3,) arrays each).

    Ericson, Real-Time Collision Detection §5.1.9; handles parallel and degenerate (point)
    segments.
    """
    d10, d11, d12 = Q[0] - P[0], Q[1] - P[1], Q[2] - P[2]  # direction of segment 1
    d20, d21, d22 = S[0] - R[0], S[1] - R[1], S[2] - R[2]  # direction of segment 2
    w0, w1, w2 = P[0] - R[0], P[1] - R[1], P[2] - R[2]
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    eps = 1e-300
    if a <= eps and e <= eps:
        return math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    if a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            if den > 1e-14 * a * e:
                s = min(max((b * f - c * e) / den, 0.0), 1.0)
            else:  # parallel: any s works, take 0
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    x0 = w0 + s * d10 - t * d20
    x1 = w1 + s * d11 - t * d21
    x2 = w2 + s * d12 - t * d22
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@njit
def segment_distance_batch(P, Q, R, S, out):
    """:func:`segment_distance` row by row of four (N, 3) arrays into ``out`` (N,)."""
    for k in range(P.shape[0]):
        out[k] = segment_distance(P[k], Q[k], R[k], S[k])


@njit
def pose_check(roll, pitch, yaw, geom, lims, W):
    """The three conditions of paper §5 at one pose: ``(stroke_ok, angle_ok, clearance)``.

    The clearance is the smallest surface gap (m, negative = interpenetration) over all tube
    pairs of different legs and all tube/mast pairs; no collision iff it is > 0.  ``W`` is a
    pose work buffer (module docstring).
    """
    a, b, p = geometry(geom)
    dmin, dmax, cb1, cb2 = lims[D_MIN], lims[D_MAX], lims[COS_BETA_BASE], lims[COS_BETA_PLATFORM]
    Lc, Lp = lims[CYL_LENGTH], lims[PIS_LENGTH]
    rc, rpis, rm = lims[CYL_RADIUS], lims[PIS_RADIUS], lims[MAST_RADIUS]
    R = W[ROT_ROW:ROT_ROW + 3]
    euler_to_matrix(roll, pitch, yaw, R)
    n0, n1, n2 = R[0, 2], R[1, 2], R[2, 2]  # platform normal R e_z
    s_ok = True
    a_ok = True
    for i in range(3):
        # b_i^P lies in the plane w = 0: the third column of R never multiplies anything
        bx = R[0, 0] * b[i, 0] + R[0, 1] * b[i, 1]
        by = R[1, 0] * b[i, 0] + R[1, 1] * b[i, 1]
        bz = R[2, 0] * b[i, 0] + R[2, 1] * b[i, 1]
        lx = p[0] + bx - a[i, 0]
        ly = p[1] + by - a[i, 1]
        lz = p[2] + bz - a[i, 2]
        d = math.sqrt(lx * lx + ly * ly + lz * lz)
        if d < dmin or d > dmax:
            s_ok = False
        ux, uy, uz = lx / d, ly / d, lz / d
        # alpha_ij <= beta_j  <=>  |n_j . s_i| >= cos(beta_j)   (paper §5 formula for alpha_ij)
        if abs(uz) < cb1 or abs(n0 * ux + n1 * uy + n2 * uz) < cb2:
            a_ok = False
        r0 = LEG_POINTS * i
        W[r0, 0] = a[i, 0]
        W[r0, 1] = a[i, 1]
        W[r0, 2] = a[i, 2]
        W[r0 + 1, 0] = a[i, 0] + Lc * ux
        W[r0 + 1, 1] = a[i, 1] + Lc * uy
        W[r0 + 1, 2] = a[i, 2] + Lc * uz
        t0 = d - Lp
        W[r0 + 2, 0] = a[i, 0] + t0 * ux
        W[r0 + 2, 1] = a[i, 1] + t0 * uy
        W[r0 + 2, 2] = a[i, 2] + t0 * uz
        W[r0 + 3, 0] = p[0] + bx
        W[r0 + 3, 1] = p[1] + by
        W[r0 + 3, 2] = p[2] + bz
    W[MAST_ROW, 0] = 0.0
    W[MAST_ROW, 1] = 0.0
    W[MAST_ROW, 2] = 0.0
    W[MAST_ROW + 1, 0] = p[0]
    W[MAST_ROW + 1, 1] = p[1]
    W[MAST_ROW + 1, 2] = p[2]
    gap = 1e300
    for i in range(3):
        for j in range(i + 1, 3):
            for u in range(2):
                ru = rc if u == 0 else rpis
                for v in range(2):
                    rv = rc if v == 0 else rpis
                    iu = LEG_POINTS * i + 2 * u
                    jv = LEG_POINTS * j + 2 * v
                    g = segment_distance(W[iu], W[iu + 1], W[jv], W[jv + 1]) - ru - rv
                    if g < gap:
                        gap = g
        for u in range(2):
            ru = rc if u == 0 else rpis
            iu = LEG_POINTS * i + 2 * u
            g = segment_distance(W[iu], W[iu + 1], W[MAST_ROW], W[MAST_ROW + 1]) - ru - rm
            if g < gap:
                gap = g
    return s_ok, a_ok, gap


@njit
def feasible_batch(q, geom, lims, stroke_ok, angle_ok, coll_ok, clearance):
    """:func:`pose_check` for each pose of ``q`` (N, 3) into four (N,) arrays."""
    W = new_pose_work()
    for k in range(q.shape[0]):
        s_ok, a_ok, gap = pose_check(q[k, 0], q[k, 1], q[k, 2], geom, lims, W)
        stroke_ok[k] = s_ok
        angle_ok[k] = a_ok
        coll_ok[k] = gap > 0.0
        clearance[k] = gap


@njit
def grid_ok(roll, pitch, yaw, geom, lims, out):
    """Feasibility on the grid ``roll x pitch x yaw`` into ``out`` (nr, np, ny) bool."""
    W = new_pose_work()
    for i in range(roll.size):
        for j in range(pitch.size):
            for k in range(yaw.size):
                s_ok, a_ok, gap = pose_check(roll[i], pitch[j], yaw[k], geom, lims, W)
                out[i, j, k] = s_ok and a_ok and gap > 0.0


@njit
def _axis_ok(axis, x, geom, lims, W):
    """Feasibility of the pose with angle ``axis`` at ``x`` and the other two at zero."""
    r = x if axis == 0 else 0.0
    pt = x if axis == 1 else 0.0
    y = x if axis == 2 else 0.0
    s_ok, a_ok, gap = pose_check(r, pt, y, geom, lims, W)
    return s_ok and a_ok and gap > 0.0


@njit
def axis_limit(axis, sign, step, limit, refine_tol, geom, lims, W):
    """Walk one angle from home in direction ``sign`` by ``step`` until a condition fails.

    Returns the last feasible angle magnitude, refined by bisection to ``refine_tol`` between
    the last feasible and first infeasible sample when ``refine_tol > 0``; ``limit`` caps the
    walk; -1 if home itself is infeasible.
    """
    if not _axis_ok(axis, 0.0, geom, lims, W):
        return -1.0
    x = 0.0
    while x + step <= limit:
        if not _axis_ok(axis, sign * (x + step), geom, lims, W):
            if refine_tol > 0.0:
                lo, hi = x, x + step
                while hi - lo > refine_tol:
                    mid = 0.5 * (lo + hi)
                    if _axis_ok(axis, sign * mid, geom, lims, W):
                        lo = mid
                    else:
                        hi = mid
                return lo
            return x
        x += step
    return x


@njit
def ranges_batch(geoms, lims_all, step, limits, refine_tol, out):
    """D ranges (roll, pitch, yaw) of many designs.

    ``geoms`` (M, GEOMETRY_ROWS, 3) geometry packs; ``lims_all`` (M, LIMITS_SIZE) limits packs;
    ``limits`` (3,) caps each axis; ``out`` (M, 3, 2) receives the lower and upper limits
    (lower <= 0 <= upper), NaN-free: (0, 0) where home is infeasible.
    """
    W = new_pose_work()
    for m in range(geoms.shape[0]):
        geom = geoms[m]
        lims = lims_all[m]
        for axis in range(3):
            up = axis_limit(axis, 1.0, step, limits[axis], refine_tol, geom, lims, W)
            if up < 0.0:
                out[m, axis, 0] = 0.0
                out[m, axis, 1] = 0.0
                continue
            lo = axis_limit(axis, -1.0, step, limits[axis], refine_tol, geom, lims, W)
            out[m, axis, 0] = -lo
            out[m, axis, 1] = up
